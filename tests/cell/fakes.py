"""Fake devices for fast controller tests: boxes in a pick bin seen by a synthetic depth camera,
an arm that executes instantly on a fake clock, a gripper whose grip outcome is scripted.

Fakes stand in for hardware at the driver boundary only; the controller, perception and planning
(Pinocchio, Ruckig, coal) all run for real, on each robot's own sim cell config (layout, base
pose, camera pose, gripper), so one controller suite runs over the UR5, Baxter and YuMi.
"""

from __future__ import annotations

import asyncio
import enum
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np

from cell.config import CellConfig, load_config
from cell.controller_params import ControllerParams
from cell.events import CellEvent, EventStream
from cell.executive.controller import Controller
from cell.executive.hold_watch import PLACE_BIN_INSET_M, over_bin
from cell.hardware import CellDrivers
from cell.journal import Journal, journal_subscriber, read_journal
from core import (
    ArmModel,
    CameraIntrinsics,
    DriverError,
    ExecutionOutcome,
    ExecutionResult,
    GripResult,
    JointState,
    JointTrajectory,
    RGBDFrame,
    StrictParams,
    T_from_xyz_rpy,
)
from drivers.base import Arm, Camera, Gripper, World
from motion.kinematics import ArmKinematics
from motion.robots import RobotSpec, robot_spec
from motion.urdf import TCP_FRAME, compose_urdf
from perception.geometry import project
from tests.conftest import REPO

K = CameraIntrinsics(640, 480, 589.3, 589.3, 319.5, 239.5)
ROBOTS = ("ur5", "baxter", "yumi")


class FakeWorld(World):
    """Only a clock: devices advance it by what their actions would take."""

    Params: ClassVar[type[StrictParams]] = StrictParams

    def __init__(self) -> None:
        super().__init__("fake_world")
        self.t = 0.0

    @property
    def now(self) -> float:
        return self.t

    def charge(self, seconds: float) -> None:
        self.t += seconds

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...


@dataclass(frozen=True)
class Box:
    """A box standing in the pick bin: centre offset from the bin's centre [m], size [m], height [m]."""

    dx: float
    dy: float
    sx: float
    sy: float
    height: float


# Three boxes every robot's gripper can close across (30 mm sides), highest picked first.
THREE_BOXES = (
    Box(0.0, -0.04, 0.03, 0.045, 0.05),
    Box(0.03, 0.035, 0.03, 0.045, 0.04),
    Box(-0.03, 0.035, 0.03, 0.045, 0.03),
)


@dataclass
class FakeBin:
    """Boxes on the pick bin's floor as the overhead camera sees them (depth along its axis)."""

    config: CellConfig
    boxes: list[Box] = field(default_factory=list)

    @property
    def T_world_camera(self) -> np.ndarray:
        pose = self.config.drivers["camera"].params.pose
        return T_from_xyz_rpy(pose.xyz, pose.rpy)

    def depth(self) -> np.ndarray:
        b = self.config.layout.pick_bin
        T = self.T_world_camera
        camera_z = float(T[2, 3])
        z = np.full((K.height, K.width), camera_z - b.floor_thickness, np.float32)
        T_camera_world = np.linalg.inv(T)
        for box in sorted(self.boxes, key=lambda x: x.height):
            top = b.floor_thickness + box.height
            cx, cy = b.center[0] + box.dx, b.center[1] + box.dy
            corners = np.array(
                [
                    [cx + sx * box.sx / 2, cy + sy * box.sy / 2, top]
                    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
                ]
            )
            uv = project(corners @ T_camera_world[:3, :3].T + T_camera_world[:3, 3], K)
            cv2.fillConvexPoly(z, np.round(uv).astype(np.int32), float(camera_z - top))
        return z

    def take_at(self, xy: np.ndarray) -> Box | None:
        """The box under the fingers at world ``xy`` [m] leaves the bin (None: nothing there)."""
        centre = np.array(self.config.layout.pick_bin.center)
        under = [b for b in self.boxes if max(abs(xy - centre - (b.dx, b.dy)) / (b.sx / 2, b.sy / 2)) <= 1.0]
        if not under:
            return None
        box = max(under, key=lambda b: b.height)
        self.boxes.remove(box)
        return box


