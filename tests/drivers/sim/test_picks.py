"""Sim arm and gripper: picks of a 5 cm box over a 3x3 grid at two yaws land in the place bin
(box poses from ground truth, in the test only); bad targets raise typed errors and nothing moves.
"""

from __future__ import annotations

import asyncio
import itertools
from collections.abc import Iterator

import numpy as np
import pytest

from cell.config import load_config
from cell.hardware import CellDrivers, build_drivers
from cell.lab.pick_demo import DemoPick, PickDemo, grid_poses
from core import ExecutionOutcome, ExecutionResult, JointTrajectory, StepName
from core.gripper import grasp_frame
from drivers.sim.arm import SimArm
from motion.errors import PlanCollision, Unreachable
from motion.plan import plan_pick
from motion.trajectory import joint_move
from tests.conftest import REPO
from tests.motion.sampled import assert_within


def connected_cell(robot: str) -> tuple[CellDrivers, PickDemo]:
    config = load_config(REPO / "configs" / f"{robot}_sim.yaml")
    drivers = build_drivers(config)

    async def setup() -> None:
        for d in drivers.all():
            await d.setup()

    asyncio.run(setup())
    assert isinstance(drivers.arm, SimArm) and drivers.gripper is not None
    demo = PickDemo(
        drivers.world,
        drivers.arm,
        drivers.gripper,
        config.layout,
        config.motion,  # type: ignore[arg-type]
        float(drivers.gripper.params.force_n),
    )  # type: ignore[attr-defined]
    return drivers, demo


@pytest.fixture(params=["ur5", "baxter", "yumi"])
def cell(request: pytest.FixtureRequest) -> Iterator[tuple[CellDrivers, PickDemo]]:
    drivers, demo = connected_cell(request.param)
    yield drivers, demo

    async def teardown() -> None:
        for d in reversed(drivers.all()):
            await d.shutdown()

    asyncio.run(teardown())


def test_grid_of_18_picks_lands_at_least_17_in_the_place_bin(cell: tuple[CellDrivers, PickDemo]) -> None:
    _, demo = cell

    async def run() -> list[str]:
        return [(await demo.pick(x, y, yaw)).location for x, y, yaw in grid_poses(demo.layout)]

    locations = asyncio.run(run())
    assert len(locations) == 18
    assert locations.count("place_bin") >= 17, locations


def test_unreachable_and_colliding_targets_raise_and_the_arm_stays_still(
    cell: tuple[CellDrivers, PickDemo],
) -> None:
    _drivers, demo = cell
    arm = demo.arm
    b = demo.layout.pick_bin
    place = np.array([*demo.layout.place_bin.center, 0.05])

    async def run() -> None:
        before = (await arm.joint_state()).position
        with pytest.raises(Unreachable):
            plan_pick(
                demo.kin, demo.collision, before, grasp_frame(np.array([3.0, 0.0, 0.05]), 0.0), 0.05, place
            )
        # A grasp on the bin's near wall, 2 cm below its top edge, fingers along the wall.
        wall_x = b.center[0] - b.inner_size[0] / 2 - b.wall_thickness / 2
        inside_wall = np.array([wall_x, b.center[1], b.floor_thickness + b.wall_height - 0.02])
        with pytest.raises(PlanCollision) as info:
            plan_pick(
                demo.kin,
                demo.collision,
                before,
                grasp_frame(inside_wall, np.pi / 2),
                0.05,
                place,
                demo.plan_params,
            )
        assert info.value.pair[1].startswith("cell/pick_bin")
        demo.world.step(60)
        after = (await arm.joint_state()).position
        np.testing.assert_allclose(after, before, atol=1e-3)

    asyncio.run(run())


async def start_move_home(arm: SimArm) -> tuple[asyncio.Task[ExecutionResult], JointTrajectory]:
    """Start a move to home and let it run for a few event-loop turns."""
    spec = arm.spec
    q0 = (await arm.joint_state()).position
    traj = joint_move(q0, np.array(spec.home), spec.limits, spec.arm_joints, 1 / 120, 0.5)
    task = asyncio.create_task(arm.execute(traj))
    for _ in range(5):
        await asyncio.sleep(0)
    return task, traj


def test_stop_mid_trajectory_brakes_and_reports_stopped() -> None:
    _drivers, demo = connected_cell("ur5")
    arm = demo.arm
    spec = arm.spec

    async def run() -> None:
        task, traj = await start_move_home(arm)
        await arm.stop()
        result = await task
        assert result.outcome is ExecutionOutcome.STOPPED
        assert result.duration_s < traj.duration
        demo.world.step(120)
        state = await arm.joint_state()
        assert np.abs(state.velocity).max() < 0.05
        assert np.abs(state.position - np.array(spec.home)).max() > 0.05  # it did not finish the move

    asyncio.run(run())


def test_cancelling_execute_stops_the_arm() -> None:
    _drivers, demo = connected_cell("ur5")
    arm = demo.arm

    async def run() -> None:
        task, _ = await start_move_home(arm)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        demo.world.step(120)
        assert np.abs((await arm.joint_state()).velocity).max() < 0.05

    asyncio.run(run())


@pytest.mark.parametrize("robot", ["ur5", "yumi"])
def test_picks_one_after_another_blend_open_beside_the_move_and_hold_the_limits(robot: str) -> None:
    """Two picks, the second from the first's release (as the cell does when it knows its next
    grasp): every trajectory the sim arm was given holds the joint limits read off its samples
    (across hand-overs too), the gripper opened while the arm moved, and both boxes land."""
    drivers, demo = connected_cell(robot)
    executed: list[JointTrajectory] = []
    execute = demo.arm.execute

    async def recording(trajectory: JointTrajectory) -> ExecutionResult:
        executed.append(trajectory)
        return await execute(trajectory)

    demo.arm.execute = recording  # type: ignore[method-assign]
    b = demo.layout.pick_bin

    async def picks() -> list[DemoPick]:
        first = await demo.pick(b.center[0] + 0.04, b.center[1] - 0.03, 0.3, retreat=False)
        second = await demo.pick(b.center[0] - 0.05, b.center[1] + 0.04, -0.6, rebuild=False, retreat=False)
        return [first, second]

    async def shutdown() -> None:
        for d in reversed(drivers.all()):
            await d.shutdown()

    try:
        first, second = asyncio.run(picks())
    finally:
        asyncio.run(shutdown())
    assert [first.location, second.location] == ["place_bin", "place_bin"]
    # The second pick set off from where the first released, not from observe.
    release = first.plan.step(StepName.TRANSFER).trajectory.positions[-1]  # type: ignore[union-attr]
    np.testing.assert_allclose(executed[len(executed) // 2].positions[0], release, atol=0.02)
    # The fingers opened during the move to the pre-grasp: the pick took less than its steps in a row.
    assert second.cycle_sim_s < sum(seconds for _, seconds in second.phases) - 0.05
    limits = demo.kin.limits
    for trajectory in executed:
        assert_within([trajectory], limits)
    for before, after in itertools.pairwise(executed):
        if np.any(before.velocities[-1]):  # handed over in motion
            assert_within([before, after], limits)
