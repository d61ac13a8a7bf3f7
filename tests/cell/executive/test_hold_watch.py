"""Where a carried object was let go: the landing rule, and the grip watched beside a real motion
of the sim UR5 (PyBullet), the fingers closing on nothing part way."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from cell.config import load_config
from cell.executive.hold_watch import Loss, watch_grip
from cell.executive.skills.execute import watched
from cell.hardware import build_drivers
from core import CellLayout
from motion.kinematics import ArmKinematics
from motion.trajectory import joint_move
from tests.conftest import UR5_SIM

PLACE = CellLayout().place_bin  # centre (0.45, 0.30), 0.30 x 0.25 m inside


def test_an_object_let_go_at_rest_over_the_place_bin_falls_into_it() -> None:
    loss = Loss(np.array([0.45, 0.30, 0.25]), np.zeros(3))
    assert loss.landing(PLACE.floor_thickness) == pytest.approx([0.45, 0.30])
    assert loss.falls_into(PLACE)


def test_moving_fast_it_is_carried_past_the_far_wall() -> None:
    """0.24 m above the floor a fall takes 0.22 s: at 1 m/s towards +y it lands 22 cm on, from
    10 cm inside the near wall to 5 cm past the far one."""
    loss = Loss(np.array([0.45, 0.20, 0.25]), np.array([0.0, 1.0, 0.0]))
    assert loss.landing(PLACE.floor_thickness)[1] == pytest.approx(0.20 + np.sqrt(2 * 0.24 / 9.81), abs=1e-9)
    assert not loss.falls_into(PLACE)


def test_let_go_between_the_bins_or_by_a_wall_it_is_dropped() -> None:
    assert not Loss(np.array([0.45, 0.0, 0.25]), np.zeros(3)).falls_into(PLACE)  # between the bins
    assert not Loss(np.array([0.45, 0.17, 0.25]), np.zeros(3)).falls_into(PLACE)  # 5 mm inside the wall


def test_the_watch_finds_where_the_fingers_closed_on_nothing_during_a_motion() -> None:
    config = load_config(UR5_SIM)
    drivers = build_drivers(config)

    async def run() -> tuple[Loss | None, Loss | None, np.ndarray, np.ndarray, float]:
        for d in drivers.all():
            await d.setup()
        arm, gripper, world = drivers.arm, drivers.gripper, drivers.world
        kin = ArmKinematics(arm.spec, arm.T_world_base)
        holds = arm.spec.gripper.closed_width_m + 0.001
        q0 = (await arm.joint_state()).position
        q1 = q0 + np.array([0.6, 0.0, 0.0, 0.0, 0.0, 0.0])  # the shoulder pans: the TCP swings round
        there = joint_move(q0, q1, kin.limits, arm.spec.arm_joints, 1 / 120, 1.0, "transfer")
        back = joint_move(q1, q0, kin.limits, arm.spec.arm_joints, 1 / 120, 1.0, "transfer")
        await gripper.open(0.012)  # as on a 12 mm object: closing takes them 60 ms
        # Fingers apart read as holding: the watch finds nothing and is cancelled with the motion.
        watch = asyncio.ensure_future(watch_grip(arm, gripper, kin, holds, simulated=True))
        await arm.execute(there)
        held = await watched(watch)
        # Back again, the fingers closing once the motion is halfway.
        half = world.now + back.duration / 2

        async def close_halfway() -> None:
            while world.now < half:
                await asyncio.sleep(0)
            await gripper.close(40.0)

        watch = asyncio.ensure_future(watch_grip(arm, gripper, kin, holds, simulated=True))
        closing = asyncio.ensure_future(close_halfway())
        await arm.execute(back)
        await closing
        found = await watched(watch)
        for d in reversed(drivers.all()):
            await d.shutdown()
        return held, found, kin.fk(q1)[:3, 3], kin.fk(q0)[:3, 3], back.duration

    held, found, start, end, duration = asyncio.run(run())
    assert held is None
    assert found is not None
    # Let go part way: away from both ends of the swing, moving (the TCP sweeps at up to ~1 m/s).
    assert np.linalg.norm(found.position - start) > 0.05 and np.linalg.norm(found.position - end) > 0.02
    assert 0.05 < np.linalg.norm(found.velocity) < 3.0
    assert duration > 0.3
