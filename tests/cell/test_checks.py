"""``cell check`` refuses what ``cell run`` would crash on, naming the file, the key and the reason
(a pick bin the arm cannot pick from with vertical and tilted grasps among them), and warns about
a bus anyone on the network could command."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cell.checks import check_pick, pick_grasps
from cell.cli import main
from cell.config import load_config
from core.gripper import grasp_frame
from core.layout import BinParams
from core.transforms import T_from_xyz_rpy
from motion.errors import MotionError
from motion.kinematics import ArmKinematics
from motion.robots import robot_spec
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


def test_the_pick_bin_is_checked_with_vertical_grasps_at_every_yaw_and_tilted_ones_at_its_walls() -> None:
    b = BinParams(center=(0.45, -0.25), inner_size=(0.40, 0.30), wall_height=0.1)
    grasps = pick_grasps(b, np.radians(25.0), np.radians(5.0))
    centre = np.array(b.center)
    tilted = [(p, T) for p, T, what in grasps if "tilted" in what]
    assert len(grasps) - len(tilted) == 9 * 4 and len(tilted) == 8 * 5
    tilts = set()
    for p, T in tilted:
        np.testing.assert_allclose(T[:3, 3], p)
        assert abs(T[2, 0]) < 1e-12  # the closing axis stays horizontal: the tilt is about it
        tilt = np.degrees(np.arccos(-T[2, 2]))
        tilts.add(round(float(tilt)))
        # The palm, up the approach axis from the fingertips, leans towards the bin's centre.
        palm = p - 0.1 * T[:3, 2]
        inward = (centre - p[:2]) / np.linalg.norm(centre - p[:2])
        lean = (palm[:2] - p[:2]) / np.linalg.norm(palm[:2] - p[:2])
        np.testing.assert_allclose(lean, inward, atol=1e-9)
    assert tilts == {5, 10, 15, 20, 25}


def test_a_tilted_grasp_can_be_out_of_reach_where_every_vertical_one_is_in() -> None:
    # The YuMi's old pick bin (centre (0.36, -0.20)): at its corner nearest the robot's right the
    # vertical grasps plan, but a grasp tilted 15 degrees towards the centre crosses the
    # shoulder's singularity on its approach.
    config = load_config(UR5_SIM.parent / "yumi_sim.yaml")
    arm = config.drivers["arm"].params
    kin = ArmKinematics(robot_spec("yumi"), T_from_xyz_rpy(arm.base_xyz, arm.base_rpy))  # type: ignore[attr-defined]
    place = np.array([0.17, -0.42, 0.05])  # the old place bin's centre, 4 cm above its floor
    corner = np.array([0.256, -0.288, 0.03])
    for yaw in np.radians([0.0, 45.0, 90.0, 135.0]):
        check_pick(kin, grasp_frame(corner, yaw), place, config.motion)
    inward = np.array([0.36, -0.20]) - corner[:2]
    yaw = float(np.arctan2(inward[0], -inward[1]))
    with pytest.raises(MotionError):
        check_pick(kin, grasp_frame(corner, yaw, np.radians(15.0)), place, config.motion)


def test_cell_check_refuses_the_yumis_old_bins(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (UR5_SIM.parent / "yumi_sim.yaml").read_text()
    for new, old in (
        ("center: [0.24, -0.42]  ", "center: [0.36, -0.20]  "),
        ("center: [0.30, -0.17]", "center: [0.17, -0.42]"),
        ("center: [0.24, -0.42, 0.89]", "center: [0.36, -0.2, 0.89]"),
        ("xyz: [0.24, -0.42, 0.85]", "xyz: [0.36, -0.20, 0.85]"),
    ):
        assert text.count(new) == 1, new
        text = text.replace(new, old)
    path = tmp_path / "cell.yaml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: layout.pick_bin: ") and "out of the yumi's reach" in err
