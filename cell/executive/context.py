"""What skills read and write while a scene runs: frames, detections, the attempt, the memory.

One :class:`SceneContext` per scene; one :class:`Attempt` from planning to its verdict. Skills
hand work to each other only through these (the machine decides who runs next), so every field
says whose it is.
"""

from __future__ import annotations

import asyncio
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from cell.events import AttemptStarted
from cell.executive.commands import CommandInbox
from cell.executive.hold_watch import HoldWatch
from cell.executive.memory import Failure, FailureMemory, source_of
from cell.executive.place_fill import PlaceFill
from cell.executive.rig import Rig
from cell.records import AttemptRecord
from core import CellError, FailureKind, RGBDFrame, StepName
from motion.plan import PickPlan, Step
from perception.push import Push
from perception.types import Detection, GraspPose, Region

if TYPE_CHECKING:  # the lookahead plans from these records
    from cell.executive.lookahead import Lookahead


@dataclass(frozen=True)
class Perceived:
    """A frame and its detection.

    Attributes:
        perception_ms: Compute time of the detection [ms].
        wait_s: How long the arm stood still for this detection [s]: all of it when perceived
            with the arm at rest, what was left of it when perceived during the transfer.
    """

    frame: RGBDFrame
    detection: Detection
    perception_ms: float
    wait_s: float


@dataclass
class PerceptionJob:
    """A frame captured while the arm moved, perceived in an executor meanwhile.

    Attributes:
        t_capture: Drivers' clock at the capture [s].
        wall: Wall-clock [start, end] of the perception [s] (end 0 until done).
    """

    frame: RGBDFrame
    t_capture: float
    future: asyncio.Future[tuple[Detection, float]]
    wall: list[float] = field(default_factory=lambda: [time.time(), 0.0])


@dataclass
class Target:
    """One object of the frame the escalation ladder acts on (:mod:`cell.executive.skills.ladder`).

    Attributes:
        region: Its region in the frame.
        place: (3,) where it is, world [m] (:func:`perception.geometry.region_place`).
        grasps: Its validated grasps, best first (those near remembered failures already skipped).
        failures: The remembered failures on it.
    """

    region: Region
    place: npt.NDArray[np.float64]
    grasps: list[GraspPose]
    failures: list[Failure] = field(default_factory=list)


@dataclass
class Attempt:
    """One attempt, from the frame it plans from to its verdict.

    Attributes:
        steps: The plan's steps as executed (transfer or retreat cut where the arm leaves the
            camera's view).
        capture_at: The step before which the next frame is captured during the motion (None:
            capture with the arm back at observe).
        held_before_release: The gripper still held something when the arm reached the place bin.
        lost_over_place_bin: It did not, but the object left the fingers with the arm over the
            place bin (:mod:`cell.executive.hold_watch`): it fell in, as a released one does.
        released_at: The place bin's spot the object was let go at (None: not let go yet).
        target: The object the attempt acts on (None until the ladder chose one).
        push: The push, for a push action.
        refusals: The planner's refusals of this attempt (failure kind, reason), in order.
        grasps_tried: Grasps planned so far in this attempt (``controller.grasp_tries`` bounds it).
    """

    record: AttemptRecord
    perceived: Perceived
    grasp: GraspPose | None = None
    plan: PickPlan | None = None
    target: Target | None = None
    push: Push | None = None
    refusals: list[tuple[FailureKind, str]] = field(default_factory=list)
    grasps_tried: int = 0
    steps: list[Step] = field(default_factory=list)
    capture_at: StepName | None = None
    held_before_release: bool = False
    lost_over_place_bin: bool = False
    released_at: int | None = None
    hold_watch: HoldWatch = field(default_factory=HoldWatch)

    @property
    def judged(self) -> bool:
        """A verdict is in (a failure seen before the next frame, or the verification's)."""
        return self.record.failure is not None or self.record.success


