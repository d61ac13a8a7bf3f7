"""``planning``: the attempt begins; the escalation ladder chooses its action and plans it.

Every object (region) of the frame is a :class:`Target` with its ranked grasps and the failures
the memory holds on it; its rung is the ladder's entry at that count
(:mod:`cell.executive.skills.ladder`). Grasping rungs are tried on every object first, in the
ranking's order; then the other rungs (a push), object by object. The first rung that plans an
action ends the planning: ``planned`` (a pick) or ``push_planned``.

Each grasp the planner refuses (unreachable, a collision in the cell model, a limit) is a
rejection with its reason in the attempt's rejection counts (``planner_<kind>``); when nothing can
be planned the first refusal is the attempt's failure (else ``no_feasible_grasp``). A refused grasp
was never tried on the object, so it does not enter the failure memory. Planning time is charged
to the clock.

Where every grasp (or then every push) is refused from where the arm stands and that is not
observe (its last retreat was skipped: it stands at a release over the place bin, or at the
camera view's edge), the arm moves to observe, if that move is clear, and the same actions are
planned once more from there before the next kind is considered: a joint move from a low release
can sweep a finger through the place bin's wall where the same action plans from observe. The
move is the attempt's ``to_observe`` phase; the failure, where nothing plans from there either,
is the first refusal from observe.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cell.camera_view import arm_in_view, split_for_capture
from cell.executive.context import Attempt, Perceived, SkillContext, Target
from cell.executive.memory import FailureMemory
from cell.executive.rig import Rig
from cell.executive.skill import Skill
from cell.executive.skills.execute import run_recorded
from cell.executive.skills.ladder import Rung
from cell.executive.steps import joint_move_to
from cell.executive.table import Outcome
from core import CellError, FailureKind, FloatArray, JointTrajectory, StepName
from motion.errors import MotionError
from motion.plan import Step, check_collisions
from perception.geometry import region_place
from perception.report import grasp_json
from perception.types import GraspPose

TO_OBSERVE_PHASE = "to_observe"  # the record's phase of a move to observe to plan again
PLANNER_REJECTION = "planner_"  # rejection counts of grasps the planner refused, by failure kind


class PlanPick(Skill):
    """Begin an attempt from the latest detection; the ladder's rungs choose and plan its action."""

    name = "plan"

    def __init__(self, ladder: Sequence[tuple[str, Rung]]) -> None:
        if not ladder:
            raise CellError("the escalation ladder has no rung")
        self.ladder = list(ladder)

    def rungs_of(self, target: Target, grasping: bool) -> list[tuple[str, Rung]]:
        """The rungs ``target`` may use this frame, from its own (the last rung repeats): in the
        grasping pass the grasping rungs it starts with, in the other pass the rest."""
        rungs = self.ladder[min(len(target.failures), len(self.ladder) - 1) :]
        lead = next((i for i, (_, r) in enumerate(rungs) if not r.grasping), len(rungs))
        return rungs[:lead] if grasping else [(n, r) for n, r in rungs[lead:] if not r.grasping]

    async def first_action(
        self, ctx: SkillContext, attempt: Attempt, targets: list[Target]
    ) -> tuple[Outcome, int]:
        """Grasping rungs on every object first, then the others; the first that plans wins.

        Where the planner refused every action of a pass (the grasps, or then the pushes) from
        where the arm stands, away from observe, the arm moves to observe
        (:func:`to_observe_to_plan_again`) and that pass is planned once more from there before
        the next. Returns the outcome and how many of the attempt's refusals came before that move
        (0 where the arm did not move: every refusal is from where it stands).
        """
        moved_at: int | None = None
        outcome = Outcome.FAILED
        for grasping in (True, False):
            refused = len(attempt.refusals)
            outcome = await self.pass_of(ctx, attempt, targets, grasping)
            if (
                outcome is Outcome.FAILED
                and moved_at is None
                and len(attempt.refusals) > refused
                and await to_observe_to_plan_again(ctx)
            ):
                moved_at, attempt.grasps_tried = len(attempt.refusals), 0  # a new start, a new budget
                outcome = await self.pass_of(ctx, attempt, targets, grasping)
            if outcome is not Outcome.FAILED:
                break
        return outcome, moved_at or 0

    async def pass_of(
        self, ctx: SkillContext, attempt: Attempt, targets: list[Target], grasping: bool
    ) -> Outcome:
        """The grasping rungs (or the others) on every object in turn; the first that plans wins."""
        for target in targets:
            for name, rung in self.rungs_of(target, grasping):
                attempt.target = target
                outcome = await rung.run(ctx)
                if outcome is not Outcome.FAILED:
                    attempt.record.rung = name
                    return outcome
        return Outcome.FAILED

    async def run(self, ctx: SkillContext) -> Outcome:
        scene, rig = ctx.scene, ctx.rig
        perceived = scene.perceived
        if perceived is None:
            raise CellError("planning entered without a detection (a table error)")
        attempt = ctx.begin_attempt(perceived)
        record, detection = attempt.record, perceived.detection
        try:
            outcome, moved_at = await self.first_action(
                ctx, attempt, targets_of(rig, perceived, scene.memory)
            )
        finally:
            scene.drop_lookahead()  # planned (or not at all): the lookahead's other plans are not needed
        for kind, _ in attempt.refusals:
            key = f"{PLANNER_REJECTION}{kind.value}"
            record.rejected[key] = record.rejected.get(key, 0) + 1
        if outcome is Outcome.FAILED:
            attempt.target = None
            if attempt.refusals:  # the first refusal from where the arm stands now
                record.failure, record.detail = attempt.refusals[min(moved_at, len(attempt.refusals) - 1)]
            else:
                nan = record.rejected.get("nan_depth", 0)
                only_nan = nan > 0 and nan == sum(record.rejected.values())
                record.failure = FailureKind.NAN_DEPTH if only_nan else FailureKind.NO_FEASIBLE_GRASP
                record.detail = detection.reason or "no action on any object (every object left or refused)"
            return Outcome.FAILED
        if attempt.push is not None:
            scene.pushes += 1
            scene.pushes_in_a_row += 1
            record.action, record.push = "push", {**attempt.push.as_json(), "in_a_row": scene.pushes_in_a_row}
            attempt.steps = list(attempt.plan.steps) if attempt.plan is not None else []
            return outcome
        grasp, plan = attempt.grasp, attempt.plan
        if grasp is None or plan is None:
            raise CellError(f"rung {record.rung} planned nothing (a rung error)")
        scene.pushes_in_a_row = 0
        record.grasp = grasp_json(grasp)
        if rig.params.concurrency:
            attempt.steps, attempt.capture_at = split_for_capture(
                plan.steps, rig.kin, rig.calibrated.view, rig.params.arm_radius_m
            )
            if attempt.capture_at is StepName.RETREAT_OUT:
                short = retreat_to_view_edge(rig, attempt.steps)
                if short is not None:
                    attempt.steps, attempt.capture_at = short, None
        else:
            attempt.steps = list(plan.steps)
        return Outcome.PLANNED


