"""The bin-clearing controller: perceive, plan, pick, verify, retry — from sensors only.

It sees camera frames, joint states, gripper width and force, and its own records; never the
simulator's ground truth (DESIGN.md section 3). Perception of the next frame runs in an executor
while the arm releases and retreats (``concurrency: true``); the time the arm stands still
waiting for perception or planning is charged to the world's clock, so sim waits mean what they
would on hardware.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cell.camera_view import CameraView, objects_gone, pick_bin_roi, region_gone, split_for_capture
from cell.controller_params import ControllerParams
from cell.hardware import CellDrivers
from cell.journal import Journal
from cell.machine import CellModel, build_machine
from cell.records import AttemptRecord, FailureKind
from drivers.base import RGBDFrame, World
from drivers.errors import CellError, DriverError
from drivers.layout import CellLayout
from motion.collision import CellCollisionModel, layout_boxes
from motion.errors import MotionError
from motion.execute import run_step
from motion.kinematics import ArmKinematics
from motion.plan import PickPlan, PlanParams, plan_pick
from motion.robots import robot_spec
from motion.trajectory import joint_move
from perception.background import BackgroundModel, make_background
from perception.pipeline import GraspDetector, PerceptionParams
from perception.report import grasp_json
from perception.types import Detection, GraspPose
from perception.viz import annotate

log = logging.getLogger(__name__)

PHASE_OF_STEP = {
    "open": "approach",
    "pregrasp": "approach",
    "approach": "approach",
    "close": "grasp",
    "lift": "lift",
    "transfer": "transfer",
    "transfer_out": "transfer",
    "release": "place",
    "retreat": "retreat",
    "retreat_out": "retreat",
}


class CellFault(CellError):
    """The cell stopped in ``fault``: a driver failed. The arm was stopped first."""


@dataclass
class _Perceived:
    frame: RGBDFrame
    detection: Detection
    perception_ms: float


class Controller:
    """Clears the pick bin of a cell with the drivers it is given."""

    def __init__(
        self,
        cell_id: str,
        drivers: CellDrivers,
        layout: CellLayout,
        perception: PerceptionParams,
        motion: PlanParams,
        params: ControllerParams,
        journal: Journal,
    ) -> None:
        if drivers.arm is None or drivers.gripper is None:
            raise CellError(f"{cell_id}: a controller needs an arm and a gripper")
        self.cell_id, self.drivers, self.params, self.journal = cell_id, drivers, params, journal
        self.arm, self.gripper, self.camera = drivers.arm, drivers.gripper, drivers.camera
        self.world: World | None = drivers.world
        self.perception, self.motion = perception, motion
        spec = robot_spec(self.arm.model.robot)
        self.kin = ArmKinematics(spec, self.arm.model.T_world_base)
        self.collision = CellCollisionModel(self.kin, layout_boxes(layout))
        self.layout = layout
        self.place_position = np.array([*layout.place_bin.center, layout.place_bin.floor_thickness + 0.04])
        self.model = CellModel()
        self.machine = build_machine(self.model)
        self.model.listeners.append(self._journal_state)
        self.attempt_listeners: list[Callable[[AttemptRecord], Awaitable[None]]] = []
        self.background: BackgroundModel | None = None
        self.detector: GraspDetector | None = None
        self.view: CameraView | None = None  # the pick bin as the camera sees it, from calibration
        self._pause = asyncio.Event()
        self._stop_requested = False
        self._task: asyncio.Task[Any] | None = None
        self.image_dir: Path | None = None  # annotated detection image of every attempt goes here
        self.start_gate: asyncio.Event | None = None  # set: scenes wait for a start command
        self.detection_listeners: list[Callable[[RGBDFrame, Detection], None]] = []

    # --- time ----------------------------------------------------------------------------

    def now(self) -> float:
        return self.world.now if self.world is not None else time.monotonic()

    def charge(self, seconds: float) -> None:
        """The arm stood still ``seconds`` [s] (compute); in fast sim, let that time pass."""
        if self.world is not None and seconds > 0:
            self.world.charge(seconds)

    async def _journal_state(self, event: str, source: str, dest: str) -> None:
        self.journal.write("state", event=event, source=source, state=dest, t=self.now())

    @property
    def state(self) -> str:
        return self.model.state

    # --- commands (in-process; the Zenoh bus calls these) --------------------------------------

    async def command(self, name: str) -> tuple[bool, str]:
        """pause, resume, stop or estop; returns (accepted, reason) and changes nothing if refused."""
        if name == "estop":
            await self._estop()
            return True, "emergency stop: arm stopped"
        allowed = {
            "start": ("ready", "done", "failed"),
            "pause": ("running",),
            "resume": ("paused",),
            "stop": ("ready", "running", "paused"),
        }
        if name not in allowed:
            return False, f"unknown command {name!r}"
        if not self.state.startswith(allowed[name]):
            return False, f"{name} is not valid in state {self.state}"
        if name == "start":
            if self.start_gate is None or self.start_gate.is_set():
                return False, "this session starts its scenes itself"
            self.start_gate.set()
        elif name == "pause":
            self._pause.set()
        elif name == "resume":
            self._pause.clear()
            await self.model.resume()  # type: ignore[attr-defined]
        else:
            self._stop_requested = True
            self._pause.clear()
        self.journal.write("command", command=name, state=self.state, t=self.now())
        return True, "accepted"

    async def _estop(self) -> None:
        self.journal.write("command", command="estop", state=self.state, t=self.now())
        if self._task is not None and not self._task.done():
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        await self.arm.stop()
        if self.state != "stopped":
            await self.model.estop()  # type: ignore[attr-defined]

    # --- calibration -----------------------------------------------------------------------------

    async def calibrate(self) -> None:
        """Arm to observe, background from frames of the empty bin."""
        await self.model.calibrate()  # type: ignore[attr-defined]
        await self._move_to_observe()
        frames = []
        for _ in range(self.params.background_frames):
            frames.append(await self.camera.capture())
            self.charge(self.params.camera_frame_s)
        self.background = make_background(frames, self.perception.background)
        self.detector = GraspDetector(self.perception, self.background)
        self.detector.roi = pick_bin_roi(self.layout, frames[0])
        self.view = CameraView.of(self.layout, frames[0])
        self.journal.write("calibrated", frames=len(frames), t=self.now())
        await self.model.calibrated()  # type: ignore[attr-defined]

    async def _move_to_observe(self) -> None:
        q = (await self.arm.joint_state()).position
        observe = np.array(self.kin.spec.observe)
        if np.abs(q - observe).max() < 1e-3:
            return
        traj = joint_move(
            q,
            observe,
            self.kin.limits,
            self.kin.spec.arm_joints,
            self.motion.control_dt_s,
            self.motion.speed_scale,
            "to_observe",
        )
        result = await self.arm.execute(traj)
        if result.outcome.value != "completed":
            raise DriverError(self.arm.name, f"return to observe ended {result.outcome.value}")

    # --- perception --------------------------------------------------------------------------------

    async def _capture(self) -> RGBDFrame:
        frame = await self.camera.capture()
        self.charge(self.params.camera_frame_s)
        return frame

    async def _perceive(self, frame: RGBDFrame, avoid: list[GraspPose]) -> _Perceived:
        detector = self.detector
        if detector is None:
            raise CellError(f"{self.cell_id}: not calibrated")

        def work() -> tuple[Detection, float]:
            # CPU time of the worker thread: in fast sim the physics steps compete for the GIL,
            # which would inflate wall time; on hardware perception has a core to itself.
            t0 = time.thread_time()
            detection = detector.detect(frame, list(avoid))
            return detection, time.thread_time() - t0

        detection, seconds = await asyncio.get_running_loop().run_in_executor(None, work)
        for listener in self.detection_listeners:
            listener(frame, detection)
        return _Perceived(frame, detection, 1000 * seconds)

    # --- one scene ---------------------------------------------------------------------------------

    async def run_scene(self, scene: int) -> bool:
        """Clear the bin; True when the background model sees no object left.

        Raises:
            CellFault: A driver failed (state ``fault``, arm stopped, journaled).
        """
        self._task = asyncio.current_task()
        try:
            return await self._run_scene(scene)
        except asyncio.CancelledError:
            raise
        except (DriverError, OSError) as exc:
            await self._fault(exc)
            raise CellFault(f"{self.cell_id}: {exc}") from exc
        except Exception as exc:  # a bug: still stop the arm and journal it, then let it show
            await self._fault(exc)
            raise
        finally:
            self._task = None

    async def _fault(self, exc: BaseException) -> None:
        try:
            await self.arm.stop()
        finally:
            self.journal.write("fault", error=str(exc), type=type(exc).__name__, t=self.now())
            await self.model.fault()  # type: ignore[attr-defined]

    async def _run_scene(self, scene: int) -> bool:
        if self.start_gate is not None:
            await self.start_gate.wait()
        t_scene, wall0 = self.now(), time.perf_counter()
        self.journal.write("scene_start", scene=scene, t=t_scene)
        await self.model.start()  # type: ignore[attr-defined]
        consecutive, index = 0, 0
        avoid: list[GraspPose] = []
        perceived = await self._perceive(await self._capture(), avoid)
        self.charge(perceived.perception_ms / 1000)
        wait_s = perceived.perception_ms / 1000
        cleared = False
        while index < self.params.max_attempts_per_scene:
            await self.model.detect()  # type: ignore[attr-defined]
            if self._bin_empty(perceived.detection):
                # Confirm on a fresh frame: a small object's blob can dip under the size floor in
                # one noisy frame, and "cleared" must not be said of a bin that is not.
                perceived, wait_s = await self._next_frame(avoid)
                if self._bin_empty(perceived.detection):
                    cleared = True
                    break
            index += 1
            record = AttemptRecord(
                index,
                perceived.frame.seq,
                perception_ms=perceived.perception_ms,
                wait_s=wait_s,
                t_start=self.now(),
            )
            record.rejected = _count_rejections(perceived.detection)
            if self.image_dir is not None:
                cv2.imwrite(
                    str(self.image_dir / f"scene{scene:03d}_attempt{index:03d}.jpg"),
                    annotate(perceived.frame, perceived.detection, scale=1),
                )
            following = await self._attempt(record, perceived, avoid)
            record.cycle_s = self.now() - record.t_start
            self.journal.write("attempt", scene=scene, **record.as_json())
            for listener in self.attempt_listeners:
                await listener(record)
            consecutive = 0 if record.success else consecutive + 1
            if consecutive >= self.params.max_consecutive_failures:
                break
            if self._stop_requested:
                break
            if self._pause.is_set():
                await self.model.pause()  # type: ignore[attr-defined]
                while self._pause.is_set() and not self._stop_requested:
                    await asyncio.sleep(0.01)
            perceived, wait_s = following
            await self.model.capture()  # type: ignore[attr-defined]
        duration = self.now() - t_scene
        self.journal.write(
            "scene_end",
            scene=scene,
            cleared=cleared,
            attempts=index,
            duration_s=duration,
            wall_s=time.perf_counter() - wall0,
            t=self.now(),
        )
        if self._stop_requested:
            await self.model.stop()  # type: ignore[attr-defined]
        elif cleared:
            await self.model.cleared()  # type: ignore[attr-defined]
        else:
            await self.model.give_up()  # type: ignore[attr-defined]
        return cleared

    def _bin_empty(self, detection: Detection) -> bool:
        return not any(r.area >= self.params.min_region_px_cleared for r in detection.regions)

    async def _next_frame(self, avoid: list[GraspPose]) -> tuple[_Perceived, float]:
        """Sequential path: capture and perceive with the arm standing at observe."""
        perceived = await self._perceive(await self._capture(), avoid)
        self.charge(perceived.perception_ms / 1000)
        return perceived, perceived.perception_ms / 1000

    async def _attempt(
        self, record: AttemptRecord, perceived: _Perceived, avoid: list[GraspPose]
    ) -> tuple[_Perceived, float]:
        """One attempt; returns the next attempt's perception and the arm's wait for it."""
        await self.model.plan()  # type: ignore[attr-defined]
        detection = perceived.detection
        if not detection.grasps:
            nan = record.rejected.get("nan_depth", 0)
            only_nan = nan > 0 and nan == sum(record.rejected.values())
            record.failure = FailureKind.NAN_DEPTH if only_nan else FailureKind.NO_FEASIBLE_GRASP
            record.detail = detection.reason
            return await self._next_frame(avoid)
        plan, grasp, failure = await self._plan_first(detection.grasps)
        if plan is None or grasp is None:
            record.failure, record.detail = failure
            avoid.extend(detection.grasps[: self.params.grasp_tries])
            return await self._next_frame(avoid)
        record.grasp = grasp_json(grasp)
        return await self._execute(record, plan, grasp, perceived, avoid)

    async def _plan_first(
        self, grasps: list[GraspPose]
    ) -> tuple[PickPlan | None, GraspPose | None, tuple[FailureKind, str]]:
        """Plan the best-ranked grasp that can be planned; charge the planning time."""
        q = (await self.arm.joint_state()).position
        t0 = time.perf_counter()
        first_failure: tuple[FailureKind, str] | None = None
        try:
            for grasp in grasps[: self.params.grasp_tries]:
                try:
                    plan = plan_pick(
                        self.kin,
                        self.collision,
                        q,
                        grasp.position,
                        grasp.yaw,
                        grasp.opening,
                        self.place_position,
                        self.motion,
                    )
                    return plan, grasp, (FailureKind.FAULT, "")
                except MotionError as exc:
                    known = {k.value for k in FailureKind}
                    kind = FailureKind(exc.kind) if exc.kind in known else FailureKind.UNREACHABLE
                    first_failure = first_failure or (kind, str(exc))
            return None, None, first_failure or (FailureKind.NO_FEASIBLE_GRASP, "no grasp to plan")
        finally:
            self.charge(time.perf_counter() - t0)

    async def _execute(
        self,
        record: AttemptRecord,
        plan: PickPlan,
        grasp: GraspPose,
        perceived: _Perceived,
        avoid: list[GraspPose],
    ) -> tuple[_Perceived, float]:
        next_job: asyncio.Future[_Perceived] | None = None
        t_job = 0.0
        held_after_close = held_after_lift = held_before_release = False
        t_motion = 0.0
        steps, capture_at = list(plan.steps), None
        if self.params.concurrency and self.view is not None:
            steps, capture_at = split_for_capture(plan.steps, self.kin, self.view, self.params.arm_radius_m)
        for step in steps:
            phase = PHASE_OF_STEP[step.name]
            if not self.state.endswith(phase):
                await getattr(self.model, f"enter_{phase}")()
            if step.name == "release":
                held_before_release = await self._holding()
            if next_job is None and step.name == capture_at:
                # The arm has left the camera's view: capture now, perceive while the arm goes on.
                frame = await self._capture()
                t_job = self.now()
                next_job = asyncio.ensure_future(self._perceive_timed(frame, avoid, record))
            if step.name in ("transfer", "transfer_out"):
                record.windows.setdefault("transfer_wall", [time.time(), 0.0])
            force = self.params.grip_force_n
            timing, grip, outcome = await run_step(step, self.arm, self.gripper, force, self.now)
            if step.name in ("transfer", "transfer_out"):
                record.windows["transfer_wall"][1] = time.time()
            record.phases[step.name] = round(record.phases.get(step.name, 0.0) + timing.duration_s, 4)
            if step.trajectory is not None:
                t_motion += timing.duration_s
            if grip is not None:
                record.grip_width_m = grip.width
                held_after_close = grip.holding
            if outcome.value != "completed":
                raise DriverError(self.arm.name, f"step {step.name} ended {outcome.value}")
            if step.name == "close" and not held_after_close:
                record.failure, record.detail = FailureKind.EMPTY_GRASP, "fingers closed on nothing"
                break
            if step.name == "lift":
                held_after_lift = await self._holding()
                if not held_after_lift:
                    record.failure, record.detail = FailureKind.SLIP, "lost the object while lifting"
                    break
        record.motion_s = t_motion
        if record.failure is not None:  # abandon the plan: open, straight up if still low, observe
            await self.gripper.open(self.kin.spec.gripper.max_width_m)
            if record.failure is FailureKind.EMPTY_GRASP:
                await run_step(plan.step("lift"), self.arm, self.gripper, self.params.grip_force_n, self.now)
            await self._move_to_observe()
            avoid.append(grasp)
            return await self._next_frame(avoid)
        await self.model.verify()  # type: ignore[attr-defined]
        if next_job is not None:
            following = await next_job
            # Perception began at the capture (t_job, world clock) and needed its measured compute
            # time; the arm waits only for what is left of it when the arm is back. (Wall time of
            # the overlap would mislead: fast sim runs the arm's seconds in milliseconds.)
            wait = max(0.0, t_job + following.perception_ms / 1000 - self.now())
            self.charge(wait)
        else:
            following, wait = await self._next_frame(avoid)
        removed = self._region_gone(grasp, following)
        lost = objects_gone(
            perceived.detection, following.detection, grasp.rect.region, following.frame.depth.shape
        )
        if not held_before_release:
            record.failure, record.detail = FailureKind.SLIP, "dropped during transfer"
        elif not removed:
            record.failure, record.detail = FailureKind.NOT_REMOVED, "the grasped region is still in the bin"
        elif lost >= 2:
            record.failure = FailureKind.MULTIPLE_OBJECTS
            record.detail = f"{lost} objects left the bin at once"
        else:
            record.success = True
        if not record.success:
            avoid.append(grasp)
        return following, wait

    async def _perceive_timed(
        self, frame: RGBDFrame, avoid: list[GraspPose], record: AttemptRecord
    ) -> _Perceived:
        start = time.time()
        perceived = await self._perceive(frame, avoid)
        record.windows["next_perception_wall"] = [start, time.time()]
        return perceived

    async def _holding(self) -> bool:
        width = await self.gripper.width()
        closed = self.kin.spec.gripper.closed_width_m
        return bool(width > closed + 0.003)

    def _region_gone(self, grasp: GraspPose, following: _Perceived) -> bool:
        if self.background is None:
            return False
        return region_gone(grasp, self.background.depth, following.frame.depth, self.params.removal_margin_m)


def _count_rejections(detection: Detection) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in detection.rejected:
        out[r.reason.value] = out.get(r.reason.value, 0) + 1
    return out
