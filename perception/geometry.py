"""Pixel <-> camera-ray geometry with the full pinhole + Brown-Conrady model.

The thesis (seed 001) assumed a parallel projection and misplaced fingers near the image border;
pickcell deprojects every pixel through the intrinsics and undoes lens distortion.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from drivers.base import CameraIntrinsics

FloatArray = npt.NDArray[np.float64]
UNDISTORT_ITERATIONS = 8


def distort_normalized(xy: FloatArray, K: CameraIntrinsics) -> FloatArray:
    """Apply lens distortion to normalised image coordinates (..., 2)."""
    k1, k2, p1, p2, k3 = K.distortion
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def undistort_normalized(xy_d: FloatArray, K: CameraIntrinsics) -> FloatArray:
    """Invert :func:`distort_normalized` by fixed-point iteration (..., 2).

    Converges to well under a micro-pixel for the mild distortion of RGB-D cameras.
    """
    if not K.is_distorted:
        return xy_d.copy()
    xy = xy_d.copy()
    for _ in range(UNDISTORT_ITERATIONS):
        xy = xy + (xy_d - distort_normalized(xy, K))
    return xy


def project(points_camera: FloatArray, K: CameraIntrinsics) -> FloatArray:
    """Camera-frame points (..., 3) [m] to pixel coordinates (..., 2) [px]."""
    pts = np.asarray(points_camera, dtype=float)
    xy = pts[..., :2] / pts[..., 2:3]
    xy_d = distort_normalized(xy, K) if K.is_distorted else xy
    return np.stack([K.fx * xy_d[..., 0] + K.cx, K.fy * xy_d[..., 1] + K.cy], axis=-1)


def deproject(uv: FloatArray, depth: FloatArray | float, K: CameraIntrinsics) -> FloatArray:
    """Pixel coordinates (..., 2) [px] and z-depth (...) [m] to camera-frame points (..., 3) [m]."""
    uv = np.asarray(uv, dtype=float)
    xy_d = np.stack([(uv[..., 0] - K.cx) / K.fx, (uv[..., 1] - K.cy) / K.fy], axis=-1)
    xy = undistort_normalized(xy_d, K)
    z = np.asarray(depth, dtype=float)
    return np.concatenate([xy * z[..., None], np.broadcast_to(z, xy.shape[:-1])[..., None]], axis=-1)
