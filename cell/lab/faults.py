"""Fault injection for simulated cells: the sim drivers wrapped at their interfaces, each fault
armed when the controller's events reach its trigger (docs/reliability.md).

The wrappers change only what a failing device would change — a frame's pixels or time, a
motion that ends early, a grip that does not happen, a width that reads wrong, an error — so the
controller meets the fault as it would on hardware. Ground truth for the report (when a fault
fired, when the controller then commanded the arm's stop) is journaled beside the controller's
records as ``fault_truth`` at the end of the scene.
"""

from __future__ import annotations

import asyncio
import dataclasses
import time
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel

from cell.bus_link import BusLink
from cell.events import AttemptStarted, CellEvent, StateChanged
from cell.faults import FaultSpec
from cell.hardware import CellDrivers
from cell.journal import Journal
from core import (
    ArmModel,
    DriverError,
    ExecutionOutcome,
    ExecutionResult,
    GripResult,
    JointState,
    JointTrajectory,
    RGBDFrame,
    StrictParams,
)
from drivers.base import Arm, Camera, Driver, Gripper

Clock = Callable[[], float]


class _Wrapping:
    """The lifecycle and description of a wrapped driver are its own; ``strike`` records when an
    injected fault first changed what the device did (sim clock and host monotonic clock [s])."""

    inner: Driver
    clock: Clock
    struck_t: float | None = None
    struck_wall: float | None = None
    Params: ClassVar[type[BaseModel]] = StrictParams  # wrappers are built in code, never from config

    def __init__(self, inner: Driver, clock: Clock) -> None:
        super().__init__(inner.name)  # type: ignore[call-arg]  # the wrapped kind's Driver
        self.inner, self.clock = inner, clock
        self.fault: FaultSpec | None = None

    def strike(self) -> None:
        if self.struck_t is None:
            self.struck_t, self.struck_wall = self.clock(), time.monotonic()

    def forget_strike(self) -> None:
        self.struck_t = self.struck_wall = None

    async def _connect(self) -> None:
        await self.inner.setup()

    async def _disconnect(self) -> None:
        await self.inner.shutdown()

    async def describe(self) -> dict[str, str]:
        return await self.inner.describe()


class FaultyCamera(_Wrapping, Camera):
    """The sim camera with the camera faults: dropout, NaN, frozen and delayed frames, an error."""

    inner: Camera

    def __init__(self, inner: Camera, clock: Clock, seed: int = 0) -> None:
        super().__init__(inner, clock)
        self.frames_left = 0
        self.last: RGBDFrame | None = None
        self.rng = np.random.default_rng(seed)

    def inject(self, fault: FaultSpec) -> None:
        self.fault, self.frames_left = fault, fault.frames

    async def _capture(self) -> RGBDFrame:
        fault = self.fault
        if fault is not None and fault.kind == "camera_error":
            self.fault = None
            self.strike()
            raise DriverError(self.name, "injected: no frame (the camera's link is down)")
        frame = await self.inner.capture()
        if fault is not None and self.frames_left > 0:
            self.strike()
            self.frames_left -= 1
            frame = self._broken(frame, fault)
            if self.frames_left == 0:
                self.fault = None
        self.last = frame
        return frame

    def _broken(self, frame: RGBDFrame, fault: FaultSpec) -> RGBDFrame:
        if fault.kind == "camera_frozen":
            return self.last or frame
        if fault.kind == "camera_delay":
            return dataclasses.replace(frame, timestamp=frame.timestamp - fault.delay_s)
        depth = frame.depth.copy()
        if fault.kind == "camera_nan":
            depth[:] = np.nan
        else:  # camera_dropout
            depth[self.rng.random(depth.shape) < fault.dropout_share] = np.nan
        return dataclasses.replace(frame, depth=depth)


class FaultyArm(_Wrapping, Arm):
    """The sim arm with the arm faults: a protective stop or a link failure ``after_s`` into the
    next motion (the robot stops itself either way). Records when the controller commands stops."""

    inner: Arm

    def __init__(self, inner: Arm, clock: Clock) -> None:
        super().__init__(inner, clock)
        self.stop_times: list[tuple[float, float]] = []  # the controller's stop commands (sim, wall) [s]
        self._protective = False

    def inject(self, fault: FaultSpec) -> None:
        self.fault = fault

    @property
    def model(self) -> ArmModel:
        return self.inner.model

    async def joint_state(self) -> JointState:
        return await self.inner.joint_state()

    @property
    def protective_stop(self) -> bool:
        return self._protective or self.inner.protective_stop

    async def recover(self) -> None:
        await self.inner.recover()
        self._protective = False

    async def stop(self) -> None:
        self.stop_times.append((self.clock(), time.monotonic()))
        await self.inner.stop()

    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        if self._protective:
            raise DriverError(self.name, "in protective stop: recover before moving")
        fault, self.fault = self.fault, None
        if fault is None:
            return await self.inner.execute(trajectory)
        motion = asyncio.ensure_future(self.inner.execute(trajectory))
        t0 = self.clock()
        try:
            # 1e-9 s under after_s: a boundary that falls on a step is met whatever the clock's
            # last bits (it carries measured compute times), so the fault strikes at the same turn
            # of the sim arm's stepping (it yields every few steps) in every run.
            while not motion.done() and self.clock() - t0 < fault.after_s - 1e-9:
                await asyncio.sleep(0)  # the sim arm yields as it steps
        except asyncio.CancelledError:
            motion.cancel()
            await asyncio.wait({motion})
            raise
        self.strike()
        if not motion.done():
            await self.inner.stop()  # the robot stops itself
        result = await motion
        if fault.kind == "arm_error":
            raise DriverError(self.name, "injected: the robot's link failed mid-motion (it stopped itself)")
        self._protective = True
        return ExecutionResult(ExecutionOutcome.PROTECTIVE_STOP, result.final_state, result.duration_s)


