"""Synthetic depth frames with known answers: a flat bin floor and raised shapes."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from core import CameraIntrinsics, RGBDFrame
from core.gripper import HandModel
from core.transforms import T_from_xyz_rpy
from motion.robots import robot_spec
from perception.gripper import GraspParams, GripperGeometry
from perception.hand_fit import HandFit

K = CameraIntrinsics(640, 480, 589.3, 589.3, 319.5, 239.5)
FLOOR = 0.80
T_DOWN = T_from_xyz_rpy((0.45, -0.25, FLOOR), (np.pi, 0.0, -np.pi / 2))


def frame(depth: npt.NDArray[np.float32], seq: int = 0) -> RGBDFrame:
    rgb = np.full((480, 640, 3), 128, np.uint8)
    return RGBDFrame(rgb, depth.astype(np.float32), K, T_DOWN, 0.0, seq)


def floor() -> npt.NDArray[np.float32]:
    return np.full((480, 640), FLOOR, np.float32)


def with_shape(
    depth: npt.NDArray[np.float32], mask: npt.NDArray[np.bool_], height: float
) -> npt.NDArray[np.float32]:
    out = depth.copy()
    out[mask] = FLOOR - height
    return out


def rect_mask(
    centre: tuple[float, float], size: tuple[float, float], angle_deg: float
) -> npt.NDArray[np.bool_]:
    m = np.zeros((480, 640), np.uint8)
    box = cv2.boxPoints((centre, size, angle_deg)).astype(np.int32)
    cv2.fillConvexPoly(m, box, 1)
    return m.astype(bool)


def disk_mask(centre: tuple[int, int], radius: int) -> npt.NDArray[np.bool_]:
    m = np.zeros((480, 640), np.uint8)
    cv2.circle(m, centre, radius, 1, -1)
    return m.astype(bool)


# The UR5's gripper (Robotiq 2F-85-like), with the default margins; no bin walls unless a test adds them.
HAND = HandModel(robot_spec("ur5").gripper)
GRIPPER = GripperGeometry.of(HAND, GraspParams())
FIT = HandFit(HAND, GraspParams(), None)  # the hand bounded by depth alone (no bin walls)
