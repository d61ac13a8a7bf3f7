"""Pick-and-place plans, checked in full before anything moves.

observe -> pre-grasp back along the grasp's approach axis -> straight approach (vertical, or
tilted as the grasp is) -> close -> straight lift to the safe height -> transfer above the place
bin -> open -> retreat to observe. Every sample of every segment is within the joint limits
(Ruckig extrema and line checks), every pose was reached by IK, and configurations every
``collision_step_s`` are checked against the cell model, the fingers at the opening each step
plans (the grasp's opening plus the hand model's margin until the release, fully open after).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import JointTrajectory, StepName
from core.params import StrictParams
from motion.collision import CellCollisionModel
from motion.errors import LimitViolation, PlanCollision
from motion.ik import solve, solve_grasp, top_down
from motion.kinematics import ArmKinematics
from motion.trajectory import cartesian_line, joint_move

FloatArray = npt.NDArray[np.float64]


class PlanParams(StrictParams):
    """Heights [m] above the grasp or the table, speeds as a share of the joint limits."""

    pregrasp_height_m: float = Field(0.10, gt=0.0, description="pre-grasp above the grasp [m]")
    safe_height_m: float = Field(0.30, gt=0.0, description="transfer height above the table [m]")
    place_height_m: float = Field(0.20, gt=0.0, description="release height above the place bin [m]")
    speed_scale: float = Field(0.5, gt=0.0, le=1.0, description="share of the joint limits")
    line_speed_m_s: float = Field(0.25, gt=0.0, le=2.0)
    line_accel_m_s2: float = Field(1.0, gt=0.0, le=10.0)
    control_dt_s: float = Field(1.0 / 120.0, gt=0.0, le=0.1)
    collision_step_s: float = Field(0.02, gt=0.0)


@dataclass(frozen=True)
class Step:
    """One step of a plan: a trajectory, or a gripper action (``open`` to a width [m], ``close``)."""

    name: StepName
    trajectory: JointTrajectory | None = None
    gripper: str = ""
    width_m: float = 0.0


@dataclass
class PickPlan:
    steps: list[Step] = field(default_factory=list)
    grasp_yaw: float = 0.0
    T_grasp: FloatArray = field(default_factory=lambda: np.eye(4))  # the TCP pose used at closing

    @property
    def motion_time_s(self) -> float:
        return sum(s.trajectory.duration for s in self.steps if s.trajectory is not None)

    def step(self, name: StepName) -> Step:
        return next(s for s in self.steps if s.name == name)


OPEN_AFTER = (StepName.RELEASE, StepName.RETREAT)  # the fingers are fully open from the release on


def check_collisions(collision: CellCollisionModel, step: Step, every_s: float) -> None:
    """Raises PlanCollision at the first sampled configuration of ``step`` inside the cell.

    The fingers are where the step has them: ``collision``'s opening is set by the caller.
    """
    traj = step.trajectory
    if traj is None:
        return
    stride = max(1, round(every_s / max(traj.times[1] - traj.times[0], 1e-6))) if len(traj.times) > 1 else 1
    indices = [*list(range(0, len(traj.times), stride)), len(traj.times) - 1]
    for i in indices:
        pair = collision.first_collision(traj.positions[i])
        if pair is not None:
            raise PlanCollision(step.name, pair, float(traj.times[i]))


def _backed_off(
    kin: ArmKinematics, T: FloatArray, distance_m: float, seeds: list[FloatArray]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The pose ``distance_m`` [m] back along ``T``'s approach axis, solved (or its half turn,
    whichever is nearer home): its joints, that pose, and ``T`` turned the same way."""
    T_back = T.copy()
    T_back[:3, 3] = T[:3, 3] - distance_m * T[:3, 2]
    q_back, T_back = solve_grasp(kin, T_back, np.array(kin.spec.home), seeds)
    T_at = T_back.copy()
    T_at[:3, 3] = T[:3, 3]
    return q_back, T_back, T_at