class FakeCamera(Camera):
    """Renders the bin with a depth sensor's noise (``noise_m`` [m] std, seeded: no two frames are
    alike); each capture takes ``capture_s`` [s] of the fake clock (exposure, transfer)."""

    Params: ClassVar[type[StrictParams]] = StrictParams

    def __init__(
        self, bin_: FakeBin, world: FakeWorld, capture_s: float = 0.0, noise_m: float = 0.0005
    ) -> None:
        super().__init__("fake_camera")
        self.bin, self.world, self.seq, self.capture_s = bin_, world, 0, capture_s
        self.noise_m = noise_m
        self.rng = np.random.default_rng(0)
        self.breakdown: Callable[[RGBDFrame, RGBDFrame | None], RGBDFrame] | None = None  # (frame, last)
        self.last: RGBDFrame | None = None

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...

    async def _capture(self) -> RGBDFrame:
        self.seq += 1
        self.world.t += self.capture_s
        rgb = np.full((K.height, K.width, 3), 120, np.uint8)
        depth = self.bin.depth() + self.rng.normal(0.0, self.noise_m, (K.height, K.width)).astype(np.float32)
        frame = RGBDFrame(rgb, depth, K, self.bin.T_world_camera, self.world.now, self.seq - 1)
        if self.breakdown is not None:
            frame = self.breakdown(frame, self.last)
        self.last = frame
        return frame


class FakeArm(Arm):
    """Executes a trajectory at once, advancing the fake clock by its duration."""

    Params: ClassVar[type[StrictParams]] = StrictParams

    def __init__(self, world: FakeWorld, spec: RobotSpec, T_world_base: np.ndarray) -> None:
        super().__init__("fake_arm")
        self.world, self.spec = world, spec
        self.q = np.array(spec.observe)
        self.executed: list[JointTrajectory] = []
        self.stops = 0
        self.yields = 0  # >0: a motion hands the event loop this many turns, as a real one streams
        self.log: list[str] = []  # "move", "stop", "cancelled", in order
        self.before_execute: Callable[[int], Awaitable[None]] | None = None
        self._model = ArmModel(
            str(compose_urdf(spec)), spec.arm_joints, TCP_FRAME, spec.limits, T_world_base, spec.name
        )

    @property
    def model(self) -> ArmModel:
        return self._model

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...

    async def joint_state(self) -> JointState:
        return JointState(self.spec.arm_joints, self.q.copy(), np.zeros(len(self.q)), self.world.now)

    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        if self.before_execute is not None:
            await self.before_execute(len(self.executed))
        if np.abs(trajectory.positions[0] - self.q).max() > 0.02:
            raise DriverError(self.name, "trajectory does not start at the arm")
        self.executed.append(trajectory)
        start = self.world.t
        try:
            for k in range(1, self.yields + 1):  # streams: the arm stands on the path between turns
                self.log.append("move")
                self._go_along(trajectory, trajectory.duration * k / (self.yields + 1), start)
                await asyncio.sleep(0)
        except asyncio.CancelledError:
            self.log.append("cancelled")
            raise
        self.world.t = start + trajectory.duration
        self.q = trajectory.positions[-1].copy()
        return ExecutionResult(ExecutionOutcome.COMPLETED, await self.joint_state(), trajectory.duration)

    def _go_along(self, trajectory: JointTrajectory, t: float, start: float) -> None:
        """Stand where ``trajectory`` is ``t`` [s] after it began at clock time ``start``."""
        times = np.asarray(trajectory.times, dtype=float)
        self.q = np.array([np.interp(t, times, trajectory.positions[:, j]) for j in range(len(self.q))])
        self.world.t = start + t

    async def stop(self) -> None:
        self.stops += 1
        self.log.append("stop")

    @property
    def protective_stop(self) -> bool:
        return False


class Grip(enum.Enum):
    """What happens when the fingers close (scripted per close)."""

    HOLD = "hold"  # takes the highest box out of the bin and keeps it to the place bin
    EMPTY = "empty"  # closes on nothing
    SLIP_IN_LIFT = "slip_in_lift"  # loses the box while lifting: it falls back into the bin
    DROP_IN_TRANSFER = "drop_in_transfer"  # loses it on the way (outside the bin)
    # loses it over the place bin (at the second width read there: the arm settling), into that bin
    LOSE_OVER_PLACE_BIN = "lose_over_place_bin"
    PHANTOM = "phantom"  # stalls open on something, but the box stays in the bin
    TWO = "two"  # takes the two highest boxes at once


