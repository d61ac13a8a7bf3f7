"""ABB YuMi (IRB 14000) right arm and SmartGripper on ``abb-robot-client`` (``pickcell[yumi]``).

Motion: EGM joint streaming. The controller's RAPID task runs ``drivers/real/rapid/PickcellEGM.mod``
(``EGMActJoint`` + ``EGMRunJoint`` with a long ``\\CondTime``), which sends an ``EgmRobot``
message every 4 ms to ``egm_port``; a thread of this driver answers every message with the
joint target of the moment, so the arm holds its pose between trajectories and follows them
when asked. EGM numbers YuMi's joints as ABB does: the six robot axes carry joints 1-6 and the
arm-angle joint 7 (kinematically between 2 and 3) is the external axis; angles are degrees.
State and recovery: RWS (controller state, RAPID execution, speed ratio, restart).

Safety rules (docs/drivers.md): the trajectory must start within 0.01 rad of the actual joints,
stay in its limits and workspace; motors off or RAPID stopped during a trajectory is a
protective stop: the target drops to the actual joints, and motion is refused until
:meth:`YumiArm.recover`; no EGM feedback for ``feedback_timeout_s`` is a lost link (a fault).

Gripper: the SmartGripper is driven through RAPID persistent variables served by
``drivers/real/rapid/PickcellGripper.mod`` in a background task (RWS writes a command and a
sequence number; RAPID answers with the width, the holding flag and the sequence it finished).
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

from core import ExecutionOutcome, ExecutionResult, GripResult, JointState, JointTrajectory
from core.errors import DriverError
from core.params import StrictParams
from drivers.base import Gripper
from drivers.real.arm_guard import GuardedArm, GuardedArmParams, SerialWorker, WorkspaceBox
from drivers.registry import DriverContext
from drivers.vendor import VendorModule
from motion.robots import robot_spec

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]

ABB_EGM = VendorModule("abb_robot_client.egm", "yumi")
ABB_RWS = VendorModule("abb_robot_client.rws", "yumi")
# Our joint order is the kinematic chain 1, 2, 7, 3, 4, 5, 6; EGM's robot axes are 1-6.
ROBOT_AXES = (0, 1, 3, 4, 5, 6)
EXTERNAL_AXIS = 2


def to_egm_degrees(q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Joints in our order [rad] -> (robot axes 1-6, external axis [joint 7]) [deg]."""
    deg = np.rad2deg(np.asarray(q, dtype=float))
    return deg[list(ROBOT_AXES)], deg[[EXTERNAL_AXIS]]


def from_egm_degrees(robot_axes: FloatArray, external: FloatArray) -> FloatArray:
    """EGM feedback [deg] -> joints in our order [rad]."""
    q = np.zeros(7)
    q[list(ROBOT_AXES)] = np.deg2rad(np.asarray(robot_axes, dtype=float)[:6])
    q[EXTERNAL_AXIS] = np.deg2rad(float(np.asarray(external, dtype=float)[0]))
    return q


class RwsParams(StrictParams):
    host: str = Field(description="the IRC5 controller's IP (the service port is 192.168.125.1)")
    rws_port: int = Field(80, ge=1, le=65535, description="80 for RobotWare 6, 443 for RobotWare 7")
    username: str = "Default User"
    password: str = "robotics"

    def client(self, rws: Any) -> Any:
        scheme = "https" if self.rws_port == 443 else "http"
        return rws.RWS(f"{scheme}://{self.host}:{self.rws_port}", self.username, self.password)


