"""Homogeneous transforms and rotations (numpy only, so every package may use them).

Conventions: ``T_a_b`` maps coordinates in frame b to frame a; rpy are fixed-axis X-Y-Z angles
(ROS / URDF convention, R = Rz(yaw) Ry(pitch) Rx(roll)); quaternions are (x, y, z, w).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def R_from_rpy(rpy: Sequence[float]) -> FloatArray:
    """3x3 rotation from roll, pitch, yaw [rad]."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def T_from_xyz_rpy(xyz: Sequence[float], rpy: Sequence[float]) -> FloatArray:
    """4x4 transform from a translation [m] and roll, pitch, yaw [rad]."""
    T = np.eye(4)
    T[:3, :3] = R_from_rpy(rpy)
    T[:3, 3] = xyz
    return T


def quat_xyzw_from_R(R: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    m = R
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    quat = np.asarray(q, dtype=float)
    quat /= np.linalg.norm(quat)
    return quat if quat[3] >= 0 else -quat


def transform_points(T: FloatArray, points: FloatArray) -> FloatArray:
    """Apply ``T`` (4, 4) to ``points`` (..., 3)."""
    return np.asarray(points @ T[:3, :3].T + T[:3, 3])
