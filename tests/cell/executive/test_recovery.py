"""A new behaviour is one skill and one config line: recovery skills resolved by name."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from cell.config import load_config
from core import ConfigError
from tests.cell.executive import recovery_probe
from tests.cell.fakes import THREE_BOXES, Grip, make_cell
from tests.conftest import UR5_SIM


def config_with(tmp_path: Path, recovery: str) -> Path:
    text = UR5_SIM.read_text() + f"\ncontroller:\n  recovery:\n{recovery}"
    path = tmp_path / "cell.yaml"
    path.write_text(text)
    return path


def test_a_recovery_skill_from_a_test_module_runs_after_an_empty_grasp_through_config_alone(
    tmp_path: Path,
) -> None:
    probe = "tests.cell.executive.recovery_probe:Wiggle"
    recovery = f"    empty_grasp: [open_gripper, '{probe}', retract, return_to_observe]\n"
    config = load_config(config_with(tmp_path, recovery))
    cell = make_cell(tmp_path, grips=[Grip.EMPTY], config=config)
    recovery_probe.RUNS.clear()

    async def run() -> None:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        await cell.controller.run_scene(0)

    asyncio.run(run())
    first, *rest = cell.records("attempt")
    assert first["failure"] == "empty_grasp"
    assert first["recovery"] == ["open_gripper", probe, "retract", "return_to_observe"]
    # It ran after open_gripper, which opened to the attempt's approach opening.
    opening = cell.arm.spec.gripper.clamp_width(first["grasp"]["opening_m"])
    [(index, kind, width)] = recovery_probe.RUNS
    assert (index, kind) == (1, "empty_grasp") and width == pytest.approx(opening, abs=1e-4)
    assert opening < cell.arm.spec.gripper.max_width_m - 1e-3  # not the full opening
    assert rest and all(a["recovery"] == [] for a in rest)  # only after the failure it is bound to
    assert config.controller.recovery["slip"] == ("open_gripper", "return_to_observe")  # defaults stay


@pytest.mark.parametrize(
    ("entry", "key", "reason"),
    [
        (
            "    empty_grasp: [open_gripper, wiggle]\n",
            "controller.recovery.empty_grasp[1]",
            "unknown skill 'wiggle'",
        ),
        (
            "    empty_grasp: ['tests.nowhere:Wiggle']\n",
            "controller.recovery.empty_grasp[0]",
            "does not import",
        ),
        ("    empty_grasp: ['cell.events:Ending']\n", "controller.recovery.empty_grasp[0]", "not a Skill"),
        ("    butterfingers: [open_gripper]\n", "controller.recovery.butterfingers", "Input should be"),
        (
            "    ladder: [grasp, open_gripper]\n",
            "controller.recovery",
            "ladder[1]: 'open_gripper' is not a ladder rung",
        ),
        (
            "    empty_grasp: [open_gripper, push]\n",
            "controller.recovery",
            "empty_grasp[1]: 'push' is a ladder rung",
        ),
        ("    ladder: []\n", "controller.recovery", "at least one rung"),
    ],
)
def test_a_wrong_recovery_entry_is_a_config_error_naming_the_key(
    tmp_path: Path, entry: str, key: str, reason: str
) -> None:
    path = config_with(tmp_path, entry)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert error.value.file == path
    assert error.value.key.startswith(key)
    assert reason in error.value.reason


def test_the_ladder_is_config_and_its_rungs_are_skills(tmp_path: Path) -> None:
    """The default ladder, the thesis's grasp-only cell one line away, and every rung a skill."""
    from cell.executive.registry import ladder_rungs
    from cell.executive.skill import Skill

    default = load_config(UR5_SIM).controller
    assert default.ladder == ("grasp", "grasp_other", "push", "leave")
    assert all(isinstance(rung, Skill) for _, rung in ladder_rungs(default.ladder))
    thesis = load_config(config_with(tmp_path, "    ladder: [grasp]\n")).controller
    assert thesis.ladder == ("grasp",)
    assert thesis.recovery["empty_grasp"] == ("open_gripper", "retract", "return_to_observe")
