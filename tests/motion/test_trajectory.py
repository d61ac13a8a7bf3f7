"""Trajectories stay inside the robots' limits; a move that would leave them is refused."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motion import trajectory
from motion.errors import LimitViolation
from motion.ik import solve_from
from motion.robots import robot_spec
from motion.trajectory import cartesian_line, concatenate, joint_move, line_duration
from tests.motion.sampled import assert_within
from tests.motion.test_ik import cell

UR5 = robot_spec("ur5")
YUMI = robot_spec("yumi")
DT = 1.0 / 120.0


def configs(spec, n: int):  # type: ignore[no-untyped-def]
    lo, hi = spec.limits.lower, spec.limits.upper
    return st.lists(
        st.lists(st.floats(0.05, 0.95), min_size=len(lo), max_size=len(lo)), min_size=n, max_size=n
    ).map(lambda rows: [lo + np.array(r) * (hi - lo) for r in rows])


@pytest.mark.parametrize("spec", [UR5, YUMI], ids=["ur5", "yumi"])
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_chained_moves_never_exceed_limits(spec, data) -> None:  # type: ignore[no-untyped-def]
    waypoints = data.draw(configs(spec, 4))
    scale = data.draw(st.floats(0.2, 1.0))
    parts = [
        joint_move(a, b, spec.limits, spec.arm_joints, DT, scale, f"seg{i}")
        for i, (a, b) in enumerate(itertools.pairwise(waypoints))
    ]
    traj = concatenate(parts)
    lim = spec.limits
    assert np.all(np.diff(traj.times) > 0)
    assert np.all(traj.positions >= lim.lower - 1e-6) and np.all(traj.positions <= lim.upper + 1e-6)
    assert np.all(np.abs(traj.velocities) <= lim.velocity * scale + 1e-6)
    accel = np.diff(traj.velocities, axis=0) / np.diff(traj.times)[:, None]
    assert np.all(np.abs(accel) <= lim.acceleration * scale * 1.02 + 1e-6)
    np.testing.assert_allclose(traj.positions[-1], waypoints[-1], atol=1e-6)


def test_move_that_would_overshoot_a_position_limit_is_refused() -> None:
    lim = YUMI.limits
    start = lim.upper - 0.02
    # Already moving fast toward the upper limits: braking takes it past them.
    with pytest.raises(LimitViolation) as info:
        joint_move(
            start, start - 0.01, lim, YUMI.arm_joints, DT, 1.0, "overshoot", v_start=lim.velocity * 0.9
        )
    assert info.value.quantity == "position"
    assert info.value.value > info.value.limit


def test_a_displacement_on_ruckigs_profile_boundary_still_plans() -> None:
    """0.1 rad at a = 5 rad/s^2, j = 50 rad/s^3 is exactly 2 a^3 / j^2, where Ruckig's step 1
    fails numerically from some start positions (pantor/ruckig#90); the move must still plan."""
    spec = robot_spec("ur5")
    start = np.array(spec.observe)
    goal = start + np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    move = joint_move(start, goal, spec.limits, spec.arm_joints, 0.008)
    np.testing.assert_allclose(move.positions[-1], goal, atol=1e-6)
    assert move.duration == pytest.approx(0.4, abs=0.01)


def test_a_line_too_fast_for_its_joints_is_retimed_and_a_kinked_one_refused_at_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A smooth line its joints cannot follow at the speed asked runs slower, within the limits
    read off its samples; a line with a kink in its joint path (here: a start 2 mrad off the
    line's first pose, a jump no time law removes) is refused after one retime, not crawled."""
    kin, _ = cell("ur5")
    q0 = np.array(kin.spec.observe)
    T0 = kin.fk(q0)
    T1 = T0.copy()
    T1[:3, 3] += np.array([0.0, 0.0, -0.10])
    dt = 1.0 / 120.0
    slowed = cartesian_line(kin, q0, T0, T1, dt, 4.0, 160.0, "line")  # far faster than its joints allow
    assert slowed.duration > line_duration(0.10, 4.0, 160.0) * 2
    assert_within([slowed], kin.limits)

    solves = 0

    def counted(*args: Any) -> Any:
        nonlocal solves
        solves += 1
        return solve_from(*args)

    monkeypatch.setattr(trajectory, "solve_from", counted)
    line = cartesian_line(kin, q0, T0, T1, dt, 0.25, 2.0, "line")
    smooth = solves
    assert smooth == len(line.times) - 1  # one IK solve a sample: it was not retimed
    kinked = q0.copy()
    kinked[3] += 0.002
    solves = 0
    with pytest.raises(LimitViolation, match="kink"):
        cartesian_line(kin, kinked, T0, T1, dt, 0.25, 2.0, "line")
    assert solves < 5 * smooth  # one retime (three, each slower and denser, before: 48 times)