class FakeGripper(Gripper):
    """Holds according to ``grips`` (``Grip.HOLD`` once the script runs out) the box under the
    fingers (from the arm's forward kinematics); the width it reports is what a real gripper's
    sensor would show, the only thing the controller judges from."""

    Params: ClassVar[type[StrictParams]] = StrictParams
    HELD_WIDTH_M = 0.03

    def __init__(
        self, bin_: FakeBin, world: FakeWorld, arm: FakeArm, grips: list[Grip] | None = None
    ) -> None:
        super().__init__("fake_gripper")
        self.bin, self.world, self.arm, self.spec = bin_, world, arm, arm.spec
        self.kin = ArmKinematics(arm.spec, arm.model.T_world_base)
        self.grips = list(grips or [])
        self.actions: list[str] = []
        self._width = self.spec.gripper.max_width_m
        self._grip = Grip.EMPTY
        self._held: Box | None = None
        self._reads = 0
        self._reads_over_place_bin = 0

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...

    async def open(self, width: float) -> None:
        self.actions.append("open")
        self._width, self._held, self._grip = width, None, Grip.EMPTY
        self.world.t += 0.2

    async def close(self, force: float) -> GripResult:
        self.actions.append("close")
        self._grip = self.grips.pop(0) if self.grips else Grip.HOLD
        self._reads = self._reads_over_place_bin = 0
        tcp_xy = self.kin.fk((await self.arm.joint_state()).position)[:2, 3]
        if self._grip in (
            Grip.HOLD,
            Grip.SLIP_IN_LIFT,
            Grip.DROP_IN_TRANSFER,
            Grip.LOSE_OVER_PLACE_BIN,
            Grip.TWO,
        ):
            self._held = self.bin.take_at(tcp_xy)
        if self._grip is Grip.TWO and self._held is not None and self.bin.boxes:
            self.bin.boxes.remove(
                min(self.bin.boxes, key=lambda b: np.hypot(b.dx - self._held.dx, b.dy - self._held.dy))
            )
        holding = self._grip is not Grip.EMPTY and (self._held is not None or self._grip is Grip.PHANTOM)
        self._width = self.HELD_WIDTH_M if holding else self.spec.gripper.closed_width_m
        self.world.t += 0.3
        return GripResult(self._width, holding, force)

    async def _over_place_bin(self) -> int:
        """Width reads so far with the TCP over the place bin (where the controller's watch
        takes a loss for one into that bin)."""
        tcp = self.kin.fk((await self.arm.joint_state()).position)[:3, 3]
        self._reads_over_place_bin += over_bin(tcp, self.bin.config.layout.place_bin, PLACE_BIN_INSET_M)
        return self._reads_over_place_bin

    async def width(self) -> float:
        self._reads += 1
        lost = (
            (self._grip is Grip.SLIP_IN_LIFT and self._reads >= 1)
            or (self._grip is Grip.DROP_IN_TRANSFER and self._reads >= 2)
            or (self._grip is Grip.LOSE_OVER_PLACE_BIN and await self._over_place_bin() >= 2)
        )
        if lost and self._width > self.spec.gripper.closed_width_m:
            if self._grip is Grip.SLIP_IN_LIFT and self._held is not None:
                self.bin.boxes.append(self._held)
            self._held, self._width = None, self.spec.gripper.closed_width_m
        return self._width


@dataclass
class FakeCell:
    """A controller on fake devices, its events and journal."""

    robot: str
    controller: Controller
    world: FakeWorld
    bin: FakeBin
    camera: FakeCamera
    arm: Any  # a FakeArm, or a real arm driver on a fake transport
    gripper: FakeGripper
    events: EventStream
    journal: Journal

    def on(self, kind: type[Any], handler: Callable[[Any], None]) -> None:
        """Call ``handler`` with every event of type ``kind``."""

        def pick(event: CellEvent) -> None:
            if isinstance(event, kind):
                handler(event)

        self.events.subscribe(pick)

    def records(self, kind: str) -> list[dict[str, Any]]:
        return [r for r in read_journal(self.journal.path) if r["kind"] == kind]

    def states(self) -> list[str]:
        return [r["state"] for r in self.records("state")]

    async def start(self) -> None:
        for driver in (self.world, self.camera, self.arm, self.gripper):
            await driver.setup()


def sim_config(robot: str, **controller: Any) -> CellConfig:
    """The robot's sim cell config, with ``controller`` settings over its own."""
    import dataclasses

    config = load_config(REPO / "configs" / f"{robot}_sim.yaml")
    params = ControllerParams.model_validate({**config.controller.model_dump(), **controller})
    return dataclasses.replace(config, controller=params)


def make_cell(
    tmp_path: Path,
    robot: str = "ur5",
    grips: list[Grip] | None = None,
    capture_s: float = 0.0,
    config: CellConfig | None = None,
    arm: Arm | None = None,
    **controller: Any,
) -> FakeCell:
    """A controller for ``robot`` (its sim config) on fake devices (or on ``arm``, with the fake
    camera and gripper); the bin starts empty."""
    config = config or sim_config(robot, **controller)
    spec = robot_spec(robot)
    arm_params = config.drivers["arm"].params
    T_world_base = T_from_xyz_rpy(arm_params.base_xyz, arm_params.base_rpy)
    world, bin_ = FakeWorld(), FakeBin(config)
    camera = FakeCamera(bin_, world, capture_s)
    arm = arm or FakeArm(world, spec, T_world_base)
    gripper = FakeGripper(bin_, world, arm, grips)
    events = EventStream()
    journal = Journal(tmp_path / "journal.jsonl")
    events.subscribe(journal_subscriber(journal))
    controller_ = Controller(
        config.cell_id,
        CellDrivers(camera, world, arm, gripper),
        config.layout,
        config.perception,
        config.motion,
        config.controller,
        events,
    )
    return FakeCell(robot, controller_, world, bin_, camera, arm, gripper, events, journal)
