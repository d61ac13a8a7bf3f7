"""Pinocchio model of one arm: the composed URDF reduced to the arm's joints, FK and Jacobians.

Joint vectors are always in the spec's ``arm_joints`` order; the reduced model's own order is
mapped once here. Poses are in the cell's world frame: the URDF root sits at ``T_world_base``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from core import JointLimits
from motion.robots import RobotSpec
from motion.urdf import FINGER_JOINTS, TCP_FRAME, compose_urdf

FloatArray = npt.NDArray[np.float64]


class ArmKinematics:
    """Forward kinematics and Jacobians of the TCP for the arm joints of ``spec``."""

    def __init__(
        self, spec: RobotSpec, T_world_base: FloatArray | None = None, fingers_open: bool = True
    ) -> None:
        self.spec = spec
        self.urdf = compose_urdf(spec)
        self.T_world_base = np.eye(4) if T_world_base is None else np.asarray(T_world_base, dtype=float)
        self.T_base_world = np.linalg.inv(self.T_world_base)
        full = pin.buildModelFromUrdf(str(self.urdf))
        self.full_model = full
        # Fingers locked open: the collision model then covers the widest the hand gets.
        q_lock = pin.neutral(full)
        if fingers_open:
            for name in FINGER_JOINTS:
                q_lock[full.joints[full.getJointId(name)].idx_q] = spec.gripper.stroke_m / 2
        locked = [full.getJointId(n) for n in full.names[1:] if n not in spec.arm_joints]
        self.fingers_open = fingers_open
        self.q_lock = q_lock
        self.locked_joints = locked
        self.model = pin.buildReducedModel(full, locked, q_lock)
        self.data = self.model.createData()
        self.tcp = self.model.getFrameId(TCP_FRAME)
        self._order = np.array([self.model.joints[self.model.getJointId(n)].idx_q for n in spec.arm_joints])
        self._order_v = np.array([self.model.joints[self.model.getJointId(n)].idx_v for n in spec.arm_joints])
        self._identity_order = bool(
            (self._order == np.arange(self.model.nq)).all()
            and (self._order_v == np.arange(self.model.nv)).all()
        )
        self.limits: JointLimits = spec.limits
        self.n = len(spec.arm_joints)

    def to_model(self, q: FloatArray) -> FloatArray:
        """Spec-ordered joints -> the reduced model's configuration vector (``q`` itself, as a float
        array, where the two orders agree: callers only read it)."""
        if self._identity_order:
            return np.asarray(q, dtype=float)
        out = np.zeros(self.model.nq)
        out[self._order] = q
        return out

    def from_model(self, q_model: FloatArray) -> FloatArray:
        return np.asarray(q_model[self._order], dtype=float)

    def fk(self, q: FloatArray) -> FloatArray:
        """(4, 4) world pose of the TCP at joints ``q`` [rad]."""
        pin.framesForwardKinematics(self.model, self.data, self.to_model(q))
        return self.T_world_base @ self.data.oMf[self.tcp].homogeneous

    def joint_positions(self, q: FloatArray) -> FloatArray:
        """(n_joints + 1, 3) world positions of every joint origin and the TCP at ``q`` [m]."""
        pin.framesForwardKinematics(self.model, self.data, self.to_model(q))
        points = [self.data.oMi[j].translation for j in range(1, self.model.njoints)]
        points.append(self.data.oMf[self.tcp].translation)
        base = np.asarray(points, dtype=float)
        return base @ self.T_world_base[:3, :3].T + self.T_world_base[:3, 3]

    def pose_and_jacobian(self, q: FloatArray) -> tuple[pin.SE3, FloatArray]:
        """Base-frame TCP pose (a Pinocchio SE3, for the IK's error) and its (6, n) Jacobian in the
        TCP's own frame, columns in spec order, from one forward pass at joints ``q`` [rad]."""
        pin.computeJointJacobians(self.model, self.data, self.to_model(q))
        pose = pin.updateFramePlacement(self.model, self.data, self.tcp)
        J = pin.getFrameJacobian(self.model, self.data, self.tcp, pin.LOCAL)
        return pose, J if self._identity_order else np.asarray(J[:, self._order_v], dtype=float)

    def clip(self, q: FloatArray) -> FloatArray:
        """``q`` [rad] within the joint limits (``np.clip``'s result, at a fraction of its overhead)."""
        return np.minimum(np.maximum(q, self.limits.lower), self.limits.upper)
