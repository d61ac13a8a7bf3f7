"""What the skills act on: the cell's devices, its models and clock, and what calibration learnt.

The rig holds only what real hardware would give the controller (DESIGN.md section 3): the
drivers behind their interfaces, the robot's kinematics and the cell's collision model, and the
background and camera view measured during calibration. Never ground truth.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from cell.camera_view import CameraView, pick_bin_roi
from cell.controller_params import ControllerParams
from cell.events import ArmMoving, EventStream, MotionCut
from cell.executive.health import frame_problem
from cell.executive.place_fill import PlaceFill, PlaceTarget, reachable_spots
from cell.executive.steps import joint_move_to
from cell.hand import hand_model
from cell.hardware import CellDrivers
from core import CellError, CellLayout, DriverError, ExecutionOutcome, FloatArray, RGBDFrame
from core.gripper import HOLD_MARGIN_M, HandModel
from drivers.base import Arm, Camera, Gripper, World
from motion.collision import CellCollisionModel, layout_boxes
from motion.kinematics import ArmKinematics
from motion.plan import PlanParams
from motion.robots import robot_spec
from perception.background import BackgroundModel
from perception.pipeline import GraspDetector, PerceptionParams

log = logging.getLogger(__name__)

# Release height above the place bin's floor [m] (the plan adds its place height above this).
PLACE_ABOVE_FLOOR_M = 0.04
AT_OBSERVE_RAD = 1e-3  # the arm stands at observe when every joint is this close to it [rad]


def place_position(layout: CellLayout, xy: FloatArray | None = None) -> FloatArray:
    """Where the TCP releases an object in ``layout``'s place bin (over ``xy`` [m], default its
    centre), before the plan's place height [m], world."""
    b = layout.place_bin
    at = b.center if xy is None else xy[:2]
    return np.array([*at, b.floor_thickness + PLACE_ABOVE_FLOOR_M])


@dataclass
class Calibration:
    """What calibration measured: the empty bin's background and the camera's view of the bin."""

    background: BackgroundModel
    detector: GraspDetector
    view: CameraView


