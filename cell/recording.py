"""``--record``: a session's events written to ``runs/<session>/session.rrd`` for Rerun.

The recorder is one more subscriber of the event stream. It only queues each event; a thread of
its own encodes and writes them (:mod:`cell.recording_log`), so recording adds no work to the
controller's loop and never changes what the cell does. A failure to record (a full disk) is
logged once and recording stops; the cell runs on. Rerun is an optional extra
(``pip install 'pickcell[record]'``): without it ``--record`` fails before the session starts,
with one line saying how to install it.
"""

from __future__ import annotations

import importlib.util
import logging
import queue
import threading
import time
import uuid
from pathlib import Path

from cell.events import CellEvent, Detected
from cell.hand import hand_model
from cell.hardware import CellDrivers
from core import CellError, CellLayout
from motion.kinematics import ArmKinematics
from motion.plan import PlanParams
from motion.robots import robot_spec
from perception.pipeline import PerceptionParams

log = logging.getLogger(__name__)

RECORDING = "session.rrd"
APPLICATION_ID = "pickcell"
FLUSH_TICK_S = 0.5  # the recording's writer batches up to this long [s] ...
FLUSH_BYTES = 16 * 2**20  # ... or this many bytes
MAX_BACKLOG = 64  # events queued for the writer beyond which frames are left out
CLOSE_TIMEOUT_S = 60.0  # the longest a session's end waits for the writer [s]
INSTALL_HINT = "recording needs Rerun, an optional extra: pip install 'pickcell[record]'"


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


class SessionRecorder:
    """Subscriber: every event into ``<folder>/session.rrd``, written by a thread of its own."""

    def __init__(
        self,
        folder: Path,
        layout: CellLayout,
        drivers: CellDrivers,
        perception: PerceptionParams,
        motion: PlanParams,
    ) -> None:
        """Raises:
        CellError: Rerun is not installed, or the cell has no arm."""
        check_recordable(drivers)
        import rerun as rr

        from cell.recording_log import RecordingLog

        assert drivers.arm is not None
        kin = ArmKinematics(robot_spec(drivers.arm.model.robot), drivers.arm.model.T_world_base)
        self.path = folder / RECORDING
        self._opened = threading.Event()
        self._queue: queue.SimpleQueue[CellEvent | None] = queue.SimpleQueue()
        self._failed = False
        self.dropped_frames = 0
        self.cpu_s = 0.0  # the writer thread's CPU time [s] (Rerun's own threads not included)
        hand = hand_model(kin.spec.gripper, perception, motion)
        sim = drivers.world is not None

        def open_log() -> RecordingLog:
            # Fewer, larger chunks: a session's data comes in bursts (a frame, a move), and each
            # flush costs the writer about the same whatever its size.
            batcher = rr.ChunkBatcherConfig(flush_tick=FLUSH_TICK_S, flush_num_bytes=FLUSH_BYTES)
            # A recording's id is unique (scenes of a scenario run share folder names); its name is
            # the session's.
            stream = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4(), batcher_config=batcher)
            stream.save(self.path)
            stream.send_recording_name(folder.name)
            self._stream = stream
            return RecordingLog(stream, layout, kin, hand, sim)

        self._open_log = open_log
        self._thread = threading.Thread(target=self._work, name="recorder", daemon=True)
        self._thread.start()
        self._opened.wait()

    def on_event(self, event: CellEvent) -> None:
        """Queue ``event`` for the writer; a frame is dropped (and counted) while the writer is
        :data:`MAX_BACKLOG` events behind, so a slow disk never holds frames without bound."""
        if self._failed:
            return
        if isinstance(event, Detected) and self._queue.qsize() >= MAX_BACKLOG:
            self.dropped_frames += 1
            return
        self._queue.put(event)

    def close(self) -> None:
        """Write what is queued, then close the file (call once, after the session's end)."""
        self._queue.put(None)
        self._thread.join(CLOSE_TIMEOUT_S)
        if self._thread.is_alive():
            log.error("the recording %s did not finish writing within %.0f s", self.path, CLOSE_TIMEOUT_S)
        if self.dropped_frames:
            log.warning(
                "the recording %s left out %d frames (its writer fell behind)", self.path, self.dropped_frames
            )
        if not hasattr(self, "_stream"):
            return
        try:
            self._stream.flush()
            self._stream.disconnect()
        except Exception:
            log.exception("closing the recording %s failed", self.path)

    def _work(self) -> None:
        # Not at a lower priority: this thread holds the GIL while it converts, and one that the
        # kernel preempts while holding it stalls the controller (measured: 19 % overhead at nice
        # 10 against 1 % at 0, `cell bench record`).
        try:
            self._log = self._open_log()
        except Exception:
            self._failed = True
            log.exception("cannot record to %s; the session goes on unrecorded", self.path)
        finally:
            self._opened.set()
        while (event := self._queue.get()) is not None:
            if self._failed:
                continue
            start = time.thread_time()
            try:
                self._log.write(event)
            except Exception:
                self._failed = True
                log.exception("recording to %s failed; the session goes on unrecorded", self.path)
            self.cpu_s += time.thread_time() - start
        if not self._failed:
            try:
                self._log.flush()  # a session cut short: what was gathered since the last attempt
            except Exception:
                log.exception("recording to %s failed at its end", self.path)