@dataclass
class SceneContext:
    """One scene: its counters, the latest perception and the attempt in progress.

    Attributes:
        frame: The last frame captured and not yet perceived.
        frame_problem: Why that frame cannot be decided from (None: it can).
        job: A frame captured during the motion, being perceived.
        lookahead: The next pick's grasps being planned from this pick's end (that frame's).
        perceived: The latest frame with its detection.
        attempt: The attempt in progress (planned, executing, or waiting for its verification).
        attempts: Attempts begun in this scene.
        consecutive_failures: Failed attempts since the last success (the stop rule counts them).
        empty_frames: Frames in a row that showed no object.
        pushes: Pushes begun in this scene (``controller.max_pushes_per_scene`` bounds them).
        pushes_in_a_row: Pushes since the last grasp was planned (a push is chosen only when no
            object of its frame can be grasped); beyond ``controller.max_pushes_in_a_row`` the stop
            rule counts each push as a failed action.
    """

    scene: int
    t_start: float
    wall0: float = field(default_factory=time.perf_counter)
    memory: FailureMemory = field(default_factory=FailureMemory)
    frame: RGBDFrame | None = None
    frame_problem: str | None = None
    job: PerceptionJob | None = None
    lookahead: Lookahead | None = None
    perceived: Perceived | None = None
    attempt: Attempt | None = None
    attempts: int = 0
    consecutive_failures: int = 0
    empty_frames: int = 0
    cleared: bool = False
    pushes: int = 0
    pushes_in_a_row: int = 0
    place_fill: PlaceFill = field(kw_only=True)  # the place bin's spots, empty at the scene's start

    def cut_short(self, kind: FailureKind, detail: str, now: float) -> AttemptRecord | None:
        """Close the attempt in progress as failed (a fault ended it); its record, if there was one."""
        attempt, self.attempt = self.attempt, None
        if attempt is None:
            return None
        attempt.record.failure, attempt.record.detail = kind, detail
        attempt.record.cycle_s = now - attempt.record.t_start
        return attempt.record

    def remember_failure(self, attempt: Attempt) -> None:
        """The attempt's action failed on its object: the memory keeps it while the depth there
        stays unchanged (an attempt that acted on no object leaves nothing to remember)."""
        target = attempt.target
        if target is None or (attempt.grasp is None and attempt.push is None):
            return
        grasp = attempt.grasp
        source = "push" if grasp is None else source_of(grasp)
        frame = attempt.perceived.frame
        self.memory.add(target.place, target.region, frame.depth, frame.intrinsics.fx, grasp, source)

    def drop_lookahead(self) -> None:
        """Stop the lookahead (its attempt is planned, or the scene ends)."""
        lookahead, self.lookahead = self.lookahead, None
        if lookahead is not None:
            lookahead.stop()

    def current_attempt(self) -> Attempt:
        """Raises:
        CellError: No attempt is in progress (a table error)."""
        if self.attempt is None:
            raise CellError(f"scene {self.scene}: no attempt in progress")
        return self.attempt


@dataclass
class SkillContext:
    """Everything a skill may use: the rig, the operator's pending commands, and the scene."""

    rig: Rig
    inbox: CommandInbox
    scene_or_none: SceneContext | None = None

    def begin_attempt(self, perceived: Perceived) -> Attempt:
        """The scene's next attempt, from this frame and its detection (journaled as it begins)."""
        scene, detection = self.scene, perceived.detection
        scene.attempts += 1
        record = AttemptRecord(
            scene.attempts,
            perceived.frame.seq,
            perception_ms=perceived.perception_ms,
            wait_s=perceived.wait_s,
            t_start=self.rig.now(),
            rejected=dict(Counter(r.reason.value for r in detection.rejected)),  # reason -> candidates
        )
        attempt = scene.attempt = Attempt(record, perceived)
        self.rig.events.emit(AttemptStarted(scene.scene, record.index, perceived.frame, detection))
        return attempt

    @property
    def scene(self) -> SceneContext:
        """Raises:
        CellError: The skill runs outside a scene (a table error)."""
        if self.scene_or_none is None:
            raise CellError(f"{self.rig.cell_id}: no scene is running")
        return self.scene_or_none
