"""The controller on fake devices: transitions, retry rule, commands, faults, journal."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest

from cell.controller import CellFault, Controller
from cell.controller_params import ControllerParams
from cell.hardware import CellDrivers
from cell.journal import Journal, read_journal
from cell.metrics import compute_metrics
from drivers.errors import DriverError
from drivers.layout import CellLayout
from motion.plan import PlanParams
from perception.pipeline import PerceptionParams
from tests.cell.fakes import FakeArm, FakeBin, FakeCamera, FakeGripper, FakeWorld

THREE_BOXES = [(290, 200, 30, 40, 0.05), (360, 260, 34, 28, 0.04), (250, 280, 28, 36, 0.03)]


def make(
    tmp_path: Path, boxes: list | None = None, grips: list[bool] | None = None, **params: object
) -> tuple[Controller, FakeArm, FakeGripper, FakeBin, Journal]:
    world = FakeWorld()
    bin_ = FakeBin(list(boxes or []))  # empty while calibrating; tests fill it after
    arm, gripper = FakeArm(world), FakeGripper(bin_, world, grips)
    drivers = CellDrivers(FakeCamera(bin_, world), world, arm, gripper)

    async def setup() -> None:
        for d in drivers.all():
            await d.setup()

    asyncio.run(setup())
    journal = Journal(tmp_path / "journal.jsonl")
    controller = Controller(
        "test-cell",
        drivers,
        CellLayout(),
        PerceptionParams(),
        PlanParams(),
        ControllerParams.model_validate(params),
        journal,
    )
    return controller, arm, gripper, bin_, journal


def states(journal: Journal) -> list[str]:
    return [r["state"] for r in read_journal(journal.path) if r["kind"] == "state"]


def test_clears_three_boxes_through_every_state(tmp_path: Path) -> None:
    controller, _arm, _, bin_, journal = make(tmp_path)

    async def run() -> bool:
        await controller.calibrate()
        bin_.boxes = list(THREE_BOXES)  # objects arrive after the empty-bin background
        return await controller.run_scene(0)

    assert asyncio.run(run())
    assert bin_.boxes == []
    seen = states(journal)
    for state in (
        "calibrating",
        "ready",
        "running_capturing",
        "running_detecting",
        "running_planning",
        *(f"running_executing_{p}" for p in ("approach", "grasp", "lift", "transfer", "place", "retreat")),
        "running_verifying",
        "done",
    ):
        assert state in seen, state
    assert seen[-1] == "done"
    metrics = compute_metrics(read_journal(journal.path))
    assert (metrics.attempts, metrics.successes, metrics.scenes_cleared) == (3, 3, 1)
    # Every journaled transition is a state line: one per machine event, in order.
    assert len(seen) == len([r for r in read_journal(journal.path) if r["kind"] == "state"])


def test_three_consecutive_failures_end_the_scene_without_repeating_a_grasp(tmp_path: Path) -> None:
    controller, _, _, bin_, journal = make(tmp_path, grips=[False, False, False, False])

    async def run() -> bool:
        await controller.calibrate()
        bin_.boxes = list(THREE_BOXES)
        return await controller.run_scene(0)

    assert not asyncio.run(run())
    attempts = [r for r in read_journal(journal.path) if r["kind"] == "attempt"]
    assert [a["failure"] for a in attempts] == ["empty_grasp"] * 3
    assert states(journal)[-1] == "failed"
    grasps = [np.array(a["grasp"]["position_m"][:2]) for a in attempts]
    yaws = [a["grasp"]["yaw_rad"] for a in attempts]
    pairs = [(grasps[i], yaws[i], grasps[j], yaws[j]) for i in range(3) for j in range(i)]
    for pi, yi, pj, yj in pairs:
        same_place = np.linalg.norm(pi - pj) < 0.015
        same_angle = abs((yi - yj + np.pi / 2) % np.pi - np.pi / 2) < np.deg2rad(20)
        assert not (same_place and same_angle), "a failed grasp was repeated"


def test_a_scene_with_no_feasible_grasp_counts_as_a_failed_attempt(tmp_path: Path) -> None:
    # A box 15 cm wide: wider than the gripper's stroke from every side.
    controller, _, _, bin_, journal = make(tmp_path, boxes=[])

    async def run() -> bool:
        await controller.calibrate()
        bin_.boxes = [(260, 180, 120, 120, 0.04)]
        return await controller.run_scene(0)

    assert not asyncio.run(run())
    attempts = [r for r in read_journal(journal.path) if r["kind"] == "attempt"]
    assert len(attempts) == 3 and {a["failure"] for a in attempts} == {"no_feasible_grasp"}


def test_pause_and_resume(tmp_path: Path) -> None:
    controller, _, _, bin_, journal = make(tmp_path)

    async def run() -> bool:
        await controller.calibrate()
        bin_.boxes = list(THREE_BOXES)

        async def after_first(record: object) -> None:
            if controller.state.startswith("running") and record.index == 1:  # type: ignore[attr-defined]
                assert await controller.command("pause") == (True, "accepted")
                asyncio.get_running_loop().call_later(
                    0.05, lambda: asyncio.ensure_future(controller.command("resume"))
                )

        controller.attempt_listeners.append(after_first)
        return await controller.run_scene(0)

    assert asyncio.run(run())
    seen = states(journal)
    assert "paused" in seen
    assert seen.index("paused") < len(seen) - 1 and seen[seen.index("paused") + 1] == "running_capturing"


def test_invalid_command_is_refused_and_changes_nothing(tmp_path: Path) -> None:
    controller, *_ = make(tmp_path)

    async def run() -> tuple[tuple[bool, str], tuple[bool, str], str]:
        await controller.calibrate()
        return await controller.command("resume"), await controller.command("jump"), controller.state

    resume, unknown, state = asyncio.run(run())
    assert resume == (False, "resume is not valid in state ready")
    assert unknown == (False, "unknown command 'jump'")
    assert state == "ready"


def test_estop_mid_motion_stops_the_arm_and_nothing_moves_after(tmp_path: Path) -> None:
    controller, arm, _, bin_, journal = make(tmp_path)

    async def run() -> None:
        await controller.calibrate()
        bin_.boxes = list(THREE_BOXES)

        async def on_execute(n: int) -> None:
            if n == 2:  # the approach of the first pick
                estop = asyncio.ensure_future(controller.command("estop"))
                await asyncio.sleep(0.01)  # the estop cancels us here, mid-motion
                await estop

        arm.before_execute = on_execute
        scene = asyncio.create_task(controller.run_scene(0))
        with pytest.raises(asyncio.CancelledError):
            await scene
        await asyncio.sleep(0.05)  # the estop command finishes

    asyncio.run(run())
    assert controller.state == "stopped"
    assert arm.stops >= 1
    executed = len(arm.executed)
    assert executed == 2  # the cancelled approach never ran
    assert states(journal)[-1] == "stopped"


def test_driver_failure_puts_the_cell_in_fault_with_the_arm_stopped(tmp_path: Path) -> None:
    controller, arm, _, bin_, journal = make(tmp_path)

    async def run() -> None:
        await controller.calibrate()
        bin_.boxes = list(THREE_BOXES)

        async def on_execute(n: int) -> None:
            if n == 2:
                raise DriverError("fake_arm", "connection lost")

        arm.before_execute = on_execute
        await controller.run_scene(0)

    with pytest.raises(CellFault, match="connection lost"):
        asyncio.run(run())
    assert controller.state == "fault"
    assert arm.stops >= 1
    faults = [r for r in read_journal(journal.path) if r["kind"] == "fault"]
    assert faults and "connection lost" in faults[0]["error"]