def targets_of(rig: Rig, perceived: Perceived, memory: FailureMemory) -> list[Target]:
    """The objects of ``perceived``'s frame: those with grasps in the ranking's order, then the
    rest, highest first; the fewer failures ``memory`` holds on an object, the earlier."""
    frame, detection = perceived.frame, perceived.detection
    by_region: dict[int, list[GraspPose]] = {}
    for grasp in detection.grasps:
        by_region.setdefault(grasp.rect.region, []).append(grasp)
    regions = {r.label: r for r in detection.regions}
    ranked = list(by_region)
    rest = sorted(
        (label for label in regions if label not in by_region), key=lambda label: -regions[label].height
    )
    floor = rig.params.min_region_px_cleared
    targets = []
    for label in ranked + rest:
        region = regions.get(label)
        if region is None or region.area < floor:
            continue
        place = region_place(region, frame.T_world_camera, frame.intrinsics)
        targets.append(Target(region, place, by_region.get(label, []), memory.failures_at(place)))
    # Objects with fewer remembered failures first (stable: the ranking's order within a count):
    # a failed object waits while others can be picked, and the scene may free it meanwhile.
    return sorted(targets, key=lambda t: len(t.failures))


async def to_observe_to_plan_again(ctx: SkillContext) -> bool:
    """Move to observe where the planner refused every action of a kind (every grasp, every push)
    from where the arm stands and the arm is elsewhere (its last retreat was skipped or cut short:
    it stands at a release, or at the camera view's edge); True once there, False where it is
    there already or that move is not clear of the cell.

    A joint move from a low release over the place bin to a pre-grasp can sweep a finger through
    the place bin's wall; from observe the same grasps plan. The frame needs no retaking: the arm
    was out of the camera's view when it was taken and still is.

    Raises:
        DriverError: The move did not complete.
    """
    rig = ctx.rig
    q = (await rig.arm.joint_state()).position
    if rig.at_observe(q):
        return False
    move = checked_rest_move(rig, q, np.array(rig.kin.spec.observe), await rig.gripper.width())
    if move is None:
        return False
    await run_recorded(ctx, Step(StepName.RETREAT, move), TO_OBSERVE_PHASE)
    return True


