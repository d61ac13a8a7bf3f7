"""Fake devices for fast controller tests: a bin of boxes seen by a synthetic depth camera,
an arm that executes instantly on a fake clock, a gripper whose grip outcome is scripted.

Fakes stand in for hardware at the driver boundary only; the controller, perception, planning
(Pinocchio, Ruckig, coal) all run for real.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from drivers.base import (
    Arm,
    ArmModel,
    Camera,
    ExecutionOutcome,
    ExecutionResult,
    Gripper,
    GripResult,
    JointState,
    JointTrajectory,
    RGBDFrame,
    World,
)
from drivers.errors import DriverError
from drivers.params import StrictParams
from motion.robots import robot_spec
from motion.urdf import TCP_FRAME, compose_urdf
from tests.perception.synthetic import FLOOR, T_DOWN, K

SPEC = robot_spec("ur5")


class FakeWorld(World):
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


@dataclass
class FakeBin:
    """Boxes as image rectangles (u, v, w, h) [px] with heights [m], highest picked first."""

    boxes: list[tuple[int, int, int, int, float]] = field(default_factory=list)

    def depth(self) -> np.ndarray:
        z = np.full((K.height, K.width), FLOOR - 0.01, np.float32)  # the bin floor's top
        for u, v, w, h, height in self.boxes:
            z[v : v + h, u : u + w] = FLOOR - 0.01 - height
        return z

    def remove_highest(self) -> None:
        if self.boxes:
            self.boxes.remove(max(self.boxes, key=lambda b: b[4]))


class FakeCamera(Camera):
    Params: ClassVar[type[StrictParams]] = StrictParams

    def __init__(self, bin_: FakeBin, world: FakeWorld) -> None:
        super().__init__("fake_camera")
        self.bin, self.world, self.seq = bin_, world, 0

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...

    async def _capture(self) -> RGBDFrame:
        self.seq += 1
        rgb = np.full((K.height, K.width, 3), 120, np.uint8)
        return RGBDFrame(rgb, self.bin.depth(), K, T_DOWN, self.world.now, self.seq - 1)


class FakeArm(Arm):
    Params: ClassVar[type[StrictParams]] = StrictParams

    def __init__(self, world: FakeWorld) -> None:
        super().__init__("fake_arm")
        self.world = world
        self.q = np.array(SPEC.observe)
        self.executed: list[JointTrajectory] = []
        self.stops = 0
        self.before_execute: Callable[[int], Awaitable[None]] | None = None
        self._model = ArmModel(
            str(compose_urdf(SPEC)), SPEC.arm_joints, TCP_FRAME, SPEC.limits, np.eye(4), "ur5"
        )

    @property
    def model(self) -> ArmModel:
        return self._model

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...

    async def joint_state(self) -> JointState:
        return JointState(SPEC.arm_joints, self.q.copy(), np.zeros(6), self.world.now)

    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        if self.before_execute is not None:
            await self.before_execute(len(self.executed))
        if np.abs(trajectory.positions[0] - self.q).max() > 0.02:
            raise DriverError(self.name, "trajectory does not start at the arm")
        self.executed.append(trajectory)
        self.world.t += trajectory.duration
        self.q = trajectory.positions[-1].copy()
        return ExecutionResult(ExecutionOutcome.COMPLETED, await self.joint_state(), trajectory.duration)

    async def stop(self) -> None:
        self.stops += 1

    @property
    def protective_stop(self) -> bool:
        return False


class FakeGripper(Gripper):
    """Holds after closing while ``grip_outcomes`` says so (True by default). A held object
    leaves the bin with the gripper: the highest box, since the controller picks highest first."""

    Params: ClassVar[type[StrictParams]] = StrictParams

    def __init__(self, bin_: FakeBin, world: FakeWorld, grip_outcomes: list[bool] | None = None) -> None:
        super().__init__("fake_gripper")
        self.bin, self.world = bin_, world
        self.grip_outcomes = list(grip_outcomes or [])
        self.holding = False
        self._width = SPEC.gripper.max_width_m

    async def _connect(self) -> None: ...
    async def _disconnect(self) -> None: ...

    async def open(self, width: float) -> None:
        self.holding = False
        self._width = width
        self.world.t += 0.2

    async def close(self, force: float) -> GripResult:
        self.holding = self.grip_outcomes.pop(0) if self.grip_outcomes else True
        if self.holding:
            self.bin.remove_highest()
        self._width = 0.035 if self.holding else 0.0
        self.world.t += 0.3
        return GripResult(self._width, self.holding, force)

    async def width(self) -> float:
        return self._width
