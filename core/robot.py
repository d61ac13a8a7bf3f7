"""What the motion layer needs to know about an arm a driver controls."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.joints import JointLimits

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ArmModel:
    """What the motion layer needs to know about an arm.

    Attributes:
        urdf_path: Path of the URDF the kinematics come from.
        joint_names: Actuated joints in command order.
        tool_frame: Name of the TCP frame in the URDF.
        limits: Joint limits in ``joint_names`` order.
        T_world_base: (4, 4) pose of the robot base in the cell.
        robot: Name of the robot spec the motion layer plans with (ur5, baxter, yumi).
    """

    urdf_path: str
    joint_names: tuple[str, ...]
    tool_frame: str
    limits: JointLimits
    T_world_base: FloatArray = field(default_factory=lambda: np.eye(4))
    robot: str = ""
