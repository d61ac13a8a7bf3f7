"""``executing_<phase>``: run the plan's steps of one phase, checking the grip as it goes.

Closing on nothing fails the attempt (``empty_grasp``), so does losing the object during the
lift (``slip``); both are judged from the gripper's width alone. Where the plan says the arm has
left the camera's view, the next frame is captured and perceived while the arm moves on.
"""

from __future__ import annotations

import asyncio
import time

import numpy as np

from cell.camera_view import arm_in_view
from cell.executive.context import PerceptionJob, SkillContext
from cell.executive.lookahead import Lookahead
from cell.executive.skill import Skill
from cell.executive.skills.perceive import start_job
from cell.executive.steps import Beside, StepRun, come_to_rest, run_step
from cell.executive.table import Outcome
from core import PHASE_OF_STEP, DriverError, ExecutionOutcome, FailureKind, Phase, StepName
from motion.plan import Step

DONE: dict[Phase, Outcome] = {
    Phase.APPROACH: Outcome.REACHED,
    Phase.GRASP: Outcome.CLOSED,
    Phase.LIFT: Outcome.LIFTED,
    Phase.TRANSFER: Outcome.ARRIVED,
    Phase.PLACE: Outcome.RELEASED,
    Phase.RETREAT: Outcome.RETREATED,
}
TRANSFER_STEPS = (StepName.TRANSFER, StepName.TRANSFER_OUT)


async def run_recorded(ctx: SkillContext, step: Step, phase: str | None = None) -> StepRun:
    """Run one step of the attempt's plan and add its time to the attempt's record (per step,
    under ``phase`` where given, and to the motion time for a trajectory).

    Raises:
        DriverError: A device failed, or the motion did not complete.
    """
    rig, record = ctx.rig, ctx.scene.current_attempt().record
    run = await run_step(step, rig.arm, rig.gripper, rig.params.grip_force_n, rig.now, rig.events)
    key = phase or step.name
    record.phases[key] = round(record.phases.get(key, 0.0) + run.duration_s, 4)
    if step.trajectory is not None:
        record.motion_s += run.duration_s
    if run.outcome is not ExecutionOutcome.COMPLETED:
        raise DriverError(rig.arm.name, f"step {step.name} ended {run.outcome.value}")
    return run


class ExecutePhase(Skill):
    """The steps of one phase of the attempt's plan."""

    def __init__(self, phase: Phase) -> None:
        self.phase = phase
        self.name = f"execute_{phase.value}"

    async def run(self, ctx: SkillContext) -> Outcome:
        if self.phase is Phase.RETREAT and await next_known(ctx):
            # The next frame is perceived already and the arm is out of the camera's view: the
            # next action is planned from here (straight to its pre-grasp), not from observe.
            ctx.scene.current_attempt().record.phases[StepName.RETREAT] = 0.0
            return DONE[self.phase]
        beside = Beside()
        try:
            return await self._steps(ctx, beside)
        finally:
            await beside.cancel()

    async def _steps(self, ctx: SkillContext, beside: Beside) -> Outcome:
        scene, rig = ctx.scene, ctx.rig
        attempt = scene.current_attempt()
        record = attempt.record
        watch = attempt.hold_watch  # where the object left the fingers, if it did, on the way
        for step in attempt.steps:
            name = StepName(step.name)
            if PHASE_OF_STEP[name] is not self.phase:
                continue
            if step.overlap:  # a gripper action beside the next motion
                await beside.start(run_recorded(ctx, step))
                continue
            if name is StepName.RELEASE:
                attempt.held_before_release = await rig.holding()
                q = np.asarray((await rig.arm.joint_state()).position, dtype=float)
                if not attempt.held_before_release:
                    attempt.lost_over_place_bin = watch.lost_over_place_bin(rig, q)
                release_xy = rig.kin.fk(q)[:2, 3]
            if name is attempt.capture_at and scene.job is None and scene.frame is None:
                # The arm has left the camera's view: capture now, perceive while the arm goes on.
                frame, problem = await rig.capture()
                if problem is None:
                    scene.job = start_job(rig, frame, scene.memory)
                    record.windows["next_perception_wall"] = scene.job.wall
                    scene.lookahead = plan_ahead(ctx, scene.job)
                else:  # nothing to perceive: detecting will say so
                    scene.frame, scene.frame_problem = frame, problem
            if name in TRANSFER_STEPS:
                record.windows.setdefault("transfer_wall", [time.time(), 0.0])
                watch.start(rig)
            try:
                run = await run_recorded(ctx, step)
            finally:
                await watch.stop()
            await beside.join()
            let_go = attempt.held_before_release or attempt.lost_over_place_bin  # it lies there now
            if name is StepName.RELEASE and attempt.grasp is not None and let_go:
                attempt.released_at = scene.place_fill.nearest(release_xy)
                scene.place_fill.released(attempt.released_at, attempt.grasp.object_height)
            if name in TRANSFER_STEPS:
                record.windows["transfer_wall"][1] = time.time()
            if run.grip is not None:
                record.grip_width_m = run.grip.width
            if name is StepName.CLOSE and not (run.grip is not None and run.grip.holding):
                return self._failed(ctx, FailureKind.EMPTY_GRASP, "fingers closed on nothing")
            if name is StepName.LIFT and not await rig.holding():
                await come_to_rest(rig.arm, step.trajectory)
                return self._failed(ctx, FailureKind.SLIP, "lost the object while lifting")
        return DONE[self.phase]

    @staticmethod
    def _failed(ctx: SkillContext, kind: FailureKind, detail: str) -> Outcome:
        attempt = ctx.scene.current_attempt()
        attempt.record.failure, attempt.record.detail = kind, detail
        ctx.scene.remember_failure(attempt)
        return Outcome.FAILED


