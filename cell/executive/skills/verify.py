"""``verifying``: judge the attempt with the frame after it, close it, apply the stop rule.

A pick succeeded when the gripper still held something at the place bin (or the object left the
fingers with the arm already over it: :mod:`cell.executive.hold_watch`), the surface under the
grasp is now lower than the object was, and no other object left with it — all from sensors. A
push succeeded when its target moved: the depth over its region changed beyond the sensor's
noise. Attempts that failed earlier (nothing to grasp, no plan, an empty grasp, a slip) keep
their verdict; every attempt is closed here, after the next frame, so its cycle time includes the
arm's wait for that frame.

The stop rule counts failed actions in a row: a pick that succeeded and a push that moved its
object end the run; a failure adds one (a blind camera is not an action). So does a push that
moved its object when more than ``controller.max_pushes_in_a_row`` pushes came without a grasp
between them (each chosen because nothing in its frame could be grasped): the nudge loop of an
object no push makes graspable ends like three failed grasps.
"""

from __future__ import annotations

from cell.camera_view import objects_gone, region_gone
from cell.events import AttemptEnded
from cell.executive.context import Attempt, Perceived, SkillContext
from cell.executive.rig import Rig
from cell.executive.skill import Skill
from cell.executive.skills.perceive import emptiness
from cell.executive.table import Outcome
from core import CellError, FailureKind
from perception.change import region_moved


class Verify(Skill):
    """Judge the attempt with the frame after it, close it, apply the stop rule."""

    name = "verify"

    async def run(self, ctx: SkillContext) -> Outcome:
        scene, rig = ctx.scene, ctx.rig
        attempt = scene.current_attempt()
        following = scene.perceived  # None: the frame after the attempt was unusable
        record = attempt.record
        if not attempt.judged:
            if following is None:
                raise CellError("verifying an executed pick without the next frame (a table error)")
            if attempt.push is not None:
                judge_push(rig, attempt, following)
            else:
                judge(rig, attempt, following)
            if not record.success:
                scene.remember_failure(attempt)
        record.cycle_s = rig.now() - record.t_start
        scene.attempt = None
        rig.events.emit(AttemptEnded(scene.scene, record))
        if record.failure is not FailureKind.CAMERA_BLIND:  # not an action: the camera's health counts it
            progress = record.success and not (
                attempt.push is not None and scene.pushes_in_a_row > rig.params.max_pushes_in_a_row
            )
            scene.consecutive_failures = 0 if progress else scene.consecutive_failures + 1
        if scene.consecutive_failures >= rig.params.max_consecutive_failures:
            return Outcome.GAVE_UP
        if scene.attempts >= rig.params.max_attempts_per_scene:
            return Outcome.GAVE_UP
        if following is None:
            return Outcome.RECAPTURE
        scene.empty_frames = 0  # the frame after an attempt starts the count (never ``cleared`` here)
        return emptiness(ctx, following.detection, Outcome.NEXT_ATTEMPT)


def judge_push(rig: Rig, attempt: Attempt, following: Perceived) -> None:
    """Set the record's verdict of an executed push: did its target move?"""
    target, record = attempt.target, attempt.record
    if target is None:
        raise CellError(f"attempt {record.index}: a push without a target (a table error)")
    before, after = attempt.perceived.frame.depth, following.frame.depth
    fx = attempt.perceived.frame.intrinsics.fx
    if region_moved(target.region, before, after, rig.params.memory_change_m, fx):
        record.success = True
    else:
        record.failure = FailureKind.PUSH_NO_EFFECT
        record.detail = "the pushed object's depth did not change"


def judge(rig: Rig, attempt: Attempt, following: Perceived) -> None:
    """Set the record's verdict of an executed pick from the frame after it."""
    grasp, record = attempt.grasp, attempt.record
    if grasp is None:
        raise CellError(f"attempt {record.index}: nothing was executed to verify (a table error)")
    background = rig.calibrated.background
    removed = region_gone(grasp, background.depth, following.frame.depth, rig.params.removal_margin_m)
    lost = objects_gone(
        attempt.perceived.detection,
        following.detection,
        grasp.rect.region,
        following.frame.depth.shape,
        background.depth - attempt.perceived.frame.depth,
        background.depth - following.frame.depth,
        attempt.perceived.frame.intrinsics.fx,
    )
    if not (attempt.held_before_release or attempt.lost_over_place_bin):
        record.failure, record.detail = FailureKind.SLIP, "dropped during transfer"
    elif not removed:
        record.failure, record.detail = FailureKind.NOT_REMOVED, "the grasped region is still in the bin"
    elif lost >= 2:
        record.failure = FailureKind.MULTIPLE_OBJECTS
        record.detail = f"{lost} objects left the bin at once"
    else:
        record.success = True
        if not attempt.held_before_release:
            record.detail = "left the fingers over the place bin, before the release"