def plan_pick(
    kin: ArmKinematics,
    collision: CellCollisionModel | None,
    q_start: FloatArray,
    T_grasp: FloatArray,
    opening_m: float,
    place_position: FloatArray,
    params: PlanParams | None = None,
) -> PickPlan:
    """The whole pick and place, checked.

    Args:
        T_grasp: (4, 4) TCP pose at closing, world: z the approach, x the closing direction
            (:func:`core.gripper.grasp_frame`); its half turn about z is used if nearer.
        opening_m: Opening to approach with [m] (clipped to the stroke).
        place_position: TCP above the place bin where the object is released [m], world.

    Raises:
        Unreachable, LimitViolation, PlanCollision: The first check that fails.
    """
    params = params or PlanParams()
    spec, dt, scale = kin.spec, params.control_dt_s, params.speed_scale
    joints = spec.arm_joints
    observe = np.array(spec.observe)
    seeds = [np.array(spec.home), observe]
    grasp_position = T_grasp[:3, 3]
    q_pre, T_pre, T_grasp = _backed_off(kin, T_grasp, params.pregrasp_height_m, seeds)
    yaw = float(np.arctan2(T_grasp[1, 0], T_grasp[0, 0]))
    safe = grasp_position.copy()
    safe[2] = max(params.safe_height_m, T_pre[2, 3])
    T_safe = T_grasp.copy()
    T_safe[:3, 3] = safe
    approach = cartesian_line(
        kin, q_pre, T_pre, T_grasp, dt, params.line_speed_m_s, params.line_accel_m_s2, "approach"
    )
    q_grasp = approach.positions[-1]
    # Two ways to go from the grasp to above the place bin; the faster is kept: stop at the safe
    # height, or end the lift still rising at half the line speed and start the transfer from that
    # motion (refused outright when braking from it would leave a joint limit).
    lift_rest = cartesian_line(
        kin, q_grasp, T_grasp, T_safe, dt, params.line_speed_m_s, params.line_accel_m_s2, "lift"
    )
    lift_moving = cartesian_line(
        kin,
        q_grasp,
        T_grasp,
        T_safe,
        dt,
        params.line_speed_m_s,
        params.line_accel_m_s2,
        "lift",
        end_speed=0.5 * params.line_speed_m_s,
    )
    above_place = place_position + np.array([0.0, 0.0, params.place_height_m])
    q_place = solve(kin, top_down(above_place, yaw), lift_rest.positions[-1], seeds)
    options = [
        (lift_rest, joint_move(lift_rest.positions[-1], q_place, kin.limits, joints, dt, scale, "transfer"))
    ]
    with contextlib.suppress(LimitViolation):
        options.append(
            (
                lift_moving,
                joint_move(
                    lift_moving.positions[-1],
                    q_place,
                    kin.limits,
                    joints,
                    dt,
                    scale,
                    "transfer",
                    v_start=lift_moving.velocities[-1],
                ),
            )
        )
    lift, transfer = min(options, key=lambda o: o[0].duration + o[1].duration)
    width = spec.gripper.clamp_width(opening_m)
    plan = PickPlan(
        steps=[
            Step(StepName.OPEN, gripper="open", width_m=width),
            Step(StepName.PREGRASP, joint_move(q_start, q_pre, kin.limits, joints, dt, scale, "pregrasp")),
            Step(StepName.APPROACH, approach),
            Step(StepName.CLOSE, gripper="close"),
            Step(StepName.LIFT, lift),
            Step(StepName.TRANSFER, transfer),
            Step(StepName.RELEASE, gripper="open", width_m=spec.gripper.max_width_m),
            Step(StepName.RETREAT, joint_move(q_place, observe, kin.limits, joints, dt, scale, "retreat")),
        ],
        grasp_yaw=yaw,
        T_grasp=T_grasp,
    )
    _check_plan(collision, plan, spec.gripper.max_width_m, width, params)
    return plan


def _check_plan(
    collision: CellCollisionModel | None, plan: PickPlan, open_m: float, width_m: float, params: PlanParams
) -> None:
    """Every step against the cell model, the fingers at ``width_m`` until the release and
    ``open_m`` from it on."""
    if collision is not None:
        for step in plan.steps:
            if step.name in OPEN_AFTER:
                collision.set_opening(open_m, margin=False)
            else:
                collision.set_opening(width_m)
            check_collisions(collision, step, params.collision_step_s)


def plan_push(
    kin: ArmKinematics,
    collision: CellCollisionModel | None,
    q_start: FloatArray,
    T_start: FloatArray,
    end_position: FloatArray,
    params: PlanParams | None = None,
) -> PickPlan:
    """A linear push, checked: close the fingers, joint move to the pre-grasp distance back along
    the hand's approach axis, straight in to ``T_start`` (4, 4; the TCP at push height, vertical or
    tilted), straight to ``end_position`` (3,) [m], straight back out along the approach axis, joint
    move back to observe.

    The fingers are closed throughout (the collision model's fingers at the closed width plus
    the hand's margin); the push line runs at half the line speed.

    Raises:
        Unreachable, LimitViolation, PlanCollision: The first check that fails.
    """
    params = params or PlanParams()
    spec, dt, scale = kin.spec, params.control_dt_s, params.speed_scale
    joints = spec.arm_joints
    observe = np.array(spec.observe)
    seeds = [np.array(spec.home), observe]
    q_above, T_above, T_down = _backed_off(kin, T_start, params.pregrasp_height_m, seeds)
    T_end = T_down.copy()
    T_end[:3, 3] = end_position
    T_rise = T_end.copy()
    T_rise[:3, 3] = end_position + (T_above[:3, 3] - T_down[:3, 3])  # back out as it came in
    speed, accel = params.line_speed_m_s, params.line_accel_m_s2
    down = cartesian_line(kin, q_above, T_above, T_down, dt, speed, accel, "approach")
    push = cartesian_line(kin, down.positions[-1], T_down, T_end, dt, 0.5 * speed, accel, "push")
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
    _check_plan(collision, plan, closed, closed, params)
    return plan
