"""``cell replay runs/<session>``: open a session's recording in Rerun's viewer.

The native viewer by default; ``--web`` serves Rerun's web viewer and the recording on loopback
(127.0.0.1) only, for a browser on this machine (or one reached through an SSH tunnel). A session
recorded on hardware replays the same way: the file is all it needs.
"""

from __future__ import annotations

import signal
import subprocess
import urllib.parse
from pathlib import Path

from cell.recording import RECORDING, require_rerun
from cell.signals import handling
from core.errors import ConfigError

LOOPBACK = "127.0.0.1"


def recording_path(session: Path) -> Path:
    """The ``session.rrd`` of a session folder (or the file itself).

    Raises:
        ConfigError: There is no recording there.
    """
    path = session / RECORDING if session.is_dir() else session
    if not path.is_file():
        raise ConfigError(
            session, "", f"no {RECORDING} here: record a session with `cell run CONFIG --record`"
        )
    return path


def viewer_binary() -> Path:
    """The Rerun viewer executable that ships in the ``rerun-sdk`` wheel (run directly, not through
    ``python -m rerun``, whose process would stand between us and the viewer's)."""
    import rerun_cli

    return Path(rerun_cli.__file__).parent / "rerun"


def viewer_command(path: Path, web: bool, port: int, grpc_port: int) -> list[str]:
    """The Rerun command line that shows ``path`` (web: on loopback, at ``port``)."""
    command = [str(viewer_binary()), str(path)]
    if web:
        command += [
            "--web-viewer",
            "--bind",
            LOOPBACK,
            "--web-viewer-port",
            str(port),
            "--port",
            str(grpc_port),
        ]
    return command


def viewer_url(port: int, grpc_port: int) -> str:
    """Where the web viewer shows the recording."""
    source = urllib.parse.quote(f"rerun+http://{LOOPBACK}:{grpc_port}/proxy", safe="")
    return f"http://{LOOPBACK}:{port}/?url={source}"


def replay(session: Path, web: bool, port: int, grpc_port: int) -> int:
    """Run the viewer until it is closed (or interrupted); returns its exit status.

    Raises:
        ConfigError: No recording at ``session``.
        CellError: Rerun is not installed.
    """
    path = recording_path(session)
    require_rerun()
    if web:
        print(f"web viewer: {viewer_url(port, grpc_port)} (Ctrl-C to stop)", flush=True)
    viewer = subprocess.Popen(viewer_command(path, web, port, grpc_port))
    with handling((signal.SIGTERM,), lambda *_: viewer.terminate()):  # the viewer goes with us
        try:
            return viewer.wait()
        except KeyboardInterrupt:
            viewer.terminate()
            viewer.wait()
            return 130