def retreat_to_view_edge(rig: Rig, steps: list[Step]) -> list[Step] | None:
    """The steps with the retreat ending, at rest, where the arm first leaves the camera's view
    (None where that move is not clear of the cell).

    Where the arm still covers the pick bin at the release, the next frame can only be taken on
    the way back to observe; the rest of that way is not needed: the frame is taken there, at
    rest, and the next action starts from there.
    """
    names = [s.name for s in steps]
    first = steps[names.index(StepName.RETREAT)].trajectory
    if first is None:
        return None
    release = next(s for s in steps if s.name == StepName.RELEASE)
    move = checked_rest_move(rig, first.positions[0], first.positions[-1], release.width_m)
    if move is None:
        return None
    return [s for s in steps if s.name not in (StepName.RETREAT, StepName.RETREAT_OUT)] + [
        Step(StepName.RETREAT, move)
    ]


def leave_view(rig: Rig, q: FloatArray, opening_m: float) -> JointTrajectory | None:
    """From joints ``q`` toward observe, ending at rest where the arm first leaves the camera's
    view (None: it leaves only at observe, or that move is not clear of the cell)."""
    way = joint_move_to(rig.kin, rig.motion, q, np.array(rig.kin.spec.observe), StepName.RETREAT)
    view, radius = rig.calibrated.view, rig.params.arm_radius_m
    cut = next(
        (i for i in range(1, len(way.times) - 1) if not arm_in_view(rig.kin, way.positions[i], view, radius)),
        None,
    )
    return None if cut is None else checked_rest_move(rig, q, way.positions[cut], opening_m)


def checked_rest_move(
    rig: Rig, q_from: FloatArray, q_to: FloatArray, opening_m: float
) -> JointTrajectory | None:
    """A joint move from rest to rest, the fingers ``opening_m`` [m] apart, if it plans and is
    clear of the cell (None: not). ``q_from`` is clipped to the joint limits first: an arm that
    stopped at a limit can stand a hair past it."""
    rig.collision.set_opening(opening_m, margin=False)
    try:
        move = joint_move_to(rig.kin, rig.motion, rig.kin.clip(q_from), q_to, StepName.RETREAT)
        check_collisions(rig.collision, Step(StepName.RETREAT, move), rig.motion.collision_step_s)
    except MotionError:
        return None
    return move
