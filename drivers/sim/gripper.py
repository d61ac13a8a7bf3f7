"""Simulated parallel gripper: the two prismatic fingers of the sim arm's body.

``close`` drives both fingers inward with the commanded force until they stall; the gripper reads
``holding`` from its own width, as a real one does (fingers stopped before meeting).
"""

from __future__ import annotations

import asyncio
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from core import GripResult
from core.errors import DriverError
from core.gripper import HOLD_MARGIN_M
from core.params import StrictParams
from drivers.base import Gripper
from drivers.registry import DriverContext
from drivers.sim.bullet import p
from drivers.sim.world import SimWorld, sim_world_of
from motion.urdf import FINGER_JOINTS, FINGER_LINKS

STALL_SPEED = 0.002  # [m/s] fingers slower than this have stopped
MIN_HOLD_WIDTH = HOLD_MARGIN_M  # [m] closer than this to closed the fingers met: nothing between them


class SimGripperParams(StrictParams):
    force_n: float = Field(40.0, gt=0.0, description="default grip force [N]")
    timeout_s: float = Field(2.0, gt=0.0)
    finger_friction: float = Field(1.2, gt=0.0)


def finger_joints(body: int, client: int, friction: float) -> list[int]:
    """The finger joints of a body carrying the composed gripper, its finger pads given
    ``friction`` (anchored, so a held object does not creep)."""
    info = [
        p.getJointInfo(body, j, physicsClientId=client)
        for j in range(p.getNumJoints(body, physicsClientId=client))
    ]
    joints = {i[1].decode(): i[0] for i in info}
    links = {i[12].decode(): i[0] for i in info}
    for link in FINGER_LINKS:
        p.changeDynamics(
            body,
            links[link],
            lateralFriction=friction,
            spinningFriction=0.01,
            frictionAnchor=True,
            physicsClientId=client,
        )
    return [joints[n] for n in FINGER_JOINTS]


class SimGripper(Gripper):
    Params: ClassVar[type[StrictParams]] = SimGripperParams

    def __init__(self, name: str, params: SimGripperParams, world: SimWorld) -> None:
        super().__init__(name)
        self.params = params
        self.world = world
        self._fingers: list[int] = []
        self.stroke = 0.0
        self.closed_width = 0.0
        self.speed = 0.1
        self._force = params.force_n

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> SimGripper:
        return cls(name, params, sim_world_of(context, "gripper", name))

    async def _connect(self) -> None:
        if getattr(self.world, "robot_body", -1) < 0:
            raise DriverError(self.name, "the sim arm must be set up before its gripper")
        self._attach()
        self.world.on_reset(self._attach)

    async def _disconnect(self) -> None:
        self._fingers = []

    def _attach(self) -> None:
        c, body = self.world.client, self.world.robot_body
        self._fingers = finger_joints(body, c, self.params.finger_friction)
        info = p.getJointInfo(body, self._fingers[0], physicsClientId=c)
        self.stroke = 2 * float(info[9])
        # Fingers mounted apart leave this opening when fully closed (joint origins' x offset).
        left = p.getJointInfo(body, self._fingers[0], physicsClientId=c)[14]
        right = p.getJointInfo(body, self._fingers[1], physicsClientId=c)[14]
        self.closed_width = abs(right[0] - left[0])
        self.speed = float(info[11]) or 0.1
        for j in self._fingers:
            p.resetJointState(body, j, self.stroke / 2, 0.0, physicsClientId=c)
        self._drive(self.stroke / 2, self._force)

    def _drive(self, per_finger: float, force: float) -> None:
        for j in self._fingers:
            p.setJointMotorControl2(
                self.world.robot_body,
                j,
                p.POSITION_CONTROL,
                targetPosition=per_finger,
                force=force,
                maxVelocity=self.speed,
                positionGain=0.2,
                physicsClientId=self.world.client,
            )

    def _state(self) -> tuple[float, float]:
        states = p.getJointStates(self.world.robot_body, self._fingers, physicsClientId=self.world.client)
        width = self.closed_width + float(sum(s[0] for s in states))
        if width > self.closed_width + MIN_HOLD_WIDTH:
            # On an object: how fast the width changes (both fingers drifting one way, sliding
            # with the object, change no width: a real gripper's jaws read still).
            return width, abs(float(sum(s[1] for s in states)))
        return width, float(max(abs(s[1]) for s in states))

    async def width(self) -> float:
        self._require_ready("width")
        return self._state()[0]

    async def _move(self, per_finger: float, force: float) -> float:
        """Drive the fingers and wait until they stall (reached, or stopped on something).

        Physics is stepped here unless an arm motion is stepping it already (the gripper acting
        beside the arm's move): then the fingers move with the arm's steps and this only watches.
        """
        self._drive(per_finger, force)
        await asyncio.sleep(0)  # an arm motion started beside this one begins stepping now
        if not self.world.stepping:
            self.world.step(4)
        start_step = self.world.steps  # timed by physics steps (SimWorld.physics_since)
        while self.world.physics_since(start_step) < self.params.timeout_s:
            if not self.world.stepping:
                self.world.step(4)
            await asyncio.sleep(0)  # the arm's motion beside, or commands (an e-stop), run now
            _, speed = self._state()
            if speed < STALL_SPEED and self.world.physics_since(start_step) > 0.1:
                break
        return self._state()[0]

    async def open(self, width: float) -> None:
        self._require_ready("open")
        travel = float(np.clip(width - self.closed_width, 0.0, self.stroke))
        await self._move(travel / 2, self._force)

    async def close(self, force: float) -> GripResult:
        self._require_ready("close")
        self._force = float(force)
        width = await self._move(0.0, self._force)
        return GripResult(width, width > self.closed_width + MIN_HOLD_WIDTH, self._force)
