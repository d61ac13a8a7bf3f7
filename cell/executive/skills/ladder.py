"""The escalation ladder: what the cell tries on one object after failures on it.

``controller.recovery.ladder`` names the rungs, first rung first (default
``[grasp, grasp_other, push, leave]``). An object's rung is the ladder's entry at the number of
failures the memory holds on it (:mod:`cell.executive.memory`; the last rung repeats), so it
climbs with each failure there and starts again at the bottom once the depth around it changes
(it was pushed, a neighbour left, it settled). A rung with nothing to offer this frame (no other
generator's grasp, no feasible push) hands the object to the next rung. Grasps come first across
the objects of a frame; only when none of them can be grasped is a push chosen.

Each rung is a skill: :meth:`Rung.run` plans its action on the attempt's target object
and returns ``planned`` (a grasp), ``push_planned`` or ``failed`` (nothing on this rung).
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from cell.camera_view import arm_in_view
from cell.executive.context import Perceived, SkillContext, Target
from cell.executive.lookahead import Lookahead
from cell.executive.memory import source_of
from cell.executive.place_fill import PlaceFill, PlaceTarget
from cell.executive.rig import Rig
from cell.executive.skill import Skill
from cell.executive.table import Outcome
from core import CellError, FailureKind
from motion.errors import MotionError
from motion.plan import Carry, PickPlan, plan_pick
from motion.push_plan import plan_push
from perception.push import Push, PushPlanner
from perception.types import GraspPose

FloatArray = npt.NDArray[np.float64]


class Rung(Skill):
    """One rung of the ladder. ``grasping`` rungs are tried on every object before any other."""

    grasping: bool = False

    async def run(self, ctx: SkillContext) -> Outcome:
        target = ctx.scene.current_attempt().target
        if target is None:
            raise CellError(f"rung {self.name} without a target (a table error)")
        return await self.act(ctx, target)

    async def act(self, ctx: SkillContext, target: Target) -> Outcome:
        """Plan this rung's action on ``target`` into the scene's attempt, or ``failed``."""
        raise NotImplementedError


class GraspRung(Rung):
    """The best-ranked plannable grasp of the object."""

    name = "grasp"
    grasping = True

    def choices(self, target: Target) -> list[GraspPose]:
        return target.grasps

    async def act(self, ctx: SkillContext, target: Target) -> Outcome:
        rig, attempt = ctx.rig, ctx.scene.current_attempt()
        budget = rig.params.grasp_tries - attempt.grasps_tried  # plans per attempt, all objects
        tries = self.choices(target)[: max(budget, 0)]
        if not tries:
            return Outcome.FAILED
        plan, grasp, refusals = await plan_first(
            rig, tries, ctx.scene.place_fill, attempt.perceived, ctx.scene.lookahead
        )
        attempt.grasps_tried += len(refusals) + (plan is not None)
        attempt.refusals += refusals
        if plan is None or grasp is None:
            return Outcome.FAILED
        attempt.plan, attempt.grasp = plan, grasp
        return Outcome.PLANNED


class GraspOtherRung(GraspRung):
    """A grasp of a generator or kind (vertical, tilted, flush) that has not failed on the object."""

    name = "grasp_other"

    def choices(self, target: Target) -> list[GraspPose]:
        failed = {f.source for f in target.failures}
        return [g for g in target.grasps if source_of(g) not in failed]


class PushRung(Rung):
    """A linear push of the object (:mod:`perception.push`), planned and checked like a pick."""

    name = "push"

    async def act(self, ctx: SkillContext, target: Target) -> Outcome:
        scene, rig = ctx.scene, ctx.rig
        if scene.pushes >= rig.params.max_pushes_per_scene:
            return Outcome.FAILED
        attempt = scene.current_attempt()
        perceived = attempt.perceived
        detector = rig.calibrated.detector
        t0 = time.perf_counter()
        try:
            pushes = PushPlanner(detector.fit, rig.perception.push, detector.background.depth).pushes(
                perceived.frame, perceived.detection.regions, target.region
            )
        finally:
            rig.charge(time.perf_counter() - t0)
        q = rig.kin.clip((await rig.arm.joint_state()).position)  # a hair past a limit it stopped at
        width_now = await rig.gripper.width()
        for push in pushes:
            plan = plan_one_push(rig, q, push, attempt.refusals, width_now)
            if plan is not None:
                attempt.plan, attempt.push = plan, push
                return Outcome.PUSH_PLANNED
            await asyncio.sleep(0)
        return Outcome.FAILED


class LeaveRung(Rung):
    """Leave the object until the depth around it changes: nothing to do on it."""

    name = "leave"

    async def act(self, ctx: SkillContext, target: Target) -> Outcome:
        return Outcome.FAILED


RUNGS: tuple[type[Rung], ...] = (GraspRung, GraspOtherRung, PushRung, LeaveRung)


def plan_one_push(
    rig: Rig, q: FloatArray, push: Push, refusals: list[tuple[FailureKind, str]], width_now_m: float | None
) -> PickPlan | None:
    """The checked motion of ``push`` from joints ``q``, the fingers ``width_now_m`` [m] apart
    (None: fully open), or None (its refusal appended)."""
    from core.gripper import grasp_frame

    t0 = time.perf_counter()
    try:
        return plan_push(
            rig.kin,
            rig.collision,
            q,
            grasp_frame(push.start, push.yaw, push.tilt),
            push.end,
            rig.motion,
            width_now_m,
        )
    except MotionError as exc:
        refusals.append((exc.kind, str(exc)))
        return None
    finally:
        rig.charge(time.perf_counter() - t0)


async def plan_first(
    rig: Rig,
    grasps: list[GraspPose],
    fill: PlaceFill,
    perceived: Perceived | None = None,
    lookahead: Lookahead | None = None,
) -> tuple[PickPlan | None, GraspPose | None, list[tuple[FailureKind, str]]]:
    """The first of ``grasps`` that can be planned (releasing where ``fill`` has room), with its plan, and
    the refusals before it (failure kind and the planner's reason, in the order tried). With
    ``perceived`` (the frame the grasps came from) each plan carries its object out at the height
    the frame allows; a grasp ``lookahead`` planned from where the arm stands is taken from it
    (released where the lookahead chose)."""
    q = rig.kin.clip((await rig.arm.joint_state()).position)  # a hair past a limit it stopped at
    width_now = await rig.gripper.width()
    release_clear = None
    if rig.params.concurrency and rig.calibration is not None:
        view, radius = rig.calibration.view, rig.params.arm_radius_m
        release_clear = lambda q: not arm_in_view(rig.kin, q, view, radius)  # noqa: E731
    refusals: list[tuple[FailureKind, str]] = []
    for grasp in grasps:
        ahead = None
        if lookahead is not None and perceived is not None:
            ahead = await lookahead.take(grasp, perceived.detection, q, width_now)
        if isinstance(ahead, PickPlan):
            return ahead, grasp, refusals
        if isinstance(ahead, MotionError):
            refusals.append((ahead.kind, str(ahead)))
            continue
        t0 = time.perf_counter()
        try:
            place, carry = release_for(rig, fill, perceived, grasp)
            plan = plan_pick(
                rig.kin,
                rig.collision,
                q,
                grasp.tcp_pose(),
                grasp.opening,
                place.position,
                rig.motion,
                carry,
                width_now,
                release_clear,
            )
            return plan, grasp, refusals
        except MotionError as exc:
            refusals.append((exc.kind, str(exc)))
        finally:
            rig.charge(time.perf_counter() - t0)
        await asyncio.sleep(0)  # commands (an e-stop) are served between plans
    return None, None, refusals


def release_for(
    rig: Rig,
    fill: PlaceFill,
    perceived: Perceived | None,
    grasp: GraspPose,
    pending: tuple[int, float] | None = None,
) -> tuple[PlaceTarget, Carry | None]:
    """Where ``grasp``'s object goes in the place bin (a spot with room for it as carried,
    ``pending`` on its way there: :meth:`PlaceFill.choose`), and the carry there (None without
    the frame)."""
    carry = carry_of(rig, perceived, grasp) if perceived is not None else None
    half = max(carry.held_size_m) / 2.0 if carry is not None else grasp.opening / 2.0
    place = rig.place_target(fill, half, pending)
    return place, None if carry is None else replace(carry, place_pile_m=place.pile_m)


def carry_of(rig: Rig, perceived: Perceived, grasp: GraspPose) -> Carry:
    """What ``grasp`` carries out of the bin, from the frame alone: its object hangs to the floor
    below the TCP and is as wide as its blob's box (diagonal, at its top's depth); what stays is as
    tall as the tallest other blob."""
    regions = perceived.detection.regions
    fx = perceived.frame.intrinsics.fx
    own = next((r for r in regions if r.label == grasp.rect.region), None)
    side = grasp.opening
    if own is not None:
        side = max(side, float(np.hypot(own.bbox[2], own.bbox[3])) * own.top_depth / fx)
    others = [r.height for r in regions if r.label != grasp.rect.region]
    carry = Carry.of(
        rig.layout, (side, side), grasp.object_height - grasp.approach_depth, max(others, default=0.0)
    )
    return replace(carry, held_above_m=grasp.approach_depth)
