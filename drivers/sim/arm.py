"""Simulated arm: the robot + gripper URDF in the sim world, under position control.

``execute`` streams the trajectory's samples to PyBullet's joint motors at their times, stepping
physics in between, with the joints' rated efforts. A tracking error beyond the threshold (the arm
hit something) becomes a protective stop, as a real controller's would. ``stop`` commands zero
velocity at once (the motors hold where the arm is and brake it with their full effort, as a
stop category 1 would); cancelling ``execute`` without a stop brakes along a jerk-limited Ruckig
profile instead. The sim times of the last moving command and of the last stop are kept for the
lab's ground truth (``last_moving_command_t``, ``stop_command_t``).
"""

from __future__ import annotations

import asyncio
import logging
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from core import ArmModel, ExecutionOutcome, ExecutionResult, JointState, JointTrajectory
from core.errors import DriverError
from core.params import StrictParams
from core.transforms import T_from_xyz_rpy, quat_xyzw_from_R
from drivers.base import Arm
from drivers.registry import DriverContext
from drivers.sim.bullet import p
from drivers.sim.world import SimWorld, sim_world_of
from motion.robots import RobotSpec, robot_spec
from motion.trajectory import joint_move
from motion.urdf import arm_model

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]
YIELD_EVERY_STEPS = 24  # hand the event loop a turn every 0.1 s of sim time
START_TOLERANCE_RAD = 0.02  # a trajectory from rest must start this close to the arm [rad]
LAG_S = 0.1  # position-control lag behind a moving target [s]
# A floor under the joints' rated torques [N m], published or the URDF's, as the sim has had from its
# start: it lifts the wrists' ratings (UR5 28, Baxter 15 N m), which are for lighter hands than the
# gripper model, so Baxter's wrists run at 50 N m.
MIN_EFFORT_NM = 50.0


class SimArmParams(StrictParams):
    robot: Literal["ur5", "baxter", "yumi"] = "ur5"
    base_xyz: Vec3 = (0.0, 0.0, 0.0)
    base_rpy: Vec3 = (0.0, 0.0, 0.0)
    tracking_error_rad: float = Field(0.15, gt=0.0, description="protective stop beyond this [rad]")
    position_gain: float = Field(0.3, gt=0.0, le=1.0)


