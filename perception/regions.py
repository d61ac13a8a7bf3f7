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


def _mask_angle(mask: npt.NDArray[np.uint8]) -> float:
    """Major-axis angle [rad] of a binary mask from its central second moments."""
    m = cv2.moments(mask, binaryImage=True)
    return float((0.5 * np.arctan2(2 * m["mu11"], m["mu20"] - m["mu02"])) % np.pi)


def _quantile(values: npt.NDArray[np.float32], q: float) -> float:
    """The q-th percentile by selection (no full sort), nearest rank."""
    k = min(len(values) - 1, max(0, round(q / 100.0 * (len(values) - 1))))
    return float(np.partition(values, k)[k])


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
        min_area: Blobs with fewer pixels are dropped (and left out of the label image).
    """
    labels: npt.NDArray[np.int32] = np.zeros(mask.shape, dtype=np.int32)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return [], labels
    # Labelling only the foreground's bounding box is several times faster than the whole frame.
    y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    count, window, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
        mask[y0:y1, x0:x1].astype(np.uint8), 8, cv2.CV_32S, cv2.CCL_GRANA
    )
    window = np.asarray(window, dtype=np.int32)
    regions: list[Region] = []
    for label in range(1, count):
        wx, wy, w, h, area = (int(v) for v in stats[label])
        if area < min_area:
            continue
        crop = window[wy : wy + h, wx : wx + w] == label
        x, y = wx + x0, wy + y0
        region_height = height[y : y + h, x : x + w][crop]
        region_depth = depth[y : y + h, x : x + w][crop]
        finite_h = region_height[np.isfinite(region_height)]
        finite_d = region_depth[np.isfinite(region_depth)]
        if finite_h.size == 0 or finite_d.size == 0:
            continue
        crop_u8 = crop.astype(np.uint8)
        contours, _ = cv2.findContours(crop_u8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        contour = max(contours, key=len).reshape(-1, 2) + np.array([x, y])
        hull = cv2.convexHull(contour.astype(np.int32)).reshape(-1, 2)
        labels[y : y + h, x : x + w][crop] = label
        regions.append(
            Region(
                label=label,
                bbox=(x, y, w, h),
                mask=crop,
                contour=contour.astype(np.int32),
                hull=hull.astype(np.int32),
                area=area,
                centroid=(float(centroids[label][0]) + x0, float(centroids[label][1]) + y0),
                angle=_mask_angle(crop_u8),
                height=_quantile(finite_h, HEIGHT_PERCENTILE),
                top_depth=_quantile(finite_d, 100.0 - HEIGHT_PERCENTILE),
            )
        )
    return regions, labels
