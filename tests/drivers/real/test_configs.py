"""The real configs: twins of the sim ones but for the driver sections (and wall drags off);
missing extras and a hand-eye pose that disagrees with the arm's base are clear config errors."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import pytest
import yaml

from cell.config import load_config
from core.errors import ConfigError
from tests.conftest import REPO

DRIVER_SECTIONS = ("world", "camera", "arm", "gripper")
VENDOR = ("rtde_control", "rtde_receive", "rtde_io", "dashboard_client", "pyrealsense2", "pyk4a")


@pytest.fixture
def vendors_present(monkeypatch: pytest.MonkeyPatch) -> None:
    """Stand-ins, so the configs validate as they would with the extras installed."""
    for name in VENDOR:
        monkeypatch.setitem(sys.modules, name, types.ModuleType(name))


@pytest.mark.parametrize("robot", ["ur5", "yumi"])
def test_a_real_config_differs_from_its_sim_twin_only_in_driver_sections(
    robot: str, vendors_present: None
) -> None:
    sim = yaml.safe_load((REPO / "configs" / f"{robot}_sim.yaml").read_text())
    real = yaml.safe_load((REPO / "configs" / f"{robot}_real.yaml").read_text())
    # The deliberate differences beyond the drivers: no wall drags (fingertips pressed onto an
    # object's top) on a stiff position-controlled arm (docs/controller.md), and no hand-overs in
    # motion, since the real drivers end every trajectory at rest (docs/motion.md).
    assert real.pop("perception") == {"push": {"drag_press_m": 0.0}}
    assert "perception" not in sim
    assert real["motion"].pop("blend_speed_m_s") == 0.0
    if not real["motion"]:
        real.pop("motion")
    strip = ("cell_id", *DRIVER_SECTIONS)
    assert {k: v for k, v in sim.items() if k not in strip} == {
        k: v for k, v in real.items() if k not in strip
    }
    assert "world" not in real
    config = load_config(REPO / "configs" / f"{robot}_real.yaml")
    arm = config.drivers["arm"].params
    assert arm.speed_scaling == pytest.approx(0.1)  # type: ignore[attr-defined]


def test_a_missing_extra_names_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("rtde_control", "pyrealsense2"):
        monkeypatch.setitem(sys.modules, name, None)  # as if not installed
    with pytest.raises(ConfigError) as info:
        load_config(REPO / "configs" / "ur5_real.yaml")
    message = str(info.value)
    assert "ur5_real.yaml" in message and "camera.driver" in message
    assert "pip install 'pickcell[realsense]'" in message


def test_a_hand_eye_base_that_disagrees_with_the_arm_is_refused(
    tmp_path: Path, vendors_present: None
) -> None:
    data = yaml.safe_load((REPO / "configs" / "ur5_real.yaml").read_text())
    data["camera"]["robot_base"]["xyz"] = [0.1, 0.0, 0.0]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"camera\.robot_base: must equal the arm's base pose"):
        load_config(path)