class FaultyGripper(_Wrapping, Gripper):
    """The sim gripper with the gripper faults: a close that does not happen, a width sensor
    that reads wide, an error."""

    inner: Gripper

    def __init__(self, inner: Gripper, clock: Clock) -> None:
        super().__init__(inner, clock)
        self.width_offset_m = 0.0

    def inject(self, fault: FaultSpec) -> None:
        if fault.kind == "gripper_wrong_width":
            self.width_offset_m = fault.width_offset_m  # from now on
            self.strike()
        else:
            self.fault = fault

    async def open(self, width: float) -> None:
        await self.inner.open(width)

    async def close(self, force: float) -> GripResult:
        fault, self.fault = self.fault, None
        if fault is not None:
            self.strike()
        if fault is not None and fault.kind == "gripper_error":
            raise DriverError(self.name, "injected: the gripper does not answer")
        if fault is not None and fault.kind == "gripper_no_close":
            return GripResult(await self.width(), False, force)  # the fingers never moved
        grip = await self.inner.close(force)
        return dataclasses.replace(grip, width=grip.width + self.width_offset_m)

    async def width(self) -> float:
        return await self.inner.width() + self.width_offset_m


class FaultInjector:
    """Subscriber: fires each fault when its attempt (and phase) comes, journals that it did."""

    def __init__(
        self,
        faults: tuple[FaultSpec, ...],
        camera: FaultyCamera,
        arm: FaultyArm,
        gripper: FaultyGripper,
        journal: Journal,
        clock: Clock,
    ) -> None:
        self.pending = list(faults)
        self.fired: dict[
            int, tuple[float, float]
        ] = {}  # index in ``faults`` -> when it fired (sim, host) [s]
        self.faults = faults
        self.camera, self.arm, self.gripper = camera, arm, gripper
        self.journal, self.clock = journal, clock
        self.bus: BusLink | None = None
        self.begun = 0  # attempts begun in this scene

    def on_event(self, event: CellEvent) -> None:
        if isinstance(event, AttemptStarted):
            self.begun = event.index
            self._fire_due(None)
        elif isinstance(event, StateChanged):
            planning = event.state == "running_planning"  # the next attempt is about to begin
            self._fire_due(event.state, self.begun + 1 if planning else self.begun)

    def _fire_due(self, state: str | None, attempt: int | None = None) -> None:
        attempt = self.begun if attempt is None else attempt
        for fault in list(self.pending):
            if (
                attempt >= fault.at_attempt and fault.state == state
            ):  # a later attempt if that one ended sooner
                self.pending.remove(fault)
                self._fire(fault, attempt, state)

    def _fire(self, fault: FaultSpec, attempt: int, state: str | None) -> None:
        t = self.clock()
        self.fired[self.faults.index(fault)] = (t, time.monotonic())
        self.journal.write(
            "fault_injected", name=fault.label, fault=fault.kind, attempt=attempt, state=state, t=t
        )
        if fault.kind.startswith("camera_"):
            self.camera.inject(fault)
        elif fault.kind.startswith("arm_"):
            self.arm.inject(fault)
        elif fault.kind.startswith("gripper_"):
            self.gripper.inject(fault)
        elif self.bus is not None:  # bus_loss
            self.bus.bus.sever()

    def begin_scene(self) -> None:
        """A new scene: attempts count from 1 again, and what was measured belongs to the last."""
        self.begun = 0
        self.fired.clear()
        for device in (self.camera, self.arm, self.gripper):
            device.forget_strike()
        self.arm.stop_times.clear()

    def truth(self) -> list[dict[str, Any]]:
        """Per fault fired in this scene: when it fired, when it struck (the device first
        misbehaved; the firing itself for a lost bus), and the controller's first stop command for
        the arm after that, on the sim clock and on the host's monotonic clock [s]."""
        devices: dict[str, FaultyCamera | FaultyArm | FaultyGripper] = {
            "camera": self.camera,
            "arm": self.arm,
            "gripper": self.gripper,
        }
        rows = []
        for i, fault in enumerate(self.faults):
            if i not in self.fired:
                continue
            device = devices.get(fault.kind.split("_")[0])
            hit, hit_wall = (device.struck_t, device.struck_wall) if device is not None else (None, None)
            if hit is None:  # a lost bus, or a device not used again after its fault was armed
                hit, hit_wall = self.fired[i]
            stop_t, stop_wall = next(((t, w) for t, w in self.arm.stop_times if t >= hit), (None, None))
            rows.append(
                {
                    "name": fault.label,
                    "fault": fault.kind,
                    "fired_t": self.fired[i][0],
                    "hit_t": hit,
                    "arm_stop_t": stop_t,
                    "hit_wall": hit_wall,
                    "arm_stop_wall": stop_wall,
                }
            )
        return rows


def with_faults(
    drivers: CellDrivers, faults: tuple[FaultSpec, ...], journal: Journal, clock: Clock, seed: int = 0
) -> tuple[CellDrivers, FaultInjector]:
    """The drivers the controller is to drive, wrapped for ``faults``, and their injector."""
    if drivers.arm is None or drivers.gripper is None:
        raise DriverError("faults", "fault injection needs an arm and a gripper")
    camera, arm = FaultyCamera(drivers.camera, clock, seed), FaultyArm(drivers.arm, clock)
    gripper = FaultyGripper(drivers.gripper, clock)
    injector = FaultInjector(faults, camera, arm, gripper, journal, clock)
    return CellDrivers(camera, drivers.world, arm, gripper), injector
