"""Pick-and-place plans, checked in full before anything moves, blended where the arm need not stop.

from wherever the arm is (observe, or the last release when the next grasp was known) -> the
pre-grasp back along the grasp's approach axis, passed in motion (the gripper opening meanwhile)
-> straight approach, slowing to rest at the grasp -> close -> straight lift, leaving it moving ->
transfer above the place bin, as low as the carried object clears the rims and what stays in the
bin -> release on arrival -> (where the object let go would land between the fingers) straight up,
the fingertips clear of it -> retreat to observe (the controller may skip it and plan
the next pick from where the arm stands). Every sample
of every segment is within the joint limits (Ruckig extrema, line checks of positions, speeds and
accelerations), every pose was reached by IK, and configurations every ``collision_step_s`` are
checked against the cell model, the fingers at the opening each step plans and the carried object
as a box below the TCP on the transfer.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import JointTrajectory, StepName
from core.gripper import TIP_BELOW_TCP_M, GripperSpec
from core.layout import CellLayout
from core.params import StrictParams
from motion.collision import CellBox, CellCollisionModel
from motion.errors import MotionError, PlanCollision
from motion.ik import solve_grasp
from motion.kinematics import ArmKinematics
from motion.release import depart_line, release_joints
from motion.trajectory import cartesian_line, joint_move, refine

FloatArray = npt.NDArray[np.float64]
Built = TypeVar("Built")


class PlanParams(StrictParams):
    """Heights [m] above the grasp or the table, speeds as a share of the joint limits."""

    pregrasp_height_m: float = Field(0.10, gt=0.0, description="pre-grasp above the grasp [m]")
    safe_height_m: float = Field(
        0.30,
        gt=0.0,
        description="highest transfer height above the table [m]; a carried object's transfer is "
        "as low as the collision model allows",
    )
    place_height_m: float = Field(
        0.20,
        gt=0.0,
        description="highest release above the place point [m]; a carried object is released as "
        "low as it clears the place bin's rim",
    )
    speed_scale: float = Field(1.0, gt=0.0, le=1.0, description="share of the joint limits")
    line_speed_m_s: float = Field(0.25, gt=0.0, le=2.0, description="straight lines from rest to rest")
    blend_speed_m_s: float = Field(
        0.4,
        ge=0.0,
        le=2.0,
        description="TCP speed where a joint move hands over to a straight line (the approach's "
        "entry, the lift's exit) [m/s]; 0 stops there",
    )
    line_accel_m_s2: float = Field(2.0, gt=0.0, le=10.0)
    carry_accel_scale: float = Field(
        1.0,
        gt=0.0,
        le=1.0,
        description="share of the joint acceleration and jerk limits the transfer uses while carrying",
    )
    clearance_m: float = Field(
        0.03, ge=0.0, le=0.2, description="a carried object above the rims and the bin's contents [m]"
    )
    release_gap_m: float = Field(
        0.01,
        ge=0.0,
        le=0.2,
        description="to release, the fingers open to the grasp's approach opening plus this [m] "
        "(an object that turned in the grip may hold them as wide as that opening)",
    )
    control_dt_s: float = Field(1.0 / 120.0, gt=0.0, le=0.1)
    collision_step_s: float = Field(0.02, gt=0.0)


@dataclass(frozen=True)
class Step:
    """One step of a plan: a trajectory, or a gripper action (``open`` to a width [m], ``close``).

    ``overlap``: a gripper action that runs while the next step's motion does (awaited before
    the step after that one); its collision check covered the fingers' whole sweep.
    """

    name: StepName
    trajectory: JointTrajectory | None = None
    gripper: str = ""
    width_m: float = 0.0
    overlap: bool = False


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


@dataclass(frozen=True)
class Carry:
    """What a pick carries out of the bin and what it must clear (all from the layout and the frame).

    Attributes:
        held_size_m: (x, y) extents of the carried object across the TCP's approach axis [m].
        held_below_m: How far it may hang below the TCP along the approach axis [m].
        pick_rim_z, place_rim_z: Heights of the bins' rims [m], world.
        contents: The pick bin's inside up to the top of what stays in it (None: nothing stays).
        place_floor_z: Height of the place bin's floor [m], world.
        place_pile_m: Height of what the controller let go at the release's spot, above that
            floor [m] (0: nothing lies there).
        held_above_m: How far the carried object reaches above the TCP [m] (the grasp's approach
            depth).
    """

    held_size_m: tuple[float, float]
    held_below_m: float
    pick_rim_z: float
    place_rim_z: float
    contents: CellBox | None
    place_floor_z: float = 0.0
    place_pile_m: float = 0.0
    held_above_m: float = 0.0

    @classmethod
    def of(
        cls,
        layout: CellLayout,
        held_size_m: tuple[float, float],
        held_below_m: float,
        contents_height_m: float,
        place_pile_m: float = 0.0,
    ) -> Carry:
        """The carry of an object in ``layout``'s pick bin; ``contents_height_m`` [m] is the top of
        the tallest thing left in the bin above its floor (0: empty), ``place_pile_m`` [m] the
        height of what lies at the release's spot in the place bin (0: nothing)."""
        pick, place = layout.pick_bin, layout.place_bin
        contents = None
        if contents_height_m > 0.0:
            T = np.eye(4)
            T[:3, 3] = (*pick.center, pick.floor_thickness + contents_height_m / 2)
            contents = CellBox("pick_bin_contents", (*pick.inner_size, contents_height_m), T)
        return cls(
            held_size_m,
            max(held_below_m, 0.0),
            pick.floor_thickness + pick.wall_height,
            place.floor_thickness + place.wall_height,
            contents,
            place.floor_thickness,
            max(place_pile_m, 0.0),
        )

    def lift_heights(self, grasp_z: float, params: PlanParams) -> list[float]:
        """TCP heights [m] to end the lift at, lowest first: the carried object's bottom above the
        rim and the contents by the clearance, then higher by 5 cm up to the safe height."""
        top = max(self.pick_rim_z, self.contents_top_z)
        lowest = max(top + self.held_below_m + params.clearance_m, grasp_z + params.clearance_m)
        heights = [lowest]
        while heights[-1] + 0.05 < params.safe_height_m:
            heights.append(heights[-1] + 0.05)
        if heights[-1] < params.safe_height_m:
            heights.append(params.safe_height_m)
        return heights

    @property
    def contents_top_z(self) -> float:
        """Top of what stays in the pick bin [m], world (0, the table, when nothing stays: the
        rim is the higher bound then)."""
        if self.contents is None:
            return 0.0
        return float(self.contents.T_world_box[2, 3] + self.contents.size[2] / 2)

    def release_z(self, place_z: float, params: PlanParams) -> float:
        """TCP height [m] to release at: the object's bottom clear of the place bin's rim and of
        the pile at the spot, within the place point and the place height above it."""
        pile_top = self.place_floor_z + self.place_pile_m
        low = max(self.place_rim_z, pile_top) + self.held_below_m + params.clearance_m
        return float(np.clip(low, place_z, place_z + params.place_height_m))

    def lands_between_fingers(self, release_z: float) -> bool:
        """Would the object, let go at TCP height ``release_z`` [m] onto the pile at its spot,
        still reach up between the fingers, its top above the fingertips? Its fall is the gap
        from its bottom to the pile's top; held, it reaches ``held_above_m`` above the TCP and
        ``TIP_BELOW_TCP_M`` more above the fingertips."""
        fall = release_z - self.held_below_m - (self.place_floor_z + self.place_pile_m)
        return fall < self.held_above_m + TIP_BELOW_TCP_M


