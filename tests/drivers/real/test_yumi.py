"""The YuMi driver over EGM against a loopback controller (abb-robot-client's real EGM client
and protobuf messages on UDP), with a fake of its RWS object."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator

import numpy as np
import pytest

from core import ExecutionOutcome, JointTrajectory
from core.errors import DriverError
from drivers.real.yumi import YumiArm, YumiArmParams, YumiGripper, YumiGripperParams, from_egm_degrees
from motion.robots import robot_spec
from motion.trajectory import joint_move
from tests.drivers.real.egm_robot import FakeYumi, degrees, free_udp_port, install_rws

SPEC = robot_spec("yumi")
OBSERVE = np.array(SPEC.observe)


@pytest.fixture
def yumi(monkeypatch: pytest.MonkeyPatch) -> Iterator[FakeYumi]:
    axes, external = degrees(OBSERVE)
    robot = FakeYumi(port=free_udp_port(), robot_axes_deg=axes, external_deg=external).start()
    install_rws(monkeypatch, robot)
    yield robot
    robot.close()


def arm(robot: FakeYumi, **params: object) -> YumiArm:
    base = {"host": "127.0.0.1", "egm_port": robot.port, "speed_scaling": 1.0, "feedback_timeout_s": 0.2}
    return YumiArm("yumi", YumiArmParams.model_validate({**base, **params}))


def move(q_from: np.ndarray, q_to: np.ndarray) -> JointTrajectory:
    return joint_move(q_from, q_to, SPEC.limits, SPEC.arm_joints, 0.004)


def robot_q(robot: FakeYumi) -> np.ndarray:
    return from_egm_degrees(np.array(robot.robot_axes_deg), np.array(robot.external_deg))


def test_joint_order_round_trips_through_egm_numbering() -> None:
    q = np.array([0.1, 0.2, 0.7, 0.3, 0.4, 0.5, 0.6])  # ours: 1, 2, 7, 3, 4, 5, 6
    axes, external = degrees(q)
    assert external == pytest.approx([np.rad2deg(0.7)])
    np.testing.assert_allclose(from_egm_degrees(np.array(axes), np.array(external)), q)


def test_streams_a_trajectory_over_egm_to_its_goal(yumi: FakeYumi) -> None:
    goal = OBSERVE + np.array([0.15, -0.1, 0.05, 0.1, 0.0, -0.1, 0.1])

    async def run() -> tuple[ExecutionOutcome, dict[str, str]]:
        a = arm(yumi)
        await a.setup()
        try:
            result = await a.execute(move(OBSERVE, goal))
            return result.outcome, await a.describe()
        finally:
            await a.shutdown()

    outcome, details = asyncio.run(run())
    assert outcome is ExecutionOutcome.COMPLETED
    np.testing.assert_allclose(robot_q(yumi), goal, atol=0.01)
    assert details["controller"] == "motoron" and details["rapid"] == "running"


def test_a_guard_stop_mid_trajectory_refuses_motion_until_recovery_and_drops_the_goal(yumi: FakeYumi) -> None:
    goal = OBSERVE + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    async def run() -> None:
        a = arm(yumi)
        await a.setup()
        try:
            yumi.motors_off_after_targets = yumi.targets + 60  # ~0.24 s into the move
            stale = move(OBSERVE, goal)
            result = await a.execute(stale)
            assert result.outcome is ExecutionOutcome.PROTECTIVE_STOP and a.protective_stop
            with pytest.raises(DriverError, match="recover"):
                await a.execute(move(result.final_state.position, goal))
            with pytest.raises(DriverError, match="guardstop"):
                await a.recover()  # motors still off: the operator must reset first
            yumi.motors_on = True  # the operator reset the stop
            await a.recover()
            assert yumi.starts == 1 and not a.protective_stop
            with pytest.raises(DriverError, match="re-plan"):
                await a.execute(stale)  # the old goal is never resumed
            fresh = move((await a.joint_state()).position, goal)
            assert (await a.execute(fresh)).outcome is ExecutionOutcome.COMPLETED
        finally:
            await a.shutdown()

    asyncio.run(run())
    np.testing.assert_allclose(robot_q(yumi), goal, atol=0.01)


def test_a_silent_controller_is_a_lost_link(yumi: FakeYumi) -> None:
    async def run() -> None:
        a = arm(yumi)
        await a.setup()
        try:
            yumi.silent = True
            await asyncio.sleep(0.3)
            await a.execute(move(OBSERVE, OBSERVE + 0.05))
        finally:
            await a.shutdown()

    with pytest.raises(DriverError, match="EGM link lost"):
        asyncio.run(run())


def test_no_egm_at_all_names_the_port_and_the_rapid_module(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = FakeYumi(port=free_udp_port(), silent=True).start()  # silent from its first moment
    install_rws(monkeypatch, robot)
    try:
        with pytest.raises(DriverError, match="PickcellEGM"):
            asyncio.run(arm(robot).setup())
    finally:
        robot.close()


def test_the_smart_gripper_answers_through_rapid_variables(yumi: FakeYumi) -> None:
    yumi.object_width_mm = 31.0

    async def run() -> tuple[float, bool, float]:
        g = YumiGripper("grip", YumiGripperParams(host="127.0.0.1", poll_s=0.001))
        await g.setup()
        try:
            await g.open(0.045)
            opened = await g.width()
            grip = await g.close(30.0)
            return opened, grip.holding, grip.width
        finally:
            await g.shutdown()

    opened, holding, width = asyncio.run(run())
    assert opened == pytest.approx(0.045) and holding and width == pytest.approx(0.031)
    assert yumi.variables["pc_grip_force_n"] == 20.0  # clamped to the SmartGripper's maximum
