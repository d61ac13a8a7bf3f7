"""``--record``: a session's events written to ``runs/<session>/session.rrd`` for Rerun.

The recorder is one more subscriber of the event stream. It only queues each event; a thread of
its own pickles them down a pipe to the recorder's own process (:mod:`cell.recorder_process`,
started once and kept between sessions by :mod:`cell.recorder_pool`), which converts and writes
them (:mod:`cell.recording_log`). So recording adds no work to the controller's loop, Rerun's
conversions never hold the controller's GIL, and recording never changes what the cell does. A
failure to record (a full disk, a Rerun error) is logged once and recording stops; the cell runs
on. Rerun is an optional extra (``pip install 'pickcell[record]'``): without it
``--record`` fails before the session starts, with one line saying how to install it.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import pickle
import queue
import struct
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from cell import recorder_pool
from cell.config import CellConfig
from cell.events import CellEvent, Detected
from cell.hand import hand_model
from cell.hardware import CellDrivers
from core import CellError, CellLayout, FloatArray
from core.gripper import HandModel
from motion.robots import robot_spec

log = logging.getLogger(__name__)

RECORDING = "session.rrd"
MAX_BACKLOG = 64  # events queued for the writer beyond which frames are left out
CLOSE_TIMEOUT_S = 60.0  # the longest a session's end waits for the writer [s]
SUMMARY_WAIT_S = 5.0  # the longest a failed recording waits for its process's last line [s]
INSTALL_HINT = "recording needs Rerun, an optional extra: pip install 'pickcell[record]'"
_LENGTH = struct.Struct("<Q")  # each message on the pipe: its length [bytes], then its pickle


def require_rerun() -> None:
    """Raises:
    CellError: Rerun is not installed (the message says how to install it)."""
    if importlib.util.find_spec("rerun") is None:
        raise CellError(INSTALL_HINT)


def check_recordable(drivers: CellDrivers) -> None:
    """Raises:
    CellError: Rerun is not installed, or the cell has no arm (its joint paths are recorded)."""
    require_rerun()
    if drivers.arm is None:
        raise CellError("a recording needs the cell's arm (its joint paths are recorded)")


@dataclass(frozen=True)
class RecordingSpec:
    """What the recorder's process needs besides the events: the file, the recording's name, and
    the cell it draws (the layout's boxes, the arm for the TCP path, the hand for the grasp)."""

    path: Path
    name: str
    layout: CellLayout
    robot: str
    T_world_base: FloatArray
    hand: HandModel
    sim: bool  # the drivers' clock is the sim clock (else the monotonic wall clock)


@dataclass(frozen=True)
class RecordingCost:
    """What a recording cost: the recorder process's CPU time for this recording, Rerun's writer
    threads included [s]; its start-up's CPU time, if this recording started the process (0 for
    one it was kept for) [s]; the cell's own CPU time spent pickling the events down the pipe [s];
    the frames left out."""

    process_cpu_s: float
    startup_cpu_s: float
    feeder_cpu_s: float
    dropped_frames: int


def recording_spec(folder: Path, config: CellConfig, drivers: CellDrivers) -> RecordingSpec:
    """The recording of the session in ``folder``, of the cell ``config`` and these drivers run.

    Raises:
        CellError: Rerun is not installed, or the cell has no arm."""
    check_recordable(drivers)
    assert drivers.arm is not None
    model = drivers.arm.model
    # The drivers' robot, not the config's arm.robot: a real arm's driver names it itself.
    hand = hand_model(robot_spec(model.robot).gripper, config.perception, config.motion)
    return RecordingSpec(
        (folder / RECORDING).absolute(),  # the process may have been started in another directory
        folder.name,
        config.layout,
        model.robot,
        model.T_world_base,
        hand,
        drivers.world is not None,
    )


def write_message(pipe: IO[bytes], message: object) -> None:
    """One message down ``pipe``: its length, then its pickle (raises OSError on a closed pipe)."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    pipe.write(_LENGTH.pack(len(data)))
    pipe.write(data)
    pipe.flush()


def read_message(pipe: IO[bytes]) -> Any:
    """The next message from ``pipe``; None at its end (a message cut short is its end too)."""
    head = pipe.read(_LENGTH.size)
    if len(head) < _LENGTH.size:
        return None
    (size,) = _LENGTH.unpack(head)
    data = pipe.read(size)
    return pickle.loads(data) if len(data) == size else None


@dataclass(frozen=True)
class EndOfRecording:
    """The message after a recording's last event: the process writes its summary and waits for
    the next recording's spec."""


class SessionRecorder:
    """Subscriber: every event into ``spec.path``, written by a recorder's process of its own
    (:mod:`cell.recorder_pool`: kept between sessions)."""

    def __init__(self, spec: RecordingSpec) -> None:
        self.path = spec.path
        self._queue: queue.SimpleQueue[CellEvent | None] = queue.SimpleQueue()
        self._failed = False
        self._summary: dict[str, Any] | None = None
        self.dropped_frames = 0
        self._feeder_cpu_s = 0.0
        self._recorder = recorder_pool.take()
        self._thread = threading.Thread(target=self._feed, args=(spec,), name="recorder-feeder", daemon=True)
        self._thread.start()

    @property
    def _process(self) -> subprocess.Popen[bytes]:
        """The recorder's process."""
        return self._recorder.popen

    def on_event(self, event: CellEvent) -> None:
        """Queue ``event`` for the writer; a frame is dropped (and counted) while the writer is
        :data:`MAX_BACKLOG` events behind, so a slow disk never holds frames without bound."""
        if self._failed:
            return
        if isinstance(event, Detected) and self._queue.qsize() >= MAX_BACKLOG:
            self.dropped_frames += 1
            return
        self._queue.put(event)

    def close(self) -> RecordingCost:
        """Write what is queued, then close the file (call once, after the session's end); the
        recorder's process is kept for the next session if it finished in time.

        Returns:
            What the recording cost."""
        self._queue.put(None)
        deadline = time.monotonic() + CLOSE_TIMEOUT_S
        self._thread.join(CLOSE_TIMEOUT_S)
        summary = self._summary or self._recorder.summary(deadline - time.monotonic())
        if summary is None and self._process.poll() is None:
            log.error("the recording %s did not finish writing within %.0f s", self.path, CLOSE_TIMEOUT_S)
            self._failed = True  # the feeder, if still writing, fails on the closed pipe: told here
            self._recorder.kill()
        elif summary is None and not self._failed:
            log.error(
                "recording to %s failed: its process exited with status %s", self.path, self._process.wait()
            )
        self._thread.join()  # a feeder that was still writing ends with the pipe
        summary = summary or {}
        if summary.get("error") and not self._failed:
            log.error("recording to %s failed:\n%s", self.path, summary["error"])
        if self.dropped_frames:
            log.warning(
                "the recording %s left out %d frames (its writer fell behind)", self.path, self.dropped_frames
            )
        if summary and not summary.get("error") and not self._failed:
            recorder_pool.give_back(self._recorder)
        else:
            self._recorder.end(recorder_pool.EXIT_WAIT_S)
        return RecordingCost(
            float(summary.get("cpu_s", 0.0)),
            float(summary.get("startup_cpu_s", 0.0)),
            self._feeder_cpu_s,
            self.dropped_frames,
        )

    def _feed(self, spec: RecordingSpec) -> None:
        # Not at a lower priority: this thread holds the GIL while it pickles, and one that the
        # kernel preempts while holding it stalls the controller (measured on the thread that
        # converted the events itself: 19 % overhead at nice 10 against 1 % at 0).
        start, ended = time.thread_time(), False
        try:
            write_message(self._recorder.pipe, spec)
            while (event := self._queue.get()) is not None:
                write_message(self._recorder.pipe, event)
            ended = True  # the session's end came: nothing more will be queued
            write_message(self._recorder.pipe, EndOfRecording())
        except OSError:  # the process ended: it says why at its end (or close() killed it)
            if not self._failed:
                self._failed = True
                self._process.wait()
                self._summary = self._recorder.summary(SUMMARY_WAIT_S)
                error = (self._summary or {}).get("error")
                why = error or f"it exited with status {self._process.returncode}"
                log.error("recording to %s failed; the session goes on unrecorded:\n%s", self.path, why)
        except Exception:
            if (
                not self._recorder.pipe.closed
            ):  # an event that would not pickle: a bug, but the session goes on
                self._failed = True
                log.exception("recording to %s failed; the session goes on unrecorded", self.path)
                # Its pipe ends mid-recording: the process flushes what it wrote (the recording
                # stays readable up to here), says so and exits.
                with contextlib.suppress(OSError):
                    self._recorder.pipe.close()
            # else close() killed the process (and closed its pipe) while this wrote: it told why
        finally:
            self._feeder_cpu_s = time.thread_time() - start
        if self._failed and not ended:
            while self._queue.get() is not None:  # what came meanwhile, up to the session's end
                pass
