"""The recorder's processes (:mod:`cell.recorder_process`), started once and kept between sessions.

A recorder's process spends most of its CPU on its start-up (importing Rerun, NumPy, OpenCV and
Pinocchio: about 0.9 s of CPU, against about 0.2 s to write an 8-object scene), so a cell's
process keeps one spare: the sessions of a scenario run's worker, or of ``cell bench record``,
write their recordings through the same process in turn, and ``run_session`` starts it
(:func:`prewarm`) before it builds the drivers, so its imports overlap the cell's own start-up.

A process is reused only while it runs and was started with the environment the cell has now
(``RERUN_STRICT`` and the like are read at its start). One that failed, or did not finish a
recording in time, is never given back. The spare ends with the cell's process: its pipe closes
(at the interpreter's exit, or when the process dies) and it exits.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import queue
import subprocess
import sys
import threading
from typing import IO, Any

RECORDER_MODULE = "cell.recorder_process"
RECORDER_NICE = 10  # the recorder's process yields the cores to the cell's (it shares no GIL with it)
EXIT_WAIT_S = 2.0  # the longest the cell's exit waits for its spare recorder to end [s]


class RecorderProcess:
    """One recorder's process: its stdin takes recordings one after another, its stdout gives one
    JSON summary line at each one's end."""

    def __init__(self) -> None:
        self.environment = dict(os.environ)
        self.used = False  # it was given a recording (else it has nothing to flush at its end)
        # A session of its own: a Ctrl-C at the terminal goes to the cell, which ends the session
        # and then this recording; the process also ends when its pipe does (the cell died).
        # -P: nothing in the working directory shadows the installed packages.
        self.popen = subprocess.Popen(
            [sys.executable, "-P", "-m", RECORDER_MODULE],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            start_new_session=True,
        )
        with contextlib.suppress(OSError):  # it exited already: its summary says why
            nice = max(RECORDER_NICE, os.getpriority(os.PRIO_PROCESS, 0))  # never above the cell's
            os.setpriority(os.PRIO_PROCESS, self.popen.pid, nice)
        assert self.popen.stdin is not None and self.popen.stdout is not None
        self.pipe: IO[bytes] = self.popen.stdin
        # Its stdout is read as it comes, so a long line (a traceback) or a library's stray
        # output can never fill the pipe and hold the process.
        self._lines: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._reader = threading.Thread(target=self._collect, args=(self.popen.stdout,), daemon=True)
        self._reader.start()

    def reusable(self) -> bool:
        """It runs, has said all it had to say, and a process started now would see the same
        environment."""
        return self.popen.poll() is None and self._lines.empty() and self.environment == dict(os.environ)

    def summary(self, timeout_s: float) -> dict[str, Any] | None:
        """The next recording's summary (its CPU times, its error if it failed); None if the
        process ended without one or none came within ``timeout_s``."""
        try:
            line = self._lines.get(timeout=max(0.0, timeout_s))
        except queue.Empty:
            return None
        if line is None:
            self._lines.put(None)  # the end stays the end for a later call
            return None
        try:
            return dict(json.loads(line))
        except (ValueError, TypeError):  # not the summary line: said as the process's error
            return {"error": line.decode(errors="replace")}

    def end(self, timeout_s: float) -> None:
        """Close its pipe, which ends it; killed if it has not ended within ``timeout_s`` (at
        once if it never had a recording: it may still be importing, with nothing to flush)."""
        if not self.used:
            self.kill()
            return
        with contextlib.suppress(OSError):
            self.pipe.close()
        try:
            self.popen.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()

    def kill(self) -> None:
        """End it now (a recording that did not finish in time)."""
        self.popen.kill()
        self.popen.wait()
        with contextlib.suppress(OSError):
            self.pipe.close()

    def _collect(self, out: IO[bytes]) -> None:
        """Every line of the process's stdout until it ends, then None."""
        with out:
            for line in out:
                self._lines.put(line)
        self._lines.put(None)


_lock = threading.Lock()
_spare: RecorderProcess | None = None


def take() -> RecorderProcess:
    """The spare recorder's process if it can be reused, else a new one (marked used)."""
    global _spare
    prewarm()
    with _lock:
        spare, _spare = _spare, None
    spare = spare or RecorderProcess()  # another thread took the spare meanwhile
    spare.used = True
    return spare


def give_back(process: RecorderProcess) -> None:
    """Keep ``process`` (which finished its recording) as the spare, or end it if there is one."""
    global _spare
    with _lock:
        keep = _spare is None and process.reusable()
        if keep:
            _spare = process
    if not keep:
        process.end(EXIT_WAIT_S)


def prewarm() -> None:
    """Start the spare now, so its start-up overlaps the caller's (a no-op if there is one)."""
    global _spare
    with _lock:
        if _spare is None or not _spare.reusable():
            old, _spare = _spare, RecorderProcess()
        else:
            old = None
    if old is not None:
        old.end(EXIT_WAIT_S)


def end_spare() -> None:
    """End the spare, if any (the next recording starts a fresh process)."""
    global _spare
    with _lock:
        spare, _spare = _spare, None
    if spare is not None:
        spare.end(EXIT_WAIT_S)


def _forget_in_child() -> None:
    """A forked child does not own its parent's spare (its pipe is the parent's), nor a lock
    another of the parent's threads may have held at the fork."""
    global _spare, _lock
    _spare, _lock = None, threading.Lock()


atexit.register(end_spare)
os.register_at_fork(after_in_child=_forget_in_child)