class YumiArmParams(RwsParams, GuardedArmParams):
    side: Literal["right"] = "right"
    egm_port: int = Field(6511, ge=1, le=65535, description="UDP port the EGM device of ROB_R sends to")
    task: str = "T_ROB_R"
    speed_scaling: float = Field(0.1, gt=0.0, le=1.0, description="trajectories are slowed by this factor")
    settle_tolerance_rad: float = Field(0.01, gt=0.0, description="done when every joint is this close")
    settle_timeout_s: float = Field(1.0, gt=0.0)
    feedback_timeout_s: float = Field(0.5, gt=0.0, description="no EGM message this long = link lost")
    workspace: WorkspaceBox = WorkspaceBox(min_xyz=(-0.2, -0.7, 0.0), max_xyz=(0.8, 0.7, 0.9))


class YumiArm(GuardedArm):
    """YuMi's right arm streamed over EGM."""

    Params: ClassVar[type[StrictParams]] = YumiArmParams
    vendor_modules: ClassVar[tuple[VendorModule, ...]] = (ABB_EGM, ABB_RWS)

    def __init__(self, name: str, params: YumiArmParams) -> None:
        super().__init__(name, robot_spec("yumi"), params)
        self.params = params
        self._egm: Any = None
        self._rws: Any = None
        self._rws_worker: SerialWorker | None = None
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._lock = threading.Lock()
        # Shared with the EGM thread, under _lock:
        self._actual: FloatArray | None = None
        self._actual_velocity = np.zeros(7)
        self._last_feedback = 0.0
        self._motors_on = False
        self._rapid_running = False
        self._hold: FloatArray | None = None  # target while no trajectory runs
        self._plan: tuple[JointTrajectory, float, float] | None = None  # trajectory, start, stretch
        self._protective = False

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> YumiArm:
        return cls(name, params)

    # --- EGM thread ------------------------------------------------------------------------

    def _target(self, now: float) -> FloatArray | None:
        with self._lock:
            if self._plan is None:
                return self._hold
            trajectory, start, stretch = self._plan
            t = min((now - start) / stretch, trajectory.duration)
            return np.array([np.interp(t, trajectory.times, trajectory.positions[:, j]) for j in range(7)])

    def _egm_loop(self) -> None:
        """Answer every EGM message with the current target (runs until shutdown)."""
        while self._running.is_set():
            ok, state = self._egm.receive_from_robot(timeout=0.05)
            now = time.monotonic()
            if not ok or state is None or state.joint_angles is None:
                continue
            external = state.external_axes if state.external_axes is not None else np.zeros(1)
            q = from_egm_degrees(state.joint_angles, external)
            with self._lock:
                if self._actual is not None and now > self._last_feedback:
                    self._actual_velocity = (q - self._actual) / max(now - self._last_feedback, 1e-3)
                self._actual, self._last_feedback = q, now
                self._motors_on, self._rapid_running = bool(state.motors_on), bool(state.rapid_running)
                if self._hold is None:
                    self._hold = q.copy()
            target = self._target(now)
            if target is not None:
                robot_axes, external_axis = to_egm_degrees(target)
                self._egm.send_to_robot(robot_axes, external_joints=external_axis)

    # --- lifecycle -------------------------------------------------------------------------

    async def _connect(self) -> None:
        egm, rws = ABB_EGM.load(self.name), ABB_RWS.load(self.name)
        self._rws_worker = SerialWorker(f"{self.name}-rws")
        try:
            self._egm = egm.EGM(port=self.params.egm_port)
        except OSError as exc:
            raise DriverError(
                self.name, f"cannot listen for EGM on UDP {self.params.egm_port}: {exc}"
            ) from None
        self._rws = self.params.client(rws)
        self._running.set()
        self._thread = threading.Thread(target=self._egm_loop, name=f"{self.name}-egm", daemon=True)
        self._thread.start()
        state = await self._rws_call(self._rws.get_controller_state)
        deadline = time.monotonic() + 2 * self.params.feedback_timeout_s
        while self._actual is None:
            if time.monotonic() > deadline:
                raise DriverError(
                    self.name,
                    f"no EGM messages on UDP {self.params.egm_port} (controller {state}): "
                    "is PickcellEGM running?",
                )
            await asyncio.sleep(0.01)
        self._protective = not (self._motors_on and self._rapid_running)

    async def _disconnect(self) -> None:
        self._running.clear()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self._egm is not None:
            self._egm.socket.close()
        if self._rws_worker is not None:
            self._rws_worker.close()
        self._egm = self._thread = self._rws_worker = None

    async def _rws_call(self, fn: Any, *args: Any) -> Any:
        assert self._rws_worker is not None
        try:
            return await self._rws_worker.call(fn, *args)
        except OSError as exc:  # requests' connection errors are OSErrors
            raise DriverError(self.name, f"RWS at {self.params.host}:{self.params.rws_port}: {exc}") from None

    async def describe(self) -> dict[str, str]:
        execution = await self._rws_call(self._rws.get_execution_state)
        return {
            "host": self.params.host,
            "ports": f"RWS {self.params.rws_port}, EGM UDP {self.params.egm_port}",
            "controller": str(await self._rws_call(self._rws.get_controller_state)),
            "mode": str(await self._rws_call(self._rws.get_operation_mode)),
            "rapid": str(execution.ctrlexecstate),
        }

    # --- state -----------------------------------------------------------------------------

    def _snapshot(self) -> tuple[FloatArray, FloatArray, float, bool]:
        with self._lock:
            if self._actual is None:
                raise DriverError(self.name, "no EGM feedback yet")
            stale = time.monotonic() - self._last_feedback > self.params.feedback_timeout_s
            return self._actual.copy(), self._actual_velocity.copy(), self._last_feedback, stale

    async def joint_state(self) -> JointState:
        self._require_ready("joint_state")
        q, qd, stamp, stale = self._snapshot()
        if stale:
            raise DriverError(self.name, f"EGM link lost: no message for {self.params.feedback_timeout_s} s")
        return JointState(self.spec.arm_joints, q, qd, stamp)

    @property
    def protective_stop(self) -> bool:
        return self._protective

    def _halted(self) -> bool:
        with self._lock:
            return not (self._motors_on and self._rapid_running)

    def _drop_goal(self) -> None:
        """Forget the trajectory and hold where the arm is."""
        with self._lock:
            self._plan = None
            self._hold = None if self._actual is None else self._actual.copy()

    # --- motion ----------------------------------------------------------------------------

    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        await self.checked_start(trajectory)
        t0 = time.monotonic()
        stretch = 1.0 / self.params.speed_scaling
        with self._lock:
            self._plan = (trajectory, t0, stretch)
        goal = trajectory.positions[-1]
        end = t0 + trajectory.duration * stretch
        try:
            while True:
                await asyncio.sleep(0.004)
                state = await self.joint_state()  # raises on a lost link
                if self._halted():
                    self._drop_goal()
                    self._protective = True
                    log.warning(
                        "%s: the controller stopped during a trajectory; recover() before moving", self.name
                    )
                    return ExecutionResult(ExecutionOutcome.PROTECTIVE_STOP, state, time.monotonic() - t0)
                now = time.monotonic()
                settled = np.abs(state.position - goal).max() <= self.params.settle_tolerance_rad
                if now >= end and (settled or now >= end + self.params.settle_timeout_s):
                    break
        except asyncio.CancelledError:
            self._drop_goal()
            raise
        except DriverError:
            self._drop_goal()
            raise
        with self._lock:
            self._plan, self._hold = None, goal.copy()
        return ExecutionResult(ExecutionOutcome.COMPLETED, await self.joint_state(), time.monotonic() - t0)

    async def stop(self) -> None:
        if self.ready:
            self._drop_goal()

    async def recover(self) -> None:
        """After the operator reset the stop (motors on): restart RAPID, hold the actual joints.

        Raises:
            DriverError: The motors are still off, or RAPID does not come back.
        """
        state = await self._rws_call(self._rws.get_controller_state)
        if state != "motoron":
            raise DriverError(
                self.name, f"controller is {state!r}: reset the stop and switch the motors on first"
            )
        execution = await self._rws_call(self._rws.get_execution_state)
        if execution.ctrlexecstate != "running":
            await self._rws_call(self._rws.start, "asis", [self.params.task])
        deadline = time.monotonic() + 5.0
        while self._halted():
            if time.monotonic() > deadline:
                raise DriverError(self.name, "EGM does not report RAPID running with motors on after restart")
            await asyncio.sleep(0.02)
        self._drop_goal()
        self._protective = False