@dataclass
class Rig:
    """The devices and models one controller works with; skills share it."""

    cell_id: str
    arm: Arm
    gripper: Gripper
    camera: Camera
    world: World | None
    kin: ArmKinematics
    hand: HandModel  # the one gripper model: perception validates with it, the planner checks with it
    collision: CellCollisionModel
    layout: CellLayout
    perception: PerceptionParams
    motion: PlanParams
    params: ControllerParams
    events: EventStream
    calibration: Calibration | None = None
    roi: npt.NDArray[np.bool_] | None = None  # (H, W) the pick bin in the camera's image
    last_frame: RGBDFrame | None = None  # the camera's previous frame, for the frozen check
    bad_frames: int = 0  # unusable frames in a row
    spare_models: dict[str, object] = field(default_factory=dict)  # models kept for other threads, by use
    _place_spots: list[FloatArray] | None = None

    @classmethod
    def build(
        cls,
        cell_id: str,
        drivers: CellDrivers,
        layout: CellLayout,
        perception: PerceptionParams,
        motion: PlanParams,
        params: ControllerParams,
        events: EventStream,
    ) -> Rig:
        """The rig of a cell's drivers: the arm's kinematics and the cell's collision model.

        Raises:
            CellError: The cell has no arm or no gripper.
        """
        if drivers.arm is None or drivers.gripper is None:
            raise CellError(f"{cell_id}: a controller needs an arm and a gripper")
        kin = ArmKinematics(robot_spec(drivers.arm.model.robot), drivers.arm.model.T_world_base)
        hand = hand_model(kin.spec.gripper, perception, motion)
        collision = CellCollisionModel(kin, layout_boxes(layout), hand)
        return cls(
            cell_id,
            drivers.arm,
            drivers.gripper,
            drivers.camera,
            drivers.world,
            kin,
            hand,
            collision,
            layout,
            perception,
            motion,
            params,
            events,
        )

    def now(self) -> float:
        """The drivers' clock [s]: the sim clock in simulation, monotonic time on hardware."""
        return self.world.now if self.world is not None else time.monotonic()

    def charge(self, seconds: float) -> None:
        """The arm stood still ``seconds`` [s] (compute); in fast sim, let that time pass."""
        if self.world is not None and seconds > 0:
            self.world.charge(seconds)

    @property
    def calibrated(self) -> Calibration:
        """Raises:
        CellError: The cell has not been calibrated yet."""
        if self.calibration is None:
            raise CellError(f"{self.cell_id}: not calibrated")
        return self.calibration

    async def capture(self) -> tuple[RGBDFrame, str | None]:
        """A frame and, if it cannot be decided from, why (blind, stale, frozen); charges the
        camera's frame period.

        Raises:
            DriverError: The camera failed, or gave ``health.max_bad_frames`` unusable frames in
                a row (a camera fault).
        """
        frame = await self.camera.capture()
        health = self.params.health
        if self.roi is None:  # the camera does not move: its view of the bin is found once
            self.roi = pick_bin_roi(self.layout, frame)
        problem = frame_problem(frame, self.last_frame, self.roi, self.now(), health)
        self.last_frame = frame
        self.charge(self.params.camera_frame_s)
        self.bad_frames = self.bad_frames + 1 if problem else 0
        if self.bad_frames >= health.max_bad_frames:
            raise DriverError(
                self.camera.name, f"{self.bad_frames} unusable frames in a row, the last {problem}"
            )
        return frame, problem

    @property
    def place_position(self) -> FloatArray:
        """Where the TCP releases an object at the place bin's centre, before the plan's place
        height [m], world."""
        return place_position(self.layout)

    @property
    def place_spots(self) -> list[FloatArray]:
        """The place bin's release spots the arm reaches (:mod:`cell.executive.place_fill`),
        found once."""
        if self._place_spots is None:
            release_z = float(self.place_position[2]) + self.motion.place_height_m
            self._place_spots = reachable_spots(self.kin, self.layout, release_z)
        return self._place_spots

    def place_target(
        self, fill: PlaceFill, half_size_m: float, pending: tuple[int, float] | None = None
    ) -> PlaceTarget:
        """Where an object reaching ``half_size_m`` [m] from the TCP goes in the place bin
        (``pending``: a spot and the height of an object on its way there): the release point and
        the height of the pile at it."""
        spot = fill.choose(half_size_m, pending)
        return PlaceTarget(place_position(self.layout, fill.spots[spot]), fill.pile_m(spot, pending))

    async def holding(self) -> bool:
        """Do the fingers stand open on something (from the gripper's width alone)?"""
        width = await self.gripper.width()
        return bool(width > self.kin.spec.gripper.closed_width_m + HOLD_MARGIN_M)

    async def stop_arm(self, timeout_s: float) -> Exception | None:
        """Command the arm's stop; the error if the arm could not be told, or did not confirm
        within ``timeout_s`` [s] (logged, returned: the caller decides what it means)."""
        try:
            async with asyncio.timeout(timeout_s):  # awaited in place, not in a task of its own: the
                await self.arm.stop()  # stop reaches the arm before a cancelled skill runs again
        except TimeoutError:
            log.error("%s: the arm did not confirm its stop within %.1f s", self.cell_id, timeout_s)
            return DriverError(self.arm.name, f"stop not confirmed within {timeout_s} s")
        except Exception as exc:
            log.exception("%s: the arm's stop failed", self.cell_id)
            return exc
        return None

    def at_observe(self, q: FloatArray) -> bool:
        """Whether joints ``q`` [rad] stand at the observe pose (every joint within
        ``AT_OBSERVE_RAD``)."""
        return (
            float(np.abs(np.asarray(q, dtype=float) - np.array(self.kin.spec.observe)).max()) < AT_OBSERVE_RAD
        )

    async def move_to_observe(self, halted: Callable[[], bool] | None = None) -> None:
        """Joint move to the observe pose (out of the camera's view); nothing if already there,
        or if ``halted()`` says a stop came while the joints were read.

        Raises:
            DriverError: The move did not complete.
        """
        q = (await self.arm.joint_state()).position
        observe = np.array(self.kin.spec.observe)
        if self.at_observe(q) or (halted is not None and halted()):
            return
        # From the joints clipped to the limits: an arm stopped at a limit can stand a hair past it.
        move = joint_move_to(self.kin, self.motion, self.kin.clip(q), observe, "to_observe")
        self.events.emit(ArmMoving("to_observe", move, self.now()))
        result = await self.arm.execute(move)
        if result.outcome is not ExecutionOutcome.COMPLETED:
            self.events.emit(MotionCut("to_observe", result.outcome.value, self.now()))
            raise DriverError(self.arm.name, f"return to observe ended {result.outcome.value}")
