"""``capturing`` and ``detecting``: take a frame, perceive it, and say what the frame shows.

Perception runs in an executor (NumPy, OpenCV and torch release the GIL) and its compute time is
charged to the drivers' clock: the arm stands still for it. A frame captured during the transfer
(``PerceptionJob``) is already being perceived; detecting then waits only for what is left.
"""

from __future__ import annotations

import asyncio
import time

from cell.events import Detected
from cell.executive.context import FailureMemory, Perceived, PerceptionJob, SkillContext
from cell.executive.rig import Rig
from cell.executive.skill import Skill
from cell.executive.table import Outcome
from core import CellError, FailureKind, RGBDFrame
from perception.types import Detection

EMPTY_FRAMES_TO_CLEAR = 2  # a bin is cleared when this many frames in a row show no object


async def perceive(rig: Rig, frame: RGBDFrame, memory: FailureMemory) -> tuple[Detection, float]:
    """The frame's detection and its compute time [s] (CPU time of the worker thread: in fast sim
    the physics steps compete for the GIL, which would inflate wall time; on hardware perception
    has a core to itself)."""
    detector = rig.calibrated.detector
    memory.refresh(frame.depth)  # failures where the depth changed are forgotten first
    avoid = memory.avoid()

    def work() -> tuple[Detection, float]:
        t0 = time.thread_time()
        detection = detector.detect(frame, avoid)
        return detection, time.thread_time() - t0

    return await asyncio.get_running_loop().run_in_executor(None, work)


def start_job(rig: Rig, frame: RGBDFrame, memory: FailureMemory) -> PerceptionJob:
    """Perceive ``frame`` in the background while the arm moves on."""
    job = PerceptionJob(frame, rig.now(), asyncio.ensure_future(perceive(rig, frame, memory)))
    job.future.add_done_callback(lambda _: job.wall.__setitem__(1, time.time()))
    return job


class Capture(Skill):
    """One frame with the arm at observe (none if one was taken during the transfer)."""

    name = "capture"

    async def run(self, ctx: SkillContext) -> Outcome:
        scene = ctx.scene
        if scene.job is None and scene.frame is None:  # else it was taken during the transfer
            scene.frame, scene.frame_problem = await ctx.rig.capture()
        return Outcome.CAPTURED


class Detect(Skill):
    """Perceive the frame (or wait for the perception running since the transfer) and say what
    it shows: an attempt to verify, objects to plan for, or an empty bin."""

    name = "detect"

    async def run(self, ctx: SkillContext) -> Outcome:
        scene, rig = ctx.scene, ctx.rig
        if scene.job is None and scene.frame is not None and scene.frame_problem is not None:
            return unusable(ctx, scene.frame, scene.frame_problem)
        if scene.job is not None:
            job, scene.job = scene.job, None
            detection, seconds = await job.future
            # Perception began at the capture and needed its compute time; the arm waits only for
            # what is left of it now. (Wall time of the overlap would mislead: fast sim runs the
            # arm's seconds in milliseconds.)
            wait = max(0.0, job.t_capture + seconds - rig.now())
            perceived = Perceived(job.frame, detection, 1000 * seconds, wait)
        else:
            frame, scene.frame = scene.frame, None
            if frame is None:
                raise CellError("detecting entered without a captured frame (a table error)")
            detection, seconds = await perceive(rig, frame, scene.memory)
            wait = seconds
            perceived = Perceived(frame, detection, 1000 * seconds, wait)
        rig.charge(wait)
        scene.perceived = perceived
        rig.events.emit(Detected(perceived.frame, detection, perceived.perception_ms))
        if scene.attempt is not None:
            return Outcome.TO_VERIFY
        return emptiness(ctx, detection, Outcome.DETECTED)


def unusable(ctx: SkillContext, frame: RGBDFrame, problem: str) -> Outcome:
    """A frame nothing can be decided from: the attempt waiting for it (or a new one, begun from
    it) fails as ``camera_blind``, and the count of empty frames starts again."""
    scene = ctx.scene
    scene.frame, scene.frame_problem, scene.perceived = None, None, None
    scene.empty_frames = 0
    nothing = Detection([], [], [], reason=problem)
    attempt = scene.attempt or ctx.begin_attempt(Perceived(frame, nothing, 0.0, 0.0))
    if not attempt.judged:
        attempt.record.failure, attempt.record.detail = FailureKind.CAMERA_BLIND, problem
    return Outcome.TO_VERIFY


def bin_empty(ctx: SkillContext, detection: Detection) -> bool:
    """No region large enough to be an object (small leftovers are noise)."""
    floor = ctx.rig.params.min_region_px_cleared
    return not any(r.area >= floor for r in detection.regions)


def emptiness(ctx: SkillContext, detection: Detection, otherwise: Outcome) -> Outcome:
    """``cleared`` on the second empty frame in a row, ``looks_empty`` on the first (a small
    object's blob can dip under the size floor in one noisy frame), else ``otherwise``."""
    scene = ctx.scene
    if not bin_empty(ctx, detection):
        scene.empty_frames = 0
        return otherwise
    scene.empty_frames += 1
    if scene.empty_frames >= EMPTY_FRAMES_TO_CLEAR:
        scene.cleared = True
        return Outcome.CLEARED
    return Outcome.LOOKS_EMPTY