def plan_ahead(ctx: SkillContext, job: PerceptionJob) -> Lookahead | None:
    """Plan the next pick from ``job``'s frame while the arm places this pick's object (from the
    joints its place phase ends at, the release's or the depart's, and the release's opening:
    where the next plan starts when the retreat is skipped); None for a push, or with
    ``controller.plan_ahead`` off."""
    attempt, rig = ctx.scene.current_attempt(), ctx.rig
    if attempt.grasp is None or not rig.params.plan_ahead:
        return None
    moves = [
        s
        for s in attempt.steps
        if s.trajectory is not None and PHASE_OF_STEP[StepName(s.name)] is not Phase.RETREAT
    ]
    release = next((s for s in attempt.steps if s.name == StepName.RELEASE), None)
    if not moves or release is None or release.width_m is None or moves[-1].trajectory is None:
        return None
    # The fill as it stands now (the lookahead reads it when its detection is in, before or after
    # this pick's release, as the threads happen to run), with this pick's object at its spot.
    fill, q_end = ctx.scene.place_fill.copy(), moves[-1].trajectory.positions[-1]
    pending = None
    if attempt.released_at is None:
        pending = (fill.nearest(rig.kin.fk(q_end)[:2, 3]), attempt.grasp.object_height)
    return Lookahead.start(rig, job, ctx.scene.memory, q_end, release.width_m, fill, pending)


async def next_known(ctx: SkillContext) -> bool:
    """Is the next frame perceived by now on the drivers' clock, with the arm out of the camera's
    view where it stands? (Then the retreat to observe is not needed.)

    In simulation the perception job's result is awaited, however long that takes on the wall,
    because the drivers' clock runs ahead of the wall there: what counts is whether its compute
    time has passed on that clock since the capture (a wall bound would make the answer, and the
    arm's path, depend on the machine's load; detecting awaits the same job unbounded anyway). On
    hardware (no sim world) the clock is the wall's: the job is done by now or it is late.
    """
    scene, rig = ctx.scene, ctx.rig
    job = scene.job
    if job is None or not rig.params.concurrency:
        return False
    if rig.world is None and not job.future.done():  # the drivers' clock is the wall's: late
        return False
    try:
        _, seconds = await asyncio.shield(job.future)
    except Exception:  # failed: detecting will say what it is
        return False
    if job.t_capture + seconds > rig.now():
        return False
    q = (await rig.arm.joint_state()).position
    return not arm_in_view(rig.kin, q, rig.calibrated.view, rig.params.arm_radius_m)