class SimArm(Arm):
    """Arm of the :class:`SimWorld`; its body also carries the gripper's fingers."""

    Params: ClassVar[type[StrictParams]] = SimArmParams

    def __init__(self, name: str, params: SimArmParams, world: SimWorld) -> None:
        super().__init__(name)
        self.params = params
        self.world = world
        self.spec: RobotSpec = robot_spec(params.robot)
        self.T_world_base = T_from_xyz_rpy(params.base_xyz, params.base_rpy)
        self.body = -1
        self._joint_index: list[int] = []
        self._efforts = np.zeros(len(self.spec.arm_joints))
        self._protective = False
        self._stop_requested = False
        self._model: ArmModel | None = None
        self.last_moving_command_t: float | None = None  # sim time [s] of the last non-zero velocity target
        self._last_target: np.ndarray | None = None  # the joints last commanded [rad]
        self.stop_command_t: float | None = None  # sim time [s] of the last stop()

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> SimArm:
        return cls(name, params, sim_world_of(context, "arm", name))

    @property
    def model(self) -> ArmModel:
        if self._model is None:
            self._model = arm_model(self.spec, self.T_world_base)
        return self._model

    async def _connect(self) -> None:
        if not self.world.ready:
            raise DriverError(self.name, "the sim world must be set up before its arm")
        self._load()
        self.world.on_reset(self._load)

    async def _disconnect(self) -> None:
        self.body = -1

    def _load(self) -> None:
        """(Re)create the robot body at the observe pose; the world calls this after a rebuild.

        The rebuilt world's clock starts at zero again: the last moving command belongs to the old
        one (a stop in the new world is judged against commands in it).
        """
        self.last_moving_command_t = None
        self._last_target = None
        c = self.world.client
        quat = quat_xyzw_from_R(self.T_world_base[:3, :3])
        self.body = int(
            p.loadURDF(
                self.model.urdf_path,
                self.T_world_base[:3, 3].tolist(),
                quat.tolist(),
                useFixedBase=True,
                flags=p.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=c,
            )
        )
        names = {
            p.getJointInfo(self.body, j, physicsClientId=c)[1].decode(): j
            for j in range(p.getNumJoints(self.body, physicsClientId=c))
        }
        missing = [n for n in self.spec.arm_joints if n not in names]
        if missing:
            raise DriverError(self.name, f"URDF lacks joints {missing}")
        self._joint_index = [names[n] for n in self.spec.arm_joints]
        self.joint_indices_by_name = names
        rated = (
            self.spec.efforts_nm
            if self.spec.efforts_nm is not None
            else [p.getJointInfo(self.body, j, physicsClientId=c)[10] for j in self._joint_index]
        )
        self._efforts = np.array([max(float(e), MIN_EFFORT_NM) for e in rated])
        for j, q in zip(self._joint_index, self.spec.observe, strict=True):
            p.resetJointState(self.body, j, q, 0.0, physicsClientId=c)
        self._hold(np.array(self.spec.observe))
        self.world.robot_body = self.body
        self._protective = False

    @property
    def efforts_nm(self) -> list[float]:
        """The motors' torque limits [N m], in ``arm_joints`` order (set at setup)."""
        return [float(e) for e in self._efforts]

    def _hold(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        self._last_target = np.array(q, dtype=float)
        if v is not None and np.any(v):
            self.last_moving_command_t = self.world.now
        p.setJointMotorControlArray(
            self.body,
            self._joint_index,
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=(v if v is not None else np.zeros_like(q)).tolist(),
            forces=self._efforts.tolist(),
            positionGains=[self.params.position_gain] * len(q),
            physicsClientId=self.world.client,
        )

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        states = p.getJointStates(self.body, self._joint_index, physicsClientId=self.world.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    async def joint_state(self) -> JointState:
        self._require_ready("joint_state")
        q, v = self._read()
        return JointState(self.spec.arm_joints, q, v, self.world.now)

    @property
    def protective_stop(self) -> bool:
        return self._protective

    def clear_protective_stop(self) -> None:
        """Operator recovery after a protective stop (the arm holds where it is)."""
        q, _ = self._read()
        self._hold(q)
        self._protective = False

    async def recover(self) -> None:
        self._require_ready("recover")
        self.clear_protective_stop()

    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        """Follow ``trajectory``; refuses while in protective stop; cancel = controlled stop."""
        self._require_ready("execute")
        if self._protective:
            raise DriverError(self.name, "in protective stop: recover before moving")
        if trajectory.joint_names != self.spec.arm_joints:
            raise DriverError(
                self.name, f"trajectory joints {trajectory.joint_names} are not {self.spec.arm_joints}"
            )
        q_now, _ = self._read()
        start_error = float(np.abs(q_now - trajectory.positions[0]).max())
        # A trajectory that continues a motion starts where the previous one's target was; the
        # arm trails a moving target by its tracking lag (~0.1 s of motion here), so allow that,
        # and up to the tracking limit where it starts exactly at the last target (a hand-over).
        tolerance = START_TOLERANCE_RAD + LAG_S * float(np.abs(trajectory.velocities[0]).max())
        if (
            np.any(trajectory.velocities[0])
            and self._last_target is not None
            and float(np.abs(self._last_target - trajectory.positions[0]).max()) <= START_TOLERANCE_RAD
        ):
            tolerance = max(tolerance, self.params.tracking_error_rad)
        if start_error > tolerance:
            raise DriverError(
                self.name,
                f"trajectory starts {start_error:.3f} rad away from the arm (tolerance {tolerance:.3f} rad)",
            )
        self._stop_requested = False
        start_step = self.world.steps  # timed by physics steps (SimWorld.physics_since)
        dt = self.world.params.time_step
        steps = 0
        self.world.stepping += 1  # a gripper action beside this motion waits on its steps
        try:
            for i in range(1, len(trajectory.times)):
                self._hold(trajectory.positions[i], trajectory.velocities[i])
                while self.world.physics_since(start_step) < trajectory.times[i] - 1e-9:
                    self.world.step()
                    steps += 1
                    if steps % YIELD_EVERY_STEPS == 0:
                        await asyncio.sleep(0)
                if self._stop_requested:  # stop() already holds the arm where it was
                    return await self._result(ExecutionOutcome.STOPPED, start_step)
                q, _ = self._read()
                if np.abs(q - trajectory.positions[i]).max() > self.params.tracking_error_rad:
                    self._protective = True
                    self._hold(q)
                    log.warning(
                        "%s: protective stop, tracking error beyond %.2f rad",
                        self.name,
                        self.params.tracking_error_rad,
                    )
                    return await self._result(ExecutionOutcome.PROTECTIVE_STOP, start_step)
            if not np.any(trajectory.velocities[-1]):
                # Ends at rest: settle onto the final sample. A trajectory ending in motion hands
                # over to the next one at once, which starts from that motion.
                self._hold(trajectory.positions[-1])
                self.world.step(int(0.05 / dt))
        except asyncio.CancelledError:
            if not self._stop_requested:  # a cancel alone is a controlled stop
                await self._brake()
            raise
        finally:
            self.world.stepping -= 1
        return await self._result(ExecutionOutcome.COMPLETED, start_step)

    async def _result(self, outcome: ExecutionOutcome, start_step: int) -> ExecutionResult:
        """The motion's outcome; ``start_step``: the world's step count when it began (its
        duration is the physics time since)."""
        return ExecutionResult(outcome, await self.joint_state(), self.world.physics_since(start_step))

    async def stop(self) -> None:
        """Zero velocity at once: hold the current position (a running ``execute`` ends STOPPED)."""
        self._stop_requested = True
        self.stop_command_t = self.world.now
        q, _ = self._read()
        self._hold(q)

    async def _brake(self) -> None:
        q, v = self._read()
        brake = joint_move(
            q,
            q + v * 0.05,
            self.spec.limits,
            self.spec.arm_joints,
            self.world.params.time_step,
            1.0,
            "brake",
            v_start=v,
        )
        for i in range(1, len(brake.times)):
            self._hold(brake.positions[i], brake.velocities[i])
            self.world.step()
        q, _ = self._read()
        self._hold(q)
