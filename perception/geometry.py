"""Pixel <-> camera-ray geometry with the full pinhole + Brown-Conrady model.

The thesis (seed 001) assumed a parallel projection and misplaced fingers near the image border;
pickcell deprojects every pixel through the intrinsics and undoes lens distortion.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core import CameraIntrinsics
from core.transforms import transform_points
from perception.types import GraspPose, GraspRect, Region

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


def project_uv(points_camera: FloatArray, K: CameraIntrinsics) -> tuple[FloatArray, FloatArray]:
    """:func:`project` as separate u and v arrays (...) [px]: the same arithmetic without
    stacking them (the hand check projects a few thousand points per call, several calls a frame)."""
    if K.is_distorted:
        uv = project(points_camera, K)
        return uv[..., 0], uv[..., 1]
    z = points_camera[..., 2]
    return K.fx * (points_camera[..., 0] / z) + K.cx, K.fy * (points_camera[..., 1] / z) + K.cy


def deproject(uv: FloatArray, depth: FloatArray | float, K: CameraIntrinsics) -> FloatArray:
    """Pixel coordinates (..., 2) [px] and z-depth (...) [m] to camera-frame points (..., 3) [m]."""
    uv = np.asarray(uv, dtype=float)
    xy_d = np.stack([(uv[..., 0] - K.cx) / K.fx, (uv[..., 1] - K.cy) / K.fy], axis=-1)
    xy = undistort_normalized(xy_d, K)
    z = np.asarray(depth, dtype=float)
    return np.concatenate([xy * z[..., None], np.broadcast_to(z, xy.shape[:-1])[..., None]], axis=-1)


def rect_world(
    rects: list[GraspRect], top_depth: FloatArray, T_world_camera: FloatArray, K: CameraIntrinsics
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Where image grasps lie in the world, deprojected with perspective and distortion.

    The centre and both finger faces of each rect are deprojected at its object's top depth
    ``top_depth`` (N,) [m] and moved to the world. Yaw comes from the two finger points in the
    world, so a tilted camera or lens distortion does not skew it, folded into (-pi/2, pi/2] by
    the gripper's symmetry.

    Returns:
        The centres at the top (N, 3) [m], yaws (N,) [rad] and openings (N,) [m].
    """
    if not rects:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    centres = np.array([r.center for r in rects])  # (N, 2)
    angles = np.array([r.angle for r in rects])
    half_opening = np.array([r.opening / 2 for r in rects])
    half = np.column_stack([np.cos(angles), np.sin(angles)]) * half_opening[:, None]
    uv = np.stack([centres, centres - half, centres + half], axis=1)  # (N, 3, 2)
    z = np.repeat(np.asarray(top_depth, dtype=float)[:, None], 3, axis=1)
    pts = transform_points(T_world_camera, deproject(uv, z, K))  # (N, 3, 3)
    closing = pts[:, 2] - pts[:, 1]
    yaw = np.arctan2(closing[:, 1], closing[:, 0])
    yaw = np.where(yaw <= -np.pi / 2, yaw + np.pi, np.where(yaw > np.pi / 2, yaw - np.pi, yaw))
    return pts[:, 0], yaw, np.linalg.norm(closing[:, :2], axis=1)


def grasp_poses(
    rects: list[GraspRect],
    top_depth: FloatArray,
    approach_depth: FloatArray,
    object_height: FloatArray,
    T_world_camera: FloatArray,
    K: CameraIntrinsics,
) -> list[GraspPose]:
    """Vertical world grasps from image grasps (:func:`rect_world`): the TCP goes
    ``approach_depth`` (N,) [m] below each centre along world -z. Scores are the rects' own."""
    top, yaw, opening = rect_world(rects, top_depth, T_world_camera, K)
    position = top - np.outer(approach_depth, [0.0, 0.0, 1.0])
    return [
        GraspPose(p, w, o, a, h, r.score, r)
        for p, w, o, a, h, r in zip(
            position,
            yaw.tolist(),
            opening.tolist(),
            np.asarray(approach_depth, dtype=float).tolist(),
            np.asarray(object_height, dtype=float).tolist(),
            rects,
            strict=True,
        )
    ]


def box_footprint_mask(
    corners_world: FloatArray, T_world_camera: FloatArray, K: CameraIntrinsics
) -> npt.NDArray[np.bool_]:
    """(H, W) mask of the image area covered by world points (N, 3) (their projected hull).

    Used to limit detection to the pick bin: the bin's inner corners at its floor and rim.
    """
    import cv2  # local: geometry is otherwise numpy-only

    T_camera_world = np.linalg.inv(T_world_camera)
    pts = corners_world @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    uv = project(pts[pts[:, 2] > 0], K)
    mask = np.zeros((K.height, K.width), np.uint8)
    if len(uv) >= 3:
        hull = cv2.convexHull(np.round(uv).astype(np.int32))
        cv2.fillConvexPoly(mask, hull, 1)
    return mask.astype(bool)


def region_place(region: Region, T_world_camera: FloatArray, K: CameraIntrinsics) -> FloatArray:
    """(3,) where ``region``'s object is, world [m]: its centroid deprojected at its top's depth."""
    uv = np.array(region.centroid, dtype=float)
    return np.asarray(transform_points(T_world_camera, deproject(uv, region.top_depth, K)))
