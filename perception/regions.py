"""Connected foreground regions with the shape facts the grasp generators need."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from perception.types import Region

HEIGHT_PERCENTILE = 90.0  # robust top of a region: ignores noise spikes and edge pixels


def principal_angle(points_uv: npt.NDArray[np.float64]) -> float:
    """Angle of the major axis of a point set (N, 2) [rad], in [0, pi)."""
    centred = points_uv - points_uv.mean(axis=0)
    cov = centred.T @ centred / max(len(points_uv) - 1, 1)
    # Closed form for a 2x2 symmetric matrix: angle of the largest eigenvector.
    angle = 0.5 * np.arctan2(2 * cov[0, 1], cov[0, 0] - cov[1, 1])
    return float(angle % np.pi)


def find_regions(
    mask: npt.NDArray[np.bool_],
    height: npt.NDArray[np.float32],
    depth: npt.NDArray[np.float32],
    min_area: int,
) -> tuple[list[Region], npt.NDArray[np.int32]]:
    """Label ``mask`` (H, W) into regions; returns them and the (H, W) label image (0 = none).

    Args:
        mask: Foreground.
        height: Height above the background [m] (NaN where unknown).
        depth: Camera depth [m] (NaN where invalid).
        min_area: Blobs with fewer pixels are dropped (and cleared from the label image).
    """
    count, raw_labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8), connectivity=8
    )
    labels: npt.NDArray[np.int32] = np.asarray(raw_labels, dtype=np.int32)
    regions: list[Region] = []
    for label in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[label])
        if area < min_area:
            labels[y : y + h, x : x + w][labels[y : y + h, x : x + w] == label] = 0
            continue
        crop = labels[y : y + h, x : x + w] == label
        contours, _ = cv2.findContours(crop.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        contour = max(contours, key=len).reshape(-1, 2) + np.array([x, y])
        hull = cv2.convexHull(contour.astype(np.int32)).reshape(-1, 2)
        vs, us = np.nonzero(crop)
        pts = np.column_stack([us + x, vs + y]).astype(np.float64)
        region_height = height[y : y + h, x : x + w][crop]
        region_depth = depth[y : y + h, x : x + w][crop]
        finite_h = region_height[np.isfinite(region_height)]
        finite_d = region_depth[np.isfinite(region_depth)]
        if finite_h.size == 0 or finite_d.size == 0:
            continue
        regions.append(
            Region(
                label=label,
                bbox=(x, y, w, h),
                mask=crop,
                contour=contour.astype(np.int32),
                hull=hull.astype(np.int32),
                area=area,
                centroid=(float(centroids[label][0]), float(centroids[label][1])),
                angle=principal_angle(pts),
                height=float(np.percentile(finite_h, HEIGHT_PERCENTILE)),
                top_depth=float(np.percentile(finite_d, 100.0 - HEIGHT_PERCENTILE)),
            )
        )
    return regions, labels
