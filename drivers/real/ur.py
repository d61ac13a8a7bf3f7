"""Universal Robots arm on ``ur_rtde`` (``pickcell[ur]``): servoJ streaming of our trajectories.

Facts of the vendor interface this driver is built around (ur_rtde 1.6 documentation):
- ``RTDEControlInterface`` is not thread-safe and its calls block: every call goes through one
  worker thread per robot (:class:`SerialWorker`), in order;
- only motions started asynchronously can be stopped; the servoJ stream is our own loop, so a stop
  ends the loop and ``servoStop`` decelerates the arm;
- on a protective stop the blocking calls return False; the dashboard refuses to unlock it for
  5 s after the stop;
- the RTDE watchdog stops the robot when the stream is not kicked at ``watchdog_hz``.

On any stop the driver drops what it was doing, re-reads the actual joints and refuses motion
until :meth:`UrArm.recover`; the next trajectory must start at the actual joints (0.01 rad), so a
goal planned before the stop is never resumed. Speed scaling (the pendant's speed slider) is set
on the first connection (10 % by default) and every stream is stretched in time by the robot's
actual scaling, so the reference never runs ahead of the arm.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import ExecutionOutcome, ExecutionResult, JointState, JointTrajectory
from core.errors import DriverError
from core.params import StrictParams
from drivers.real.arm_guard import GuardedArm, GuardedArmParams, SerialWorker
from drivers.registry import DriverContext
from drivers.vendor import VendorModule
from motion.robots import robot_spec

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]

RTDE_CONTROL = VendorModule("rtde_control", "ur")
RTDE_RECEIVE = VendorModule("rtde_receive", "ur")
RTDE_IO = VendorModule("rtde_io", "ur")
DASHBOARD = VendorModule("dashboard_client", "ur")
RTDE_PORT, DASHBOARD_PORT = 30004, 29999


class UrArmParams(GuardedArmParams):
    host: str = Field(description="robot controller IP or host name")
    robot: Literal["ur5"] = "ur5"
    control_rate_hz: float = Field(500.0, ge=10.0, le=500.0, description="servoJ rate: e-series 500, CB3 125")
    speed_scaling: float = Field(0.1, gt=0.0, le=1.0, description="speed slider set on first connection")
    servo_lookahead_s: float = Field(0.1, ge=0.03, le=0.2)
    servo_gain: float = Field(300.0, ge=100.0, le=2000.0)
    watchdog_hz: float = Field(10.0, gt=0.0, description="the robot stops if the stream stalls this long")
    stop_deceleration: float = Field(4.0, gt=0.0, description="servoStop deceleration [rad/s^2]")
    unlock_delay_s: float = Field(5.0, ge=0.0, description="UR refuses to unlock a protective stop sooner")


class UrArm(GuardedArm):
    """A UR arm streamed with servoJ through ur_rtde."""

    Params: ClassVar[type[StrictParams]] = UrArmParams
    vendor_modules: ClassVar[tuple[VendorModule, ...]] = (RTDE_CONTROL, RTDE_RECEIVE, RTDE_IO, DASHBOARD)

    def __init__(self, name: str, params: UrArmParams) -> None:
        super().__init__(name, robot_spec(params.robot), params)
        self.params = params
        self._worker: SerialWorker | None = None
        self._control: Any = None
        self._receive: Any = None
        self._io: Any = None
        self._dashboard: Any = None
        self._protective = False
        self._stopped_at: float | None = None
        self._stop = threading.Event()
        self._streaming = False

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> UrArm:
        return cls(name, params)

    # --- lifecycle -------------------------------------------------------------------------

    async def _connect(self) -> None:
        control, receive, io, dashboard = (m.load(self.name) for m in self.vendor_modules)
        self._worker = SerialWorker(self.name)
        host, rate = self.params.host, self.params.control_rate_hz

        def open_all() -> None:
            self._receive = receive.RTDEReceiveInterface(host, rate)
            self._control = control.RTDEControlInterface(host, rate)
            self._io = io.RTDEIOInterface(host)
            self._dashboard = dashboard.DashboardClient(host)
            self._dashboard.connect()
            # A fresh connection starts slow: the operator raises the slider when satisfied.
            self._io.setSpeedSlider(self.params.speed_scaling)
            self._control.setWatchdog(self.params.watchdog_hz)
            self._protective = bool(self._receive.isProtectiveStopped())

        try:
            await self._worker.call(open_all)
        except RuntimeError as exc:  # ur_rtde raises RuntimeError when the robot cannot be reached
            raise DriverError(self.name, f"cannot connect to {host}: {exc}") from None
        if self._protective:
            self._stopped_at = time.monotonic()
            log.warning("%s: connected in protective stop; recover() before moving", self.name)

    async def _disconnect(self) -> None:
        worker = self._worker

        def close_all() -> None:
            for obj, method in (
                (self._control, "servoStop"),
                (self._control, "stopScript"),
                (self._control, "disconnect"),
                (self._receive, "disconnect"),
                (self._dashboard, "disconnect"),
            ):
                if obj is not None:
                    try:
                        getattr(obj, method)()
                    except RuntimeError as exc:
                        log.warning("%s: %s during shutdown: %s", self.name, method, exc)

        if worker is not None:
            await worker.call(close_all)
            worker.close()
        self._worker = None

    async def describe(self) -> dict[str, str]:
        def read() -> dict[str, str]:
            d = self._dashboard
            return {
                "host": self.params.host,
                "ports": f"RTDE {RTDE_PORT}, dashboard {DASHBOARD_PORT}",
                "model": str(d.getRobotModel()),
                "serial": str(d.getSerialNumber()),
                "polyscope": str(d.polyscopeVersion()),
                "safety": str(d.safetystatus()),
                "speed_scaling": f"{self._receive.getSpeedScaling():.2f}",
                "protective_stop": str(self._receive.isProtectiveStopped()),
            }

        return await self._call(read)

    # --- state -----------------------------------------------------------------------------

    async def _call(self, fn: Any, *args: Any) -> Any:
        self._require_ready(getattr(fn, "__name__", "call"))
        assert self._worker is not None
        return await self._worker.call(fn, *args)

    def _check_link(self) -> None:
        if not (self._control.isConnected() and self._receive.isConnected()):
            raise DriverError(self.name, f"connection to {self.params.host} lost")

    def _read_state(self) -> JointState:
        self._check_link()
        if self._receive.isProtectiveStopped() and not self._protective:
            self._protective, self._stopped_at = True, time.monotonic()
        q = np.asarray(self._receive.getActualQ(), dtype=float)
        qd = np.asarray(self._receive.getActualQd(), dtype=float)
        return JointState(self.spec.arm_joints, q, qd, time.monotonic())

    async def joint_state(self) -> JointState:
        state: JointState = await self._call(self._read_state)
        return state

    @property
    def protective_stop(self) -> bool:
        return self._protective

    # --- motion ----------------------------------------------------------------------------

    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        """Stream ``trajectory`` with servoJ; cancelling the task stops the arm."""
        await self.checked_start(trajectory)
        self._stop.clear()
        t0 = time.monotonic()
        assert self._worker is not None
        future = asyncio.ensure_future(self._worker.call(self._stream, trajectory))
        try:
            outcome: ExecutionOutcome = await asyncio.shield(future)
        except asyncio.CancelledError:
            self._stop.set()  # the stream ends at its next period and decelerates the arm
            await asyncio.wait([future])
            raise
        if outcome is ExecutionOutcome.PROTECTIVE_STOP:
            self._protective, self._stopped_at = True, time.monotonic()
            log.warning("%s: protective stop during a trajectory; motion refused until recover()", self.name)
        return ExecutionResult(outcome, await self.joint_state(), time.monotonic() - t0)

    def _stream(self, trajectory: JointTrajectory) -> ExecutionOutcome:
        """The servoJ loop (worker thread): one sample per control period until the end or a stop."""
        c, r, p = self._control, self._receive, self.params
        scaling = max(float(r.getSpeedScaling()), 1e-3)
        dt = 1.0 / p.control_rate_hz
        # Stretched by the robot's speed scaling, so the reference moves as fast as the arm may.
        ticks = np.arange(0.0, trajectory.duration / scaling + dt, dt) * scaling
        ticks = np.minimum(ticks, trajectory.duration)
        columns = [
            np.interp(ticks, trajectory.times, trajectory.positions[:, j])
            for j in range(trajectory.positions.shape[1])
        ]
        samples = np.column_stack(columns)
        self._streaming = True
        try:
            for q in samples:
                period = c.initPeriod()
                if self._stop.is_set():
                    c.servoStop(p.stop_deceleration)
                    return ExecutionOutcome.STOPPED
                ok = c.servoJ(q.tolist(), 0.0, 0.0, dt, p.servo_lookahead_s, p.servo_gain)
                c.kickWatchdog()
                if not ok or r.isProtectiveStopped():
                    self._check_link()  # a lost link is a fault, not a protective stop
                    return ExecutionOutcome.PROTECTIVE_STOP
                c.waitPeriod(period)
            c.servoStop(p.stop_deceleration)
            return ExecutionOutcome.COMPLETED
        finally:
            self._streaming = False

    async def stop(self) -> None:
        """Controlled stop: ends a running stream (which decelerates), else servoStop now."""
        if not self.ready:
            return
        self._stop.set()
        if not self._streaming:
            await self._call(self._control.servoStop, self.params.stop_deceleration)

    async def recover(self) -> None:
        """Unlock a protective stop once UR allows it (5 s after the stop), then re-read the joints.

        Raises:
            DriverError: The robot still reports a protective stop, or refused the unlock.
        """
        if not self._protective:
            return
        wait = (self._stopped_at or 0.0) + self.params.unlock_delay_s - time.monotonic()
        if wait > 0:
            log.info("%s: waiting %.1f s before unlocking the protective stop", self.name, wait)
            await asyncio.sleep(wait)

        def unlock() -> None:
            d = self._dashboard
            d.closeSafetyPopup()
            try:
                d.unlockProtectiveStop()
            except RuntimeError as exc:
                raise DriverError(self.name, f"unlock refused: {exc}") from None
            deadline = time.monotonic() + 5.0
            while self._receive.isProtectiveStopped():
                if time.monotonic() > deadline:
                    raise DriverError(self.name, "still in protective stop after the unlock")
                time.sleep(0.05)
            self._control.reuploadScript()  # ur_rtde's control script stops with the robot

        await self._call(unlock)
        self._protective, self._stopped_at = False, None
        state = await self.joint_state()
        log.info("%s: protective stop cleared at %s", self.name, np.round(state.position, 3).tolist())
