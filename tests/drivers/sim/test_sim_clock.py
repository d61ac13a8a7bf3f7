"""The sim drivers time their motions by physics steps, so the compute time the controller charged
before a motion (measured, so different from run to run) changes nothing the motion does.

The clock the controller reads is the steps' time plus the charged time. A gripper that watched
that clock for its 0.1 s stall check stopped fingers that stalled at once after 32 steps or after
28, as the charged time's last bits rounded the difference either side of 0.1 s (the charges below
gave 32, 32, 32, 28, 28): the rest of the scene went another way.
"""

from __future__ import annotations

import asyncio

import numpy as np

from cell.config import load_config
from cell.hardware import build_drivers
from drivers.sim.arm import SimArm
from drivers.sim.gripper import SimGripper
from drivers.sim.world import SimWorld
from motion.robots import robot_spec
from motion.trajectory import joint_move
from tests.conftest import REPO

# Compute times charged before each motion [s]: a round one and measured-looking ones.
CHARGES_S = (0.0, 0.0123456789, 0.31415926535, 1.7320508075, 0.05)


def motion_footprint(charge_s: float) -> tuple[int, int, int, bytes]:
    """In a fresh UR5 cell, ``charge_s`` [s] laid on the clock before each motion: the steps an
    open of open fingers, a close on nothing and a short arm move took, and the arm's final joints
    (their bytes: equal means bit for bit)."""
    drivers = build_drivers(load_config(REPO / "configs" / "ur5_sim.yaml"))
    world, arm, gripper = drivers.world, drivers.arm, drivers.gripper
    assert isinstance(world, SimWorld) and isinstance(arm, SimArm) and isinstance(gripper, SimGripper)
    spec = robot_spec("ur5")

    async def run() -> tuple[int, int, int, bytes]:
        for d in drivers.all():
            await d.setup()
        try:
            world.charge(charge_s)
            s0 = world.steps
            await gripper.open(spec.gripper.max_width_m)  # already open: stalls at once
            s1 = world.steps
            world.charge(charge_s)
            await gripper.close(40.0)
            s2 = world.steps
            world.charge(charge_s)
            q0 = (await arm.joint_state()).position
            goal = q0 + np.array([0.1, -0.05, 0.05, 0.0, 0.1, 0.0])
            result = await arm.execute(joint_move(q0, goal, spec.limits, spec.arm_joints, 0.008))
            return s1 - s0, s2 - s1, world.steps - s2, result.final_state.position.tobytes()
        finally:
            for d in reversed(drivers.all()):
                await d.shutdown()

    return asyncio.run(run())


def test_charged_compute_time_does_not_change_what_the_sim_drivers_do() -> None:
    footprints = [motion_footprint(charge) for charge in CHARGES_S]
    assert all(f == footprints[0] for f in footprints), [f[:3] for f in footprints]
