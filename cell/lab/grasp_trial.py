"""Grasp trials with a free-floating copy of the cell's gripper (VGN and GIGA do the same).

The hand has the robot's palm and finger geometry, stroke, grip force and finger friction; a
fixed constraint carries it down to the grasp, the fingers close under force control, and it
lifts. The trial succeeds when an object rose with it and touches both fingers. The scene's
physics state is saved before and restored after, so every candidate of a scene starts from the
same settled pile. Ground truth is the label here, never a decision of the controller.
"""

from __future__ import annotations

import numpy as np

from core.gripper import GripperSpec
from core.transforms import R_from_rpy, quat_xyzw_from_R
from drivers.sim.bullet import p
from drivers.sim.gripper import finger_joints
from drivers.sim.world import SimWorld
from motion.urdf import compose_hand_urdf
from perception.types import GraspPose

ABOVE_M = 0.12  # start this far above the grasp [m]
LIFT_M = 0.15
HELD_RISE_M = 0.08  # an object that rose this much with the hand is held


class HandTrials:
    def __init__(self, world: SimWorld, gripper: GripperSpec, force_n: float, friction: float = 1.2) -> None:
        self.world = world
        self.gripper = gripper
        self.force_n = min(force_n, gripper.max_force_n)
        self.friction = friction
        self.urdf = str(compose_hand_urdf(gripper))

    def _steps(self, seconds: float) -> int:
        return max(1, round(seconds / self.world.params.time_step))

    def run(self, grasp: GraspPose) -> bool:
        """Try ``grasp`` (TCP at closing, yaw about world z); True when it lifted an object."""
        c = self.world.client
        g = self.gripper
        state = p.saveState(physicsClientId=c)
        R = R_from_rpy((np.pi, 0.0, grasp.yaw))  # palm z (approach) pointing down
        quat = quat_xyzw_from_R(R).tolist()
        base = np.asarray(grasp.position) - R @ np.array([0.0, 0.0, g.tcp_offset_m])
        start = base + np.array([0.0, 0.0, ABOVE_M])
        hand = p.loadURDF(self.urdf, start.tolist(), quat, physicsClientId=c)
        try:
            return self._trial(hand, start, base, quat)
        finally:
            p.removeBody(hand, physicsClientId=c)
            p.restoreState(state, physicsClientId=c)
            p.removeState(state, physicsClientId=c)

    def _trial(self, hand: int, start: np.ndarray, base: np.ndarray, quat: list[float]) -> bool:
        c, g = self.world.client, self.gripper
        fingers = finger_joints(hand, c, self.friction)
        for j in fingers:
            p.resetJointState(hand, j, g.stroke_m / 2, physicsClientId=c)
            p.setJointMotorControl2(
                hand,
                j,
                p.POSITION_CONTROL,
                targetPosition=g.stroke_m / 2,
                force=self.force_n,
                physicsClientId=c,
            )
        cid = p.createConstraint(
            hand,
            -1,
            -1,
            -1,
            p.JOINT_FIXED,
            [0, 0, 0],
            [0, 0, 0],
            start.tolist(),
            childFrameOrientation=quat,
            physicsClientId=c,
        )
        heights = {
            o.body_id: p.getBasePositionAndOrientation(o.body_id, physicsClientId=c)[0][2]
            for o in self.world.scene_objects
        }

        def carry(a: np.ndarray, b: np.ndarray, seconds: float) -> None:
            n = self._steps(seconds)
            for k in range(1, n + 1):
                pos = a + (b - a) * (k / n)
                p.changeConstraint(cid, pos.tolist(), quat, maxForce=400, physicsClientId=c)
                self.world.step()

        carry(start, base, 0.4)
        for j in fingers:
            p.setJointMotorControl2(
                hand,
                j,
                p.POSITION_CONTROL,
                targetPosition=0.0,
                force=self.force_n,
                maxVelocity=g.speed_m_s,
                positionGain=0.2,
                physicsClientId=c,
            )
        self.world.step(self._steps(0.5))
        carry(base, base + np.array([0.0, 0.0, LIFT_M]), 0.6)
        self.world.step(self._steps(0.3))
        for body, z0 in heights.items():
            z = p.getBasePositionAndOrientation(body, physicsClientId=c)[0][2]
            # In PyBullet a link's index is its parent joint's: the finger joints name the pads.
            touching = all(p.getContactPoints(hand, body, linkIndexA=j, physicsClientId=c) for j in fingers)
            if z - z0 > HELD_RISE_M and touching:
                return True
        return False
