"""The safety rules every real arm driver applies before it moves (docs/drivers.md).

- the trajectory must start where the arm is (0.01 rad by default): a goal planned before a stop
  or from a stale state is refused, never resumed;
- every TCP pose along it (sampled) must lie inside the configured workspace box;
- the joints must stay within the arm's position limits.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
from pydantic import Field, model_validator

from core import ArmModel, JointLimits, JointState, JointTrajectory
from core.errors import DriverError
from core.params import StrictParams
from core.transforms import T_from_xyz_rpy
from drivers.base import Arm
from motion.kinematics import ArmKinematics
from motion.robots import RobotSpec
from motion.urdf import arm_model

FloatArray = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]
T = TypeVar("T")
WORKSPACE_SAMPLES = 25  # TCP poses checked along a trajectory (and its last sample)


class WorkspaceBox(StrictParams):
    """Axis-aligned box the TCP must stay in, in the cell's world frame [m]."""

    min_xyz: Vec3 = Field(description="lower corner [m]")
    max_xyz: Vec3 = Field(description="upper corner [m]")

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceBox:
        if any(lo >= hi for lo, hi in zip(self.min_xyz, self.max_xyz, strict=True)):
            raise ValueError(
                f"min_xyz must be below max_xyz on every axis, got {self.min_xyz} / {self.max_xyz}"
            )
        return self

    def contains(self, xyz: FloatArray) -> bool:
        return bool(np.all(xyz >= np.asarray(self.min_xyz)) and np.all(xyz <= np.asarray(self.max_xyz)))


def check_start(driver: str, actual: FloatArray, trajectory: JointTrajectory, tolerance_rad: float) -> None:
    """Refuse a trajectory that does not start at the arm's actual joints.

    Raises:
        DriverError: The largest joint error exceeds ``tolerance_rad``.
    """
    error = np.abs(np.asarray(actual) - trajectory.positions[0])
    worst = int(np.argmax(error))
    if error[worst] > tolerance_rad:
        raise DriverError(
            driver,
            f"refused: the trajectory starts {error[worst]:.4f} rad from the arm at "
            f"{trajectory.joint_names[worst]} (tolerance {tolerance_rad} rad); "
            "re-plan from the actual joints",
        )


def check_limits(driver: str, trajectory: JointTrajectory, limits: JointLimits) -> None:
    """Refuse a trajectory that leaves the joint position limits."""
    below = trajectory.positions < limits.lower - 1e-6
    above = trajectory.positions > limits.upper + 1e-6
    if below.any() or above.any():
        joint = int(np.nonzero((below | above).any(axis=0))[0][0])
        raise DriverError(driver, f"refused: {trajectory.joint_names[joint]} leaves its position limits")


def check_workspace(
    driver: str, trajectory: JointTrajectory, fk: Callable[[FloatArray], FloatArray], box: WorkspaceBox | None
) -> None:
    """Refuse a trajectory whose TCP leaves ``box`` at any of the sampled poses."""
    if box is None:
        return
    n = len(trajectory.times)
    for i in sorted({*np.linspace(0, n - 1, min(n, WORKSPACE_SAMPLES)).astype(int).tolist(), n - 1}):
        xyz = fk(trajectory.positions[i])[:3, 3]
        if not box.contains(xyz):
            raise DriverError(
                driver,
                f"refused: the TCP would reach {np.round(xyz, 3).tolist()} m at "
                f"t = {trajectory.times[i]:.2f} s, outside the workspace {box.min_xyz} - {box.max_xyz}",
            )


class GuardedArmParams(StrictParams):
    """What every real arm shares: where its base is, how close a trajectory must start, and the
    box its TCP must stay in."""

    base_xyz: Vec3 = (0.0, 0.0, 0.0)
    base_rpy: Vec3 = (0.0, 0.0, 0.0)
    start_tolerance_rad: float = Field(0.01, gt=0.0, le=0.1)
    workspace: WorkspaceBox = WorkspaceBox(min_xyz=(-0.9, -0.9, 0.0), max_xyz=(0.9, 0.9, 1.0))


class GuardedArm(Arm):
    """Base of the real arms: the robot model, and the checks every move passes first."""

    def __init__(self, name: str, spec: RobotSpec, params: GuardedArmParams) -> None:
        super().__init__(name)
        self.spec = spec
        self.guard = params
        self.T_world_base = T_from_xyz_rpy(params.base_xyz, params.base_rpy)
        self._model: ArmModel | None = None
        self._kin: ArmKinematics | None = None

    @property
    def model(self) -> ArmModel:
        if self._model is None:
            self._model = arm_model(self.spec, self.T_world_base)
        return self._model

    def tcp_pose(self, q: FloatArray) -> FloatArray:
        """(4, 4) world pose of the TCP at joints ``q``."""
        if self._kin is None:
            self._kin = ArmKinematics(self.spec, self.T_world_base)
        return self._kin.fk(q)

    async def checked_start(self, trajectory: JointTrajectory) -> JointState:
        """Every rule before a move (module docstring); returns the actual state it starts from.

        Raises:
            DriverError: In protective stop, wrong joints, start mismatch, limits or workspace.
        """
        self._require_ready("execute")
        if self.protective_stop:
            raise DriverError(self.name, "in protective stop: recover() before moving")
        if trajectory.joint_names != self.spec.arm_joints:
            raise DriverError(
                self.name, f"trajectory joints {trajectory.joint_names} are not {self.spec.arm_joints}"
            )
        start = await self.joint_state()
        check_start(self.name, start.position, trajectory, self.guard.start_tolerance_rad)
        check_limits(self.name, trajectory, self.spec.limits)
        check_workspace(self.name, trajectory, self.tcp_pose, self.guard.workspace)
        return start


class SerialWorker:
    """One thread per device: every vendor call goes through it, in order.

    Vendor control interfaces (ur_rtde's RTDEControlInterface among them) are not thread-safe
    and block; running them here keeps the event loop free and the calls serialised.
    """

    def __init__(self, name: str) -> None:
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)

    async def call(self, fn: Callable[..., T], *args: Any) -> T:
        return await asyncio.get_running_loop().run_in_executor(self._pool, fn, *args)

    def close(self) -> None:
        self._pool.shutdown(wait=True)

    async def finish(self, last: Callable[[], object] | None = None) -> None:
        """Run ``last`` (the device's own stop or close), if any, on the worker; then close it."""
        try:
            if last is not None:
                await self.call(last)
        finally:
            self.close()
