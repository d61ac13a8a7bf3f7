"""The recorder's own process (``python -m cell.recorder_process``), started by
:mod:`cell.recorder_pool`: it reads a :class:`~cell.recording.RecordingSpec`, then that session's
events up to an :class:`~cell.recording.EndOfRecording`, from its stdin and writes them to the
recording (:mod:`cell.recording_log`); then it waits for the next recording's spec.

After each recording it writes one JSON line on stdout: that recording's CPU time [s] (Rerun's
writer threads included), its own start-up's CPU time [s] with the first, and, if recording
failed, the error (it exits after a failure). Its pipe ending is the cell's end: mid-recording (the
cell died) what came is flushed, so a crashed session keeps its recording up to the crash; between
recordings it just exits. Anything else written to stdout goes to stderr.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
import traceback
import uuid
from typing import IO

from cell.recording import EndOfRecording, RecordingSpec, read_message

APPLICATION_ID = "pickcell"
FLUSH_TICK_S = 0.5  # the recording's writer batches up to this long [s] ...
FLUSH_BYTES = 16 * 2**20  # ... or this many bytes
MAX_ERROR_CHARS = 8000  # the end of a failure's traceback, in the summary line


def record(spec: RecordingSpec, pipe: IO[bytes]) -> bool:
    """Write every event from ``pipe`` to the recording ``spec.path`` until its end.

    Returns:
        Whether the recording's end came (False: the pipe ended first, the cell is gone)."""
    import rerun as rr

    from cell.recording_log import RecordingLog
    from motion.kinematics import ArmKinematics
    from motion.robots import robot_spec

    # Fewer, larger chunks: a session's data comes in bursts (a frame, a move), and each flush
    # costs the writer about the same whatever its size.
    batcher = rr.ChunkBatcherConfig(flush_tick=FLUSH_TICK_S, flush_num_bytes=FLUSH_BYTES)
    # A recording's id is unique (scenes of a scenario run share folder names); its name is the
    # session's.
    stream = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4(), batcher_config=batcher)
    stream.save(spec.path)
    stream.send_recording_name(spec.name)
    kin = ArmKinematics(robot_spec(spec.robot), spec.T_world_base)
    try:
        recording = RecordingLog(stream, spec.layout, kin, spec.hand, spec.sim)
        while not isinstance(event := read_message(pipe), EndOfRecording | None):
            recording.write(event)
        recording.flush()  # what was gathered since the last attempt (all of it, if cut short)
    except BaseException:  # what was written so far stays readable; the first error is the one told
        with contextlib.suppress(Exception):
            stream.flush()
            stream.disconnect()
        raise
    stream.flush()
    stream.disconnect()
    return event is not None


def _import_writer() -> None:
    """Rerun and the recording's writer, imported before the first spec comes: a process started
    ahead of its session (:func:`cell.recorder_pool.prewarm`) is ready when it does."""
    import rerun  # noqa: F401

    import cell.recording_log  # noqa: F401
    import motion.kinematics  # noqa: F401


def main() -> int:
    """Record from stdin, one recording after another; a summary line on stdout after each.
    Returns the exit status (1: a recording failed)."""
    summary = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray prints must not hide the summary
    pipe = sys.stdin.buffer
    error = None
    try:
        _import_writer()
    except Exception:  # told with the first recording's summary: the cell logs it
        error = traceback.format_exc()[-MAX_ERROR_CHARS:]
    startup_cpu_s = time.process_time()
    while isinstance(spec := read_message(pipe), RecordingSpec):
        started = time.process_time()
        ended = False
        try:
            if error is None:
                ended = record(spec, pipe)
        except Exception:
            error = traceback.format_exc()[-MAX_ERROR_CHARS:]
        line = {"cpu_s": time.process_time() - started, "startup_cpu_s": startup_cpu_s, "error": error}
        startup_cpu_s = 0.0  # charged to the first recording only
        try:
            summary.write(json.dumps(line) + "\n")
            summary.flush()
        except OSError:  # the cell is gone: nobody to tell
            break
        if error or not ended:
            break
    with contextlib.suppress(OSError):
        summary.close()
    return 1 if error else 0


if __name__ == "__main__":
    status = main()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError):
            stream.flush()
    # The recording is closed and the summary written: the interpreter's teardown (Rerun's and
    # the libraries' exit hooks, about 0.16 s) has nothing left to do.
    os._exit(status)
