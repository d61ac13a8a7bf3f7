"""Hand-eye calibration of a real camera: where its optical frame is, from the config.

Frames (docs/drivers.md):
- ``world``: the cell frame (table top z = 0, REP-103), where the layout and grasps live;
- ``robot_base``: the robot's base frame; ``arm.base_xyz/base_rpy`` place it in ``world``;
- ``camera``: the colour camera's optical frame (x right, y down, z along the optical axis);
  depth is registered to it.

A calibration tool (e.g. OpenCV's ``calibrateHandEye`` with a board on the flange, eye-to-hand)
gives ``T_base_camera``: the camera optical frame in the robot base frame. The config carries it
as ``hand_eye: {xyz, rpy}`` and the robot base's pose in the world as ``robot_base`` (which must
match the arm section's base pose; :func:`cell.config.load_config` checks it), so frames carry
``T_world_camera = T_world_base @ T_base_camera``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core.params import StrictParams
from core.transforms import T_from_xyz_rpy

FloatArray = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]


class PoseXyzRpy(StrictParams):
    """A pose as translation [m] and fixed-axis roll, pitch, yaw [rad]."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def matrix(self) -> FloatArray:
        return T_from_xyz_rpy(self.xyz, self.rpy)


class HandEyeParams(StrictParams):
    hand_eye: PoseXyzRpy = Field(
        description="T_base_camera: the camera optical frame in the robot base frame"
    )
    robot_base: PoseXyzRpy = Field(
        PoseXyzRpy(), description="T_world_base: the robot base in the cell frame (= arm.base_xyz/base_rpy)"
    )

    def T_world_camera(self) -> FloatArray:
        return self.robot_base.matrix() @ self.hand_eye.matrix()


def depth_to_metres(raw: npt.NDArray[np.uint16], scale_m: float) -> npt.NDArray[np.float32]:
    """Device depth units -> metres as float32, NaN where the device reports no reading (0)."""
    depth = raw.astype(np.float32) * np.float32(scale_m)
    depth[raw == 0] = np.nan
    return depth
