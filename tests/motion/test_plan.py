"""Pick plans: segments join without jumps, and the lift hands its motion to the transfer."""

from __future__ import annotations

import itertools

import numpy as np

from core.gripper import grasp_frame
from motion.plan import PlanParams, plan_pick
from tests.motion.test_ik import cell


def test_lift_and_transfer_join_in_motion_where_that_is_faster_and_segments_are_continuous() -> None:
    kin, layout = cell("ur5")
    b, place = layout.pick_bin, layout.place_bin  # type: ignore[attr-defined]
    handed_over = 0
    for yaw in (-1.2, -0.4, 0.3, 1.0):
        plan = plan_pick(
            kin,
            None,
            np.array(kin.spec.observe),
            grasp_frame(np.array([b.center[0], b.center[1], 0.03]), yaw),
            0.06,
            np.array([place.center[0], place.center[1], 0.05]),
            PlanParams(),
        )
        lift, transfer = plan.step("lift").trajectory, plan.step("transfer").trajectory
        assert lift is not None and transfer is not None
        # The transfer starts from exactly the lift's final motion (at rest or not).
        np.testing.assert_allclose(transfer.velocities[0], lift.velocities[-1], atol=1e-9)
        handed_over += bool(np.abs(lift.velocities[-1]).max() > 0.01)
        moves = [s.trajectory for s in plan.steps if s.trajectory is not None]
        for a, c in itertools.pairwise(moves):
            np.testing.assert_allclose(c.positions[0], a.positions[-1], atol=1e-6)
        for traj in moves:
            assert np.all(np.abs(traj.velocities) <= kin.limits.velocity + 1e-6)
    assert handed_over >= 1  # the moving hand-over is the faster choice for some grasps
