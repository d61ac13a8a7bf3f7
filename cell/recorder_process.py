"""The recorder's own process (``python -m cell.recorder_process``), started by
:class:`cell.recording.SessionRecorder`: it reads a :class:`~cell.recording.RecordingSpec`, then the
session's events, from its stdin and writes them to the recording (:mod:`cell.recording_log`).

Its pipe ending is the session's end: the cell closed it, or the cell died, and what came is
flushed either way (a crashed session keeps its recording up to the crash). Its last line on
stdout is a JSON summary: its CPU time [s] (Rerun's writer threads and its start-up included) and,
if recording failed, the error; it exits straight after it. Anything else written to stdout goes
to stderr.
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

from cell.recording import RecordingSpec, read_message

APPLICATION_ID = "pickcell"
FLUSH_TICK_S = 0.5  # the recording's writer batches up to this long [s] ...
FLUSH_BYTES = 16 * 2**20  # ... or this many bytes
MAX_ERROR_CHARS = 8000  # the end of a failure's traceback, in the summary line


def record(spec: RecordingSpec, pipe: IO[bytes]) -> None:
    """Write every event from ``pipe`` to the recording ``spec.path`` until the pipe ends."""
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
        while (event := read_message(pipe)) is not None:
            recording.write(event)
        recording.flush()  # a session cut short: what was gathered since the last attempt
    except BaseException:  # what was written so far stays readable; the first error is the one told
        with contextlib.suppress(Exception):
            stream.flush()
            stream.disconnect()
        raise
    stream.flush()
    stream.disconnect()


def main() -> int:
    """Record from stdin; the summary line on stdout. Returns the exit status (1: failed)."""
    summary = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray prints must not hide the summary
    pipe = sys.stdin.buffer
    error = None
    try:
        spec = read_message(pipe)
        if isinstance(spec, RecordingSpec):
            record(spec, pipe)
    except Exception:
        error = traceback.format_exc()[-MAX_ERROR_CHARS:]
    with contextlib.suppress(OSError):  # the cell is gone: nobody to tell
        summary.write(json.dumps({"cpu_s": time.process_time(), "error": error}) + "\n")
        summary.close()
    return 1 if error else 0


if __name__ == "__main__":
    status = main()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError):
            stream.flush()
    # The recording is closed and the summary written: the interpreter's teardown (Rerun's and
    # the libraries' exit hooks, about 0.16 s that the session's end would wait for) has nothing
    # left to do.
    os._exit(status)
