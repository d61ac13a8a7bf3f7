"""The recorder's process is kept between sessions: one process writes their recordings in turn,
each whole; a changed environment or a failed recording gets a fresh one; the spare ends with the
cell."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from cell import recorder_pool
from cell.config import load_config
from cell.events import Detected, StateChanged
from cell.hand import hand_model
from cell.recording import RECORDING, RecordingCost, RecordingSpec, SessionRecorder
from cell.recording_log import ENTITY
from motion.robots import robot_spec
from tests.cell.test_recording import _running, read_rows
from tests.conftest import REPO


@pytest.fixture(autouse=True)
def no_spare() -> Iterator[None]:
    """Each test starts and ends without a kept recorder."""
    recorder_pool.end_spare()
    yield
    recorder_pool.end_spare()


def _spec(folder: Path, name: str) -> RecordingSpec:
    config = load_config(REPO / "configs" / "ur5_sim.yaml")
    hand = hand_model(robot_spec("ur5").gripper, config.perception, config.motion)
    folder.mkdir()
    return RecordingSpec(folder / RECORDING, name, config.layout, "ur5", np.eye(4), hand, True)


def _record(spec: RecordingSpec, states: list[str]) -> tuple[int, RecordingCost]:
    """A recording of these states; the recorder process's pid and the cost."""
    recorder = SessionRecorder(spec)
    pid = recorder._process.pid
    for i, state in enumerate(states):
        recorder.on_event(StateChanged("tick", "idle", state, 0.1 * i))
    return pid, recorder.close()


def _logged_states(path: Path) -> list[str]:
    return [r["TextLog:text"][0] for r in read_rows(path)["/" + ENTITY["state"]]]


def test_sessions_in_turn_share_one_recorder_and_each_recording_is_whole(tmp_path: Path) -> None:
    first, second = _spec(tmp_path / "a", "a"), _spec(tmp_path / "b", "b")
    pid_a, cost_a = _record(first, ["calibrating", "observing"])
    pid_b, cost_b = _record(second, ["calibrating", "observing", "picking"])
    assert pid_a == pid_b
    assert cost_a.startup_cpu_s > 0.0 and cost_b.startup_cpu_s == 0.0  # started once, charged once
    assert cost_b.process_cpu_s > 0.0
    assert _logged_states(first.path) == ["idle -> calibrating (tick)", "idle -> observing (tick)"]
    assert len(_logged_states(second.path)) == 3


def test_a_changed_environment_or_a_failed_recording_gets_a_fresh_recorder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pid_a, _ = _record(_spec(tmp_path / "a", "a"), ["calibrating"])
    monkeypatch.setenv("RERUN_STRICT", "1")  # read at the process's start: a new process must see it
    pid_b, _ = _record(_spec(tmp_path / "b", "b"), ["calibrating"])
    assert pid_b != pid_a
    failing = SessionRecorder(_spec(tmp_path / "c", "c"))
    assert failing._process.pid == pid_b
    failing.on_event(Detected(None, None, 0.0))  # type: ignore[arg-type]  # a frame it cannot write
    failing.close()
    assert failing._process.poll() is not None  # a failed recording's process is not kept
    pid_d, cost_d = _record(_spec(tmp_path / "d", "d"), ["calibrating"])
    assert pid_d not in (pid_a, pid_b) and cost_d.startup_cpu_s > 0.0
    assert _logged_states(tmp_path / "d" / RECORDING) == ["idle -> calibrating (tick)"]


def test_the_kept_recorder_ends_with_the_cells_process(tmp_path: Path) -> None:
    script = (
        "import sys; from pathlib import Path; from cell import recorder_pool; "
        "from tests.cell.test_recorder_pool import _record, _spec; "
        "pid, _ = _record(_spec(Path(sys.argv[1]), 'a'), ['calibrating']); "
        "spare = recorder_pool._spare; print(pid, spare.popen.pid if spare else None)"
    )
    # Its stderr not captured: the recorder's process (which shares it) cannot hold the run open.
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "a")],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        check=True,
        timeout=120,
    )
    pid, spare = done.stdout.split()[-2:]
    assert spare == pid  # kept as the spare at the session's end ...
    deadline = time.monotonic() + 10.0
    while _running(int(pid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(int(pid))  # ... and ended with the cell's process


def test_an_event_that_will_not_pickle_ends_the_recording_readable_up_to_it(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    spec = _spec(tmp_path / "a", "a")
    recorder = SessionRecorder(spec)
    recorder.on_event(StateChanged("tick", "idle", "calibrating", 0.0))
    recorder.on_event(StateChanged("tick", "idle", lambda: None, 0.1))  # type: ignore[arg-type]
    recorder.on_event(StateChanged("tick", "idle", "observing", 0.2))
    cost = recorder.close()
    failures = [r for r in caplog.records if r.levelname == "ERROR" and "recording to" in r.getMessage()]
    assert len(failures) == 1 and cost.process_cpu_s > 0.0
    assert recorder._process.poll() is not None  # not kept: it ended with its pipe
    assert _logged_states(spec.path) == ["idle -> calibrating (tick)"]  # flushed, up to the bad event
