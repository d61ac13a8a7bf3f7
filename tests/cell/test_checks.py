"""``cell check`` refuses what ``cell run`` would crash on, naming the file, the key and the reason,
and warns about a bus anyone on the network could command."""

from __future__ import annotations

from pathlib import Path

import pytest

from cell.cli import main
from tests.conftest import UR5_SIM


def variant(tmp_path: Path, old: str, new: str, extra: str = "") -> Path:
    text = UR5_SIM.read_text()
    assert old in text
    path = tmp_path / "cell.yaml"
    path.write_text(text.replace(old, new) + extra)
    return path


@pytest.mark.parametrize(
    ("old", "new", "extra", "key", "reason"),
    [
        (
            "cell_id: ur5-sim",
            "cell_id: ur5-sim",
            "\nbus:\n  listen: [not-an-endpoint]\n",
            "bus.listen[0]",
            "not a Zenoh endpoint",
        ),
        (
            "cell_id: ur5-sim",
            "cell_id: ur5-sim",
            "\nbus:\n  connect: ['tcp/127.0.0.1:99999']\n",
            "bus.connect[0]",
            "not a Zenoh endpoint",
        ),
        (
            "inner_size: [0.40, 0.30]",
            "inner_size: [-0.40, 0.30]",
            "",
            "layout.pick_bin.inner_size[0]",
            "greater than 0",
        ),
        (
            "size: [0.28, 0.08, 0.06]",
            "size: [0.28, 0.0, 0.06]",
            "",
            "layout.obstacles[0].size[1]",
            "greater than 0",
        ),
        ("xyz: [0.45, -0.25, 0.80]", "xyz: [0.45, -0.25, -0.30]", "", "camera.pose", "behind the camera"),
        (
            "xyz: [0.45, -0.25, 0.80]",
            "xyz: [0.45, -0.25, 0.40]",
            "",
            "camera.pose",
            "sees only part of the pick bin",
        ),
        (
            "xyz: [0.45, -0.25, 0.80]",
            "xyz: [0.75, -0.25, 0.80]",
            "",
            "camera.pose",
            "sees only part of the pick bin",
        ),
        (
            "base_xyz: [0.0, 0.0, 0.0]",
            "base_xyz: [-0.9, 0.0, 0.0]",
            "",
            "layout.pick_bin",
            "out of the ur5's reach",
        ),
    ],
)
def test_cell_check_refuses_a_config_that_would_crash_at_run_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, extra: str, key: str, reason: str
) -> None:
    path = variant(tmp_path, old, new, extra)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: {key}: ") and reason in err
    assert "Traceback" not in err


def test_cell_run_refuses_it_before_a_session_folder_exists(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = variant(tmp_path, "inner_size: [0.40, 0.30]", "inner_size: [-0.40, 0.30]")
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path)]) == 2
    assert not (tmp_path / "runs").exists()


def test_listening_beyond_loopback_without_authentication_is_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = variant(tmp_path, "cell_id: ur5-sim", "cell_id: ur5-sim", "\nbus:\n  listen: [tcp/0.0.0.0:7447]\n")
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "nothing authenticates commands" in err
    assert main(["check", str(UR5_SIM)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_the_shipped_sim_configs_pass(capsys: pytest.CaptureFixture[str]) -> None:
    for robot in ("ur5", "baxter", "yumi"):
        assert main(["check", str(UR5_SIM.parent / f"{robot}_sim.yaml")]) == 0
