"""Linear pushes, checked in full before anything moves, with the pick plan's pieces.

close the fingers (during the move to the pre-grasp where that sweep is clear) -> pre-grasp back
along the hand's approach axis -> straight in to the push's start -> the push stroke along the
floor -> straight back out -> joint move back to observe.
"""

from __future__ import annotations

import numpy as np

from core import StepName
from motion.collision import CellCollisionModel
from motion.kinematics import ArmKinematics
from motion.plan import (
    FloatArray,
    PickPlan,
    PlanParams,
    Step,
    check_plan,
    fingers_beside_first_move,
    from_start_or_home,
)
from motion.trajectory import cartesian_line, joint_move

PUSH_ACCEL_M_S2 = 1.0  # the push stroke is contact: it speeds up no harder than this [m/s^2]


def plan_push(
    kin: ArmKinematics,
    collision: CellCollisionModel | None,
    q_start: FloatArray,
    T_start: FloatArray,
    end_position: FloatArray,
    params: PlanParams | None = None,
    width_now_m: float | None = None,
) -> PickPlan:
    """A linear push, checked: close the fingers, joint move to the pre-grasp distance back along
    the hand's approach axis, straight in to ``T_start`` (4, 4; the TCP at push height, vertical or
    tilted), straight to ``end_position`` (3,) [m], straight back out along the approach axis, joint
    move back to observe.

    The fingers are closed throughout (the collision model's fingers at the closed width plus
    the hand's margin); the push line runs at half the line speed. They close during the move to
    the pre-grasp where they get there before it ends and that move is clear with them anywhere
    from their opening now, ``width_now_m`` [m] (None: fully open), to closed; else before it.

    Raises:
        Unreachable, LimitViolation, PlanCollision: The first check that fails.
    """
    params = params or PlanParams()
    return from_start_or_home(
        kin,
        T_start,
        params,
        q_start,
        lambda q_above, T_above, T_down: _push_from(
            kin, collision, q_start, q_above, T_above, T_down, end_position, params, width_now_m
        ),
    )


def _push_from(
    kin: ArmKinematics,
    collision: CellCollisionModel | None,
    q_start: FloatArray,
    q_above: FloatArray,
    T_above: FloatArray,
    T_down: FloatArray,
    end_position: FloatArray,
    params: PlanParams,
    width_now_m: float | None,
) -> PickPlan:
    """:func:`plan_push` from the backed-off pose ``T_above`` (joints ``q_above``), checked."""
    spec, dt, scale = kin.spec, params.control_dt_s, params.speed_scale
    joints = spec.arm_joints
    observe = np.array(spec.observe)
    T_end = T_down.copy()
    T_end[:3, 3] = end_position
    T_rise = T_end.copy()
    T_rise[:3, 3] = end_position + (T_above[:3, 3] - T_down[:3, 3])  # back out as it came in
    speed, accel = params.line_speed_m_s, params.line_accel_m_s2
    down = cartesian_line(kin, q_above, T_above, T_down, dt, speed, accel, "approach")
    stroke_accel = min(accel, PUSH_ACCEL_M_S2)
    push = cartesian_line(kin, down.positions[-1], T_down, T_end, dt, 0.5 * speed, stroke_accel, "push")
    rise = cartesian_line(kin, push.positions[-1], T_end, T_rise, dt, speed, accel, "lift")
    closed = spec.gripper.closed_width_m
    plan = PickPlan(
        steps=[
            Step(StepName.CLOSE, gripper="close"),
            Step(StepName.PREGRASP, joint_move(q_start, q_above, kin.limits, joints, dt, scale, "pregrasp")),
            Step(StepName.APPROACH, down),
            Step(StepName.PUSH, push),
            Step(StepName.LIFT, rise),
            Step(
                StepName.RETREAT,
                joint_move(rise.positions[-1], observe, kin.limits, joints, dt, scale, "retreat"),
            ),
        ],
        grasp_yaw=float(np.arctan2(T_down[1, 0], T_down[0, 0])),
        T_grasp=T_down,
    )
    swept = fingers_beside_first_move(collision, plan.steps, spec.gripper, width_now_m, closed, params)
    check_plan(collision, plan.steps, closed, closed, params, skip=swept)
    return plan