class YumiGripperParams(RwsParams):
    task: str = Field("T_GRIP_R", description="the background task running PickcellGripper.mod")
    max_width_m: float = Field(0.05, gt=0.0, le=0.1, description="SmartGripper: 0-25 mm per finger")
    max_force_n: float = Field(20.0, gt=0.0, description="SmartGripper's largest holding force [N]")
    command_timeout_s: float = Field(3.0, gt=0.0)
    poll_s: float = Field(0.02, gt=0.0)


GRIP_MOVE, GRIP_IN = 1, 2  # pc_grip_cmd values understood by PickcellGripper.mod


class YumiGripper(Gripper):
    """YuMi SmartGripper through RAPID variables of PickcellGripper.mod, over RWS."""

    Params: ClassVar[type[StrictParams]] = YumiGripperParams
    vendor_modules: ClassVar[tuple[VendorModule, ...]] = (ABB_RWS,)

    def __init__(self, name: str, params: YumiGripperParams) -> None:
        super().__init__(name)
        self.params = params
        self._rws: Any = None
        self._worker: SerialWorker | None = None
        self._seq = 0

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> YumiGripper:
        return cls(name, params)

    async def _connect(self) -> None:
        self._rws = self.params.client(ABB_RWS.load(self.name))
        self._worker = SerialWorker(self.name)
        self._seq = int(await self._num("pc_grip_done"))

    async def _disconnect(self) -> None:
        if self._worker is not None:
            self._worker.close()
        self._worker = None

    async def _num(self, var: str) -> float:
        assert self._worker is not None
        try:
            return float(await self._worker.call(self._rws.get_rapid_variable_num, var, self.params.task))
        except OSError as exc:
            raise DriverError(self.name, f"RWS at {self.params.host}: {exc}") from None

    async def _set(self, var: str, value: float) -> None:
        assert self._worker is not None
        try:
            await self._worker.call(self._rws.set_rapid_variable_num, var, value, self.params.task)
        except OSError as exc:
            raise DriverError(self.name, f"RWS at {self.params.host}: {exc}") from None

    async def _command(self, cmd: int, width_m: float, force_n: float) -> None:
        self._require_ready("gripper command")
        await self._set("pc_grip_arg_mm", round(1000 * width_m, 2))
        await self._set("pc_grip_force_n", round(min(force_n, self.params.max_force_n), 1))
        await self._set("pc_grip_cmd", cmd)
        self._seq += 1
        await self._set("pc_grip_seq", self._seq)
        deadline = time.monotonic() + self.params.command_timeout_s
        while int(await self._num("pc_grip_done")) != self._seq:
            if time.monotonic() > deadline:
                raise DriverError(
                    self.name, f"gripper command {cmd} not done in {self.params.command_timeout_s} s"
                )
            await asyncio.sleep(self.params.poll_s)

    async def describe(self) -> dict[str, str]:
        return {"host": self.params.host, "task": self.params.task, "width_m": f"{await self.width():.4f}"}

    async def open(self, width: float) -> None:
        await self._command(GRIP_MOVE, min(width, self.params.max_width_m), 0.0)

    async def close(self, force: float) -> GripResult:
        await self._command(GRIP_IN, 0.0, force)
        holding = await self._num("pc_grip_holding") > 0.5
        return GripResult(await self.width(), holding, min(force, self.params.max_force_n))

    async def width(self) -> float:
        return await self._num("pc_grip_width_mm") / 1000.0
