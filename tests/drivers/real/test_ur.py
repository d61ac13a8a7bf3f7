"""The UR driver against a fake of ur_rtde's own objects: streaming, stops, recovery, safety."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import numpy as np
import pytest

from cell.executive.controller import CellFault
from core import ExecutionOutcome, JointTrajectory
from core.errors import DriverError
from drivers.real.ur import UrArm, UrArmParams
from motion.robots import robot_spec
from motion.trajectory import joint_move
from tests.cell.fakes import THREE_BOXES, make_cell
from tests.drivers.real.fake_rtde import FakeUrRobot, install

SPEC = robot_spec("ur5")
OBSERVE = np.array(SPEC.observe)


def move(q_from: np.ndarray, q_to: np.ndarray) -> JointTrajectory:
    return joint_move(q_from, q_to, SPEC.limits, SPEC.arm_joints, 0.008)


@pytest.fixture
def robot(monkeypatch: pytest.MonkeyPatch) -> FakeUrRobot:
    fake = FakeUrRobot(q=list(OBSERVE), unlock_refusal_s=0.3)
    install(monkeypatch, fake)
    return fake


def arm(**params: object) -> UrArm:
    return UrArm("ur", UrArmParams.model_validate({"host": "10.0.0.2", "unlock_delay_s": 0.3, **params}))


def test_first_connection_sets_the_speed_slider_and_the_watchdog(robot: FakeUrRobot) -> None:
    async def run() -> dict[str, str]:
        a = arm()
        await a.setup()
        try:
            return await a.describe()
        finally:
            await a.shutdown()

    details = asyncio.run(run())
    assert robot.speed_slider == pytest.approx(0.1) and robot.watchdog_hz == 10.0
    assert details["model"] == "UR5" and details["serial"] == "2019300001"
    assert "control disconnect" in robot.log  # shutdown closed the interfaces


def test_a_trajectory_streams_to_its_goal_kicking_the_watchdog(robot: FakeUrRobot) -> None:
    goal = OBSERVE + np.array([0.2, -0.1, 0.1, 0.0, 0.1, 0.0])

    async def run() -> ExecutionOutcome:
        a = arm(speed_scaling=1.0)
        await a.setup()
        try:
            result = await a.execute(move(OBSERVE, goal))
            return result.outcome
        finally:
            await a.shutdown()

    assert asyncio.run(run()) is ExecutionOutcome.COMPLETED
    np.testing.assert_allclose(robot.q, goal, atol=1e-9)
    assert robot.watchdog_kicks == robot.servos > 10 and robot.servo_stops >= 1


def test_speed_scaling_stretches_the_stream(robot: FakeUrRobot) -> None:
    traj = move(OBSERVE, OBSERVE + 0.3)

    async def servos(scaling: float) -> int:
        a = arm(speed_scaling=scaling)
        await a.setup()
        try:
            before = robot.servos
            robot.q = list(OBSERVE)
            await a.execute(traj)
            return robot.servos - before
        finally:
            await a.shutdown()

    fast = asyncio.run(servos(1.0))
    slow = asyncio.run(servos(0.25))
    assert slow == pytest.approx(4 * fast, rel=0.02)


def test_a_start_mismatch_is_refused_and_nothing_moves(robot: FakeUrRobot) -> None:
    async def run() -> None:
        a = arm()
        await a.setup()
        try:
            await a.execute(move(OBSERVE + 0.02, OBSERVE + 0.2))
        finally:
            await a.shutdown()

    with pytest.raises(DriverError, match="re-plan from the actual joints"):
        asyncio.run(run())
    assert robot.servos == 0


def test_a_trajectory_leaving_the_workspace_is_refused(robot: FakeUrRobot) -> None:
    async def run() -> None:
        a = arm(workspace={"min_xyz": [0.3, -0.2, 0.3], "max_xyz": [0.5, 0.2, 0.5]})
        await a.setup()
        try:
            await a.execute(move(OBSERVE, OBSERVE + 0.1))
        finally:
            await a.shutdown()

    with pytest.raises(DriverError, match="outside the workspace"):
        asyncio.run(run())
    assert robot.servos == 0


def test_a_protective_stop_refuses_motion_until_recovery_then_only_fresh_plans_run(
    robot: FakeUrRobot,
) -> None:
    goal = OBSERVE + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    robot.protective_after_servos = 200  # 0.4 s into a 0.6 s move at 500 Hz

    async def run() -> None:
        a = arm(speed_scaling=1.0)
        await a.setup()
        try:
            stale = move(OBSERVE, goal)
            result = await a.execute(stale)
            assert result.outcome is ExecutionOutcome.PROTECTIVE_STOP and a.protective_stop
            stopped_at = np.array(robot.q)
            assert 0.05 < abs(stopped_at[0] - OBSERVE[0]) < 0.29  # it stopped part-way
            with pytest.raises(DriverError, match="recover"):
                await a.execute(move(stopped_at, goal))
            t0 = time.monotonic()
            await a.recover()
            assert time.monotonic() - t0 >= 0.25  # waited for the controller's unlock delay
            assert robot.unlock_attempts == 1 and not a.protective_stop and robot.script_running
            # The goal planned before the stop is never resumed: it starts where the arm was.
            with pytest.raises(DriverError, match="re-plan"):
                await a.execute(stale)
            fresh = move((await a.joint_state()).position, goal)
            assert (await a.execute(fresh)).outcome is ExecutionOutcome.COMPLETED
        finally:
            await a.shutdown()

    asyncio.run(run())
    np.testing.assert_allclose(robot.q, goal, atol=1e-9)


def test_an_unreachable_robot_is_a_clear_driver_error(robot: FakeUrRobot) -> None:
    robot.reachable = False
    with pytest.raises(DriverError, match=r"cannot connect to 10\.0\.0\.2"):
        asyncio.run(arm().setup())


def test_a_disconnect_mid_pick_puts_the_cell_in_fault_with_the_arm_stopped(
    robot: FakeUrRobot, tmp_path: Path
) -> None:
    cell = make_cell(tmp_path, arm=arm(speed_scaling=1.0))

    async def run() -> None:
        await cell.start()
        try:
            await cell.controller.calibrate()
            cell.bin.boxes = list(THREE_BOXES)
            robot.disconnect_after_servos = robot.servos + 200
            await cell.controller.run_scene(0)
        finally:
            await cell.arm.shutdown()

    with pytest.raises(CellFault, match=r"connection to 10\.0\.0\.2 lost"):
        asyncio.run(run())
    assert cell.controller.state == "fault"
    (fault,) = cell.records("fault")
    assert "lost" in fault["error"]
