"""Where the hand releases: the joints over the place bin, chosen for a short transfer and, where
the controller asks, for an arm out of the camera's view (the next frame is then taken at once);
and how it leaves: straight up, clear of the object it let go."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core import JointTrajectory
from motion.errors import MotionError
from motion.ik import solve_grasp, top_down
from motion.kinematics import ArmKinematics
from motion.trajectory import cartesian_line, joint_move, refine

if TYPE_CHECKING:  # motion.plan imports this module
    from motion.plan import PlanParams

FloatArray = npt.NDArray[np.float64]

RELEASE_TURN_STEPS = 4  # release yaws tried between the grasp's and the hand's at observe
WIDE_TURN_STEPS = 12  # with none of those out of view: yaws all round the half turn, this many
FREE_TURN_SLACK = 1.02  # a turn of the wrist is free while the transfer takes no longer than this


def release_joints(
    kin: ArmKinematics,
    above_place: FloatArray,
    q_grasp: FloatArray,
    grasp_yaw: float,
    seeds: list[FloatArray],
    params: PlanParams,
    release_clear: Callable[[FloatArray], bool] | None = None,
) -> FloatArray:
    """Joints to release at ``above_place`` (3,) [m], hand vertical: at the yaw nearest the hand's
    yaw at observe that the transfer can turn to for free (no longer than not turning at all);
    with ``release_clear`` (joints -> whether the arm there is out of the camera's view), the
    clear yaw of those, else the clear yaw with the shortest transfer, else (none of the yaws
    between the grasp's and observe's clear) the clear yaw all round the half turn with the
    shortest transfer, else as without it.

    A release at the grasp's yaw would leave the whole turn back to the next pre-grasp (up to a
    quarter turn, longer than the swing between the bins); the swing hides part of it. A release
    out of the camera's view lets the next frame be taken before the arm retreats.
    """
    observe = np.array(kin.spec.observe)
    T_observe = kin.fk(observe)
    neutral = float(np.arctan2(T_observe[1, 0], T_observe[0, 0]))
    turn = (neutral - grasp_yaw + np.pi / 2) % np.pi - np.pi / 2  # the hand's half-turn symmetry
    dt, scale, joints = params.control_dt_s, params.speed_scale, kin.spec.arm_joints

    def options_at(yaws: list[float]) -> list[tuple[float, FloatArray]]:
        """(transfer duration [s], joints) of each yaw that can be solved, in order."""
        found = []
        for yaw in yaws:
            try:
                # The half turn nearer observe: the wrist comes back toward where it started, so
                # pick after pick it cannot wind up against its limits.
                q, _ = solve_grasp(kin, top_down(above_place, yaw), observe, [q_grasp, *seeds])
            except MotionError:
                continue
            found.append((joint_move(q_grasp, q, kin.limits, joints, dt, scale, "transfer").duration, q))
        return found

    options = options_at([grasp_yaw + turn * k / RELEASE_TURN_STEPS for k in range(RELEASE_TURN_STEPS + 1)])
    if not options:  # no yaw reachable: the grasp's own yaw says why
        return solve_grasp(kin, top_down(above_place, grasp_yaw), q_grasp, seeds)[0]
    base = options[0][0]  # the grasp's own yaw (or the least turn that could be solved)
    free = list(itertools.takewhile(lambda o: o[0] <= FREE_TURN_SLACK * base, options)) or options[:1]
    if release_clear is not None:
        clear = [o for o in options if release_clear(o[1])]
        clear_free = [o for o in free if release_clear(o[1])]
        if clear_free:
            return clear_free[-1][1]
        if not clear:  # a lower release can need a yaw off the way back to observe
            wide = options_at([grasp_yaw + np.pi * k / WIDE_TURN_STEPS for k in range(1, WIDE_TURN_STEPS)])
            clear = [o for o in wide if release_clear(o[1])]
        if clear:
            return min(clear, key=lambda o: o[0])[1]
    return free[-1][1]


# The depart rises the fingers' length plus this above the release [m]: the fingertips clear an
# object that landed on a pile with its top up at the palm.
DEPART_MARGIN_M = 0.01


def depart_line(kin: ArmKinematics, q_release: FloatArray, params: PlanParams) -> JointTrajectory:
    """The move straight up from the release at joints ``q_release`` [rad], from rest to rest
    (a joint move to the pose above; a Cartesian line where its IK does not converge).

    An object let go onto a pile in the place bin can stay between the open fingers; a sideways
    move from there (the retreat, or the next action's first move, its fingers closing beside it)
    drags it over the wall. Rising first by the fingers' length (:data:`DEPART_MARGIN_M` more)
    leaves it where it landed. A joint move to the pose above (its IK from the release's joints)
    is as good as a straight line over a few centimetres and takes the joints' time, not a line's.
    """
    T_up = kin.fk(q_release)
    T_up[2, 3] += kin.spec.gripper.finger_size_m[2] + DEPART_MARGIN_M
    q_up = refine(kin, q_release, T_up)
    if float(np.linalg.norm(kin.fk(q_up)[:3, 3] - T_up[:3, 3])) > 1e-3:  # refine kept q: a line
        return cartesian_line(
            kin,
            q_release,
            kin.fk(q_release),
            T_up,
            params.control_dt_s,
            params.line_speed_m_s,
            params.line_accel_m_s2,
            "depart",
        )
    return joint_move(
        q_release, q_up, kin.limits, kin.spec.arm_joints, params.control_dt_s, params.speed_scale, "depart"
    )