# the fingers stand at the release width from the release on
OPEN_AFTER = (StepName.RELEASE, StepName.DEPART, StepName.RETREAT)


def check_collisions(
    collision: CellCollisionModel, step: Step, every_s: float, carry: Carry | None = None
) -> None:
    """Raises PlanCollision at the first sampled configuration of ``step`` inside the cell (with
    ``carry``: its carried object too, against the cell and the bin's contents).

    The fingers are where the step has them: ``collision``'s opening is set by the caller.
    """
    traj = step.trajectory
    if traj is None:
        return
    stride = max(1, round(every_s / max(traj.times[1] - traj.times[0], 1e-6))) if len(traj.times) > 1 else 1
    indices = [*list(range(0, len(traj.times), stride)), len(traj.times) - 1]
    for i in indices:
        pair = collision.first_collision(traj.positions[i])
        if pair is None and carry is not None:
            extra = [carry.contents] if carry.contents is not None else []
            pair = collision.held_collision(traj.positions[i], carry.held_size_m, carry.held_below_m, extra)
        if pair is not None:
            raise PlanCollision(step.name, pair, float(traj.times[i]))


def _backed_off(
    kin: ArmKinematics, T: FloatArray, distance_m: float, seeds: list[FloatArray], q_near: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The pose ``distance_m`` [m] back along ``T``'s approach axis, solved (or its half turn,
    whichever is nearer ``q_near``, the joints the move starts from): its joints, that pose, and
    ``T`` turned the same way."""
    T_back = T.copy()
    T_back[:3, 3] = T[:3, 3] - distance_m * T[:3, 2]
    q_back, T_back = solve_grasp(kin, T_back, q_near, seeds)
    q_back = refine(kin, q_back, T_back)  # the straight line from here starts exactly on it
    T_at = T_back.copy()
    T_at[:3, 3] = T[:3, 3]
    return q_back, T_back, T_at


def _approach(
    kin: ArmKinematics,
    q_start: FloatArray,
    q_pre: FloatArray,
    T_pre: FloatArray,
    T_grasp: FloatArray,
    params: PlanParams,
) -> tuple[JointTrajectory, JointTrajectory]:
    """The joint move to the pre-grasp and the straight approach from it: handed over at the blend
    speed where Ruckig can reach that motion within the limits, else stopping at the pre-grasp."""
    dt, scale, joints = params.control_dt_s, params.speed_scale, kin.spec.arm_joints
    speed, accel = params.line_speed_m_s, params.line_accel_m_s2
    if params.blend_speed_m_s > 0.0:
        with contextlib.suppress(MotionError):
            blend = params.blend_speed_m_s
            line = cartesian_line(
                kin, q_pre, T_pre, T_grasp, dt, max(speed, blend), accel, "approach", start_speed=blend
            )
            move = joint_move(
                q_start, q_pre, kin.limits, joints, dt, scale, "pregrasp", v_goal=line.velocities[0]
            )
            return move, line
    line = cartesian_line(kin, q_pre, T_pre, T_grasp, dt, speed, accel, "approach")
    return joint_move(q_start, q_pre, kin.limits, joints, dt, scale, "pregrasp"), line


def from_start_or_home(
    kin: ArmKinematics,
    T_target: FloatArray,
    params: PlanParams,
    q_start: FloatArray,
    build: Callable[[FloatArray, FloatArray, FloatArray], Built],
) -> Built:
    """``build(q_back, T_back, T_at)`` for the pose the pre-grasp distance back from ``T_target``:
    solved from the start joints (the half turn nearer them: the wrist turns least), else from
    home (the branch further from the joint limits: a redundant arm's IK lands elsewhere).

    Raises:
        MotionError: The first error, when neither builds.
    """
    seeds = [np.array(kin.spec.home), np.array(kin.spec.observe)]
    first: MotionError | None = None
    tried: list[FloatArray] = []
    for q_near in (q_start, np.array(kin.spec.home)):
        try:
            q_back, T_back, T_at = _backed_off(kin, T_target, params.pregrasp_height_m, seeds, q_near)
            if any(np.allclose(q_back, q) for q in tried):
                continue
            tried.append(q_back)
            return build(q_back, T_back, T_at)
        except MotionError as exc:
            first = first or exc
    assert first is not None
    raise first


def _lift_and_transfer(
    kin: ArmKinematics,
    collision: CellCollisionModel | None,
    q_grasp: FloatArray,
    T_grasp: FloatArray,
    q_place: FloatArray,
    width_m: float,
    params: PlanParams,
    carry: Carry | None,
) -> tuple[JointTrajectory, JointTrajectory]:
    """The lift and the transfer to ``q_place``: the lift ends at the lowest height from which the
    checked transfer clears the cell (with ``carry``; else at the safe height), still rising at
    the blend speed where the transfer can start from that motion (else at rest)."""
    dt, scale, joints = params.control_dt_s, params.speed_scale, kin.spec.arm_joints
    grasp_z = float(T_grasp[2, 3])
    heights = (
        carry.lift_heights(grasp_z, params) if carry is not None else [max(params.safe_height_m, grasp_z)]
    )
    first: MotionError | None = None
    for z in heights:
        T_lift = T_grasp.copy()
        T_lift[2, 3] = z
        # Leaving in motion first (faster); from rest only where that is refused or collides.
        for end_speed in (params.blend_speed_m_s, 0.0) if params.blend_speed_m_s > 0 else (0.0,):
            try:
                lift = cartesian_line(
                    kin,
                    q_grasp,
                    T_grasp,
                    T_lift,
                    dt,
                    max(params.line_speed_m_s, end_speed),
                    params.line_accel_m_s2,
                    "lift",
                    end_speed=end_speed,
                )
                v_start = lift.velocities[-1] if np.any(lift.velocities[-1]) else None
                transfer = joint_move(
                    lift.positions[-1],
                    q_place,
                    kin.limits,
                    joints,
                    dt,
                    scale,
                    "transfer",
                    v_start=v_start,
                    accel_scale=params.carry_accel_scale,
                )
                if collision is not None:
                    collision.set_opening(width_m)
                    check_collisions(collision, Step(StepName.LIFT, lift), params.collision_step_s)
                    check_collisions(
                        collision, Step(StepName.TRANSFER, transfer), params.collision_step_s, carry
                    )
                return lift, transfer
            except MotionError as exc:  # a limit, Ruckig, IK or a collision: the next option
                first = first or exc
    assert first is not None, "no lift height to try"
    raise first


GRIPPER_REPORT_S = 0.15  # a gripper reports a move done this long after its fingers stop [s]


def gripper_move_s(gripper: GripperSpec, from_m: float, to_m: float) -> float:
    """How long the fingers take to go from one opening to another [s] (both fingers moving at
    the spec's speed, and the gripper's report)."""
    return abs(to_m - from_m) / (2.0 * gripper.speed_m_s) + GRIPPER_REPORT_S


def plan_pick(
    kin: ArmKinematics,
    collision: CellCollisionModel | None,
    q_start: FloatArray,
    T_grasp: FloatArray,
    opening_m: float,
    place_position: FloatArray,
    params: PlanParams | None = None,
    carry: Carry | None = None,
    width_now_m: float | None = None,
    release_clear: Callable[[FloatArray], bool] | None = None,
) -> PickPlan:
    """The whole pick and place, checked.

    Args:
        q_start: Joints the plan starts from, at rest [rad].
        T_grasp: (4, 4) TCP pose at closing, world: z the approach, x the closing direction
            (:func:`core.gripper.grasp_frame`); its half turn about z is used if nearer.
        opening_m: Opening to approach with [m] (clipped to the stroke).
        place_position: TCP above the place bin where the object is released [m], world.
        carry: The carried object and the bins it must clear (None: the transfer at the safe height
            and the release at the place height, the object unmodelled).
        width_now_m: The fingers' opening at the start [m] (None: fully open); they move to
            ``opening_m`` during the joint move to the pre-grasp where that sweep is clear.
        release_clear: Whether the arm at given joints leaves the camera's view (a release
            there lets the next frame be taken at once); None: not considered.

    Raises:
        Unreachable, LimitViolation, PlanCollision: The first check that fails.
    """
    params = params or PlanParams()
    spec, dt, scale = kin.spec, params.control_dt_s, params.speed_scale
    joints = spec.arm_joints
    observe = np.array(spec.observe)
    seeds = [np.array(spec.home), observe]
    pregrasp, approach, T_grasp = from_start_or_home(
        kin,
        T_grasp,
        params,
        q_start,
        lambda q_pre, T_pre, T_at: (*_approach(kin, q_start, q_pre, T_pre, T_at, params), T_at),
    )
    yaw = float(np.arctan2(T_grasp[1, 0], T_grasp[0, 0]))
    q_grasp = approach.positions[-1]
    width = spec.gripper.clamp_width(opening_m)
    release_width = spec.gripper.clamp_width(width + params.release_gap_m)
    above_place = place_position + np.array([0.0, 0.0, params.place_height_m])
    if carry is not None:
        above_place[2] = carry.release_z(float(place_position[2]), params)
    q_place = release_joints(kin, above_place, q_grasp, yaw, seeds, params, release_clear)
    lift, transfer = _lift_and_transfer(kin, collision, q_grasp, T_grasp, q_place, width, params, carry)
    # Where the object let go would still stand between the fingers (it lands on the pile at its
    # spot), they rise clear of it before anything moves sideways (motion.release.depart_line).
    departs = carry is not None and carry.lands_between_fingers(float(above_place[2]))
    place_steps = [Step(StepName.DEPART, depart_line(kin, q_place, params))] if departs else []
    q_left = place_steps[-1].trajectory.positions[-1] if place_steps else q_place  # type: ignore[union-attr]
    steps = [
        Step(StepName.OPEN, gripper="open", width_m=width),
        Step(StepName.PREGRASP, pregrasp),
        Step(StepName.APPROACH, approach),
        Step(StepName.CLOSE, gripper="close"),
        Step(StepName.LIFT, lift),
        Step(StepName.TRANSFER, transfer),
        Step(StepName.RELEASE, gripper="open", width_m=release_width),
        *place_steps,
        Step(StepName.RETREAT, joint_move(q_left, observe, kin.limits, joints, dt, scale, "retreat")),
    ]
    # The fingers move to the grasp's opening during the pre-grasp move where they can.
    swept = fingers_beside_first_move(collision, steps, spec.gripper, width_now_m, width, params)
    if collision is not None:
        check_plan(
            collision, steps, width, release_width, params, skip=(StepName.LIFT, StepName.TRANSFER, *swept)
        )
    return PickPlan(steps=steps, grasp_yaw=yaw, T_grasp=T_grasp)


def fingers_beside_first_move(
    collision: CellCollisionModel | None,
    steps: list[Step],
    gripper: GripperSpec,
    width_now_m: float | None,
    to_m: float,
    params: PlanParams,
) -> tuple[StepName, ...]:
    """Run the gripper step ``steps[0]`` (the fingers from ``width_now_m``, None: fully open, to
    ``to_m`` [m]) beside the motion ``steps[1]`` (``overlap``) where the fingers get there before
    that motion ends (else the step after it would wait for them, its hand-over lost) and, with
    ``collision``, the whole motion is clear at openings from one to the other, no further apart
    than a finger is thick (so the finger boxes cover all they sweep); else they move first.

    Returns:
        The motion's name if it was checked here (its end opening included), else ()."""
    motion = steps[1].trajectory
    from_m = gripper.max_width_m if width_now_m is None else gripper.clamp_width(width_now_m)
    if motion is None or gripper_move_s(gripper, from_m, to_m) > motion.duration:
        return ()
    if collision is not None:
        travel = abs(to_m - from_m) / 2.0  # each finger's [m]
        openings = np.linspace(from_m, to_m, max(2, int(np.ceil(travel / gripper.finger_size_m[0])) + 1))
        try:
            for width in sorted(openings, reverse=True):  # the widest first: a collision likeliest
                collision.set_opening(float(width))
                check_collisions(collision, steps[1], params.collision_step_s)
        except PlanCollision:
            return ()
    steps[0] = replace(steps[0], overlap=True)
    return () if collision is None else (StepName(steps[1].name),)


def check_plan(
    collision: CellCollisionModel | None,
    steps: list[Step],
    width_m: float,
    after_m: float,
    params: PlanParams,
    skip: tuple[StepName, ...] = (),
) -> None:
    """Every step but ``skip`` (checked already) against the cell model, the fingers at
    ``width_m`` until the release and ``after_m`` from it on (without the hand model's margin)."""
    if collision is not None:
        for step in steps:
            if step.name in skip:
                continue
            if step.name in OPEN_AFTER:
                collision.set_opening(after_m, margin=False)
            else:
                collision.set_opening(width_m)
            check_collisions(collision, step, params.collision_step_s)
