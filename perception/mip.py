"""Seed 000's Algorithm 1 (improved MIP): graspable features from the convex hull.

- Rectangular special case: pixels / hull area > 0.95 and pixels / (rotated) bounding-box area
  > 0.95 -> one grasp across the short edge, opening 1.3 x the short edge.
- General case: the hull, eroded by a 5x5 ones kernel, minus the object -> patches where a finger
  can go; one rectangle for every pair of patch centroids.
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np

from perception.types import GraspRect, Region

FILL_RATIO = 0.95
WIDTH_FACTOR = 1.3
KERNEL = np.ones((5, 5), np.uint8)
MIN_PATCH_PX = 6


RotatedRect = tuple[tuple[float, float], tuple[float, float], float]


def _box(region: Region) -> RotatedRect:
    """OpenCV's rotated bounding box of the region: ((cx, cy), (w, h), angle [deg])."""
    (cx, cy), (w, h), angle = cv2.minAreaRect(region.hull.astype(np.float32))  # = the contour's box
    return (float(cx), float(cy)), (float(w), float(h)), float(angle)


def is_rectangular(region: Region, box: RotatedRect | None = None) -> bool:
    """The special case test on both fill ratios."""
    hull_area = cv2.contourArea(region.hull.astype(np.float32))
    (_, _), (w, h), _ = box or _box(region)
    return bool(
        hull_area > 0
        and w * h > 0
        and region.area / hull_area > FILL_RATIO
        and region.area / (w * h) > FILL_RATIO
    )


def rectangle_grasp(region: Region, finger_width_px: float, box: RotatedRect | None = None) -> GraspRect:
    """Across the short edge of the rotated bounding box, opening 1.3 x that edge."""
    (cx, cy), (w, h), angle_deg = box or _box(region)
    # OpenCV's angle is that of the side of length w; close across the shorter side.
    angle = np.deg2rad(angle_deg) if w <= h else np.deg2rad(angle_deg) + np.pi / 2
    return GraspRect(
        (float(cx), float(cy)),
        float(angle % np.pi),
        WIDTH_FACTOR * float(min(w, h)),
        finger_width_px,
        "mip",
        region.label,
    )


def hull_patches(region: Region) -> list[tuple[float, float]]:
    """Centroids (u, v) of the hull patches where a finger fits beside the object."""
    x, y, w, h = region.bbox
    pad = 3
    hull_mask = np.zeros((h + 2 * pad, w + 2 * pad), np.uint8)
    cv2.fillConvexPoly(hull_mask, (region.hull - np.array([x - pad, y - pad])).astype(np.int32), 1)
    eroded = np.asarray(cv2.erode(hull_mask, KERNEL), dtype=bool)
    padded = cv2.copyMakeBorder(region.mask.view(np.uint8), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
    patches = (eroded & (padded == 0)).view(np.uint8)
    # Labels alone, then areas and centroids from the patch pixels: OpenCV's statistics cost
    # several times the labelling on these small images.
    count, labels = cv2.connectedComponents(patches, connectivity=8)
    if count == 1:
        return []
    uv = cv2.findNonZero(patches).reshape(-1, 2)  # (N, 2) [px]; NumPy's nonzero is slower here
    us, vs = uv[:, 0], uv[:, 1]
    owner = labels[vs, us]
    area = np.bincount(owner, minlength=count)
    sum_u = np.bincount(owner, weights=us, minlength=count)
    sum_v = np.bincount(owner, weights=vs, minlength=count)
    return [
        (float(sum_u[i] / area[i]) + x - pad, float(sum_v[i] / area[i]) + y - pad)
        for i in range(1, count)
        if area[i] >= MIN_PATCH_PX
    ]


def mip_grasps(region: Region, finger_width_px: float) -> tuple[list[GraspRect], bool]:
    """Algorithm 1 for one region: its grasps, and whether the rectangular special case gave them."""
    box = _box(region)
    if is_rectangular(region, box):
        return [rectangle_grasp(region, finger_width_px, box)], True
    out = []
    for (ua, va), (ub, vb) in itertools.combinations(hull_patches(region), 2):
        dist = math.hypot(ub - ua, vb - va)
        if dist < 1.0:
            continue
        angle = math.atan2(vb - va, ub - ua) % math.pi
        centre = ((ua + ub) / 2.0, (va + vb) / 2.0)
        out.append(GraspRect(centre, angle, dist, finger_width_px, "mip", region.label))
    return out, False
