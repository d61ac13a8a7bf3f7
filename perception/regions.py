"""Connected foreground regions with the shape facts the grasp generators need."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from perception.segmentation import Box, foreground_box, regrow
from perception.types import Region

HEIGHT_PERCENTILE = 90.0  # robust top of a region: ignores noise spikes and edge pixels
MIN_HOLE_PX = 12.0  # smaller holes (single dropped depth pixels) are left open: filling costs time


def _moments_angle(m: dict[str, float]) -> float:
    """Major-axis angle [rad] of a binary mask from its central second moments."""
    return float((0.5 * np.arctan2(2 * m["mu11"], m["mu20"] - m["mu02"])) % np.pi)


def _quantile(values: npt.NDArray[np.float32], q: float) -> float:
    """The q-th percentile by selection (no full sort), nearest rank."""
    k = min(len(values) - 1, max(0, round(q / 100.0 * (len(values) - 1))))
    return float(np.partition(values, k)[k])


def _keep_large(
    seed_labels: npt.NDArray[np.int32], count: int, min_area: int
) -> tuple[list[int], npt.NDArray[Any]]:
    """The labels with at least ``min_area`` pixels, and the label image with every other label
    set to 0: in bytes when there are at most 256 labels (the usual frame; areas from a
    histogram, the rest through a lookup table), else in int32."""
    if count <= 256:
        small = seed_labels.astype(np.uint8)
        areas = cv2.calcHist([small], [0], None, [256], [0, 256]).ravel()
        kept = [label for label in range(1, count) if areas[label] >= min_area]
        table = np.zeros(256, np.uint8)
        table[kept] = kept
        return kept, np.asarray(cv2.LUT(small, table))
    wide_areas = np.bincount(seed_labels.ravel(), minlength=count)
    kept = [label for label in range(1, count) if wide_areas[label] >= min_area]
    wide = np.zeros(count, np.int32)
    wide[kept] = kept
    return kept, wide[seed_labels]


def find_regions(
    mask: npt.NDArray[np.bool_],
    height: npt.NDArray[np.float32],
    depth: npt.NDArray[np.float32],
    min_area: int,
    cut: npt.NDArray[np.bool_] | None = None,
    regrow_px: int = 0,
    box: Box | None = None,
) -> tuple[list[Region], npt.NDArray[np.int32]]:
    """Label ``mask`` (H, W) into regions; returns them and the (H, W) label image (0 = none).

    Args:
        mask: Foreground.
        height: Height above the background [m] (NaN where unknown).
        depth: Camera depth [m] (NaN where invalid).
        min_area: Blobs with fewer pixels are dropped (and left out of the label image).
        cut: Foreground pixels on edges between objects (:func:`perception.segmentation.edge_cut`);
            the mask is labelled without them, then they are grown back ``regrow_px`` into
            the labels around them.
        box: ``mask``'s bounding box (:func:`perception.segmentation.foreground_box`), where
            the caller has it.

    Pixels a region encloses belong to it (an upright mug's rim encloses its interior and its
    steep walls, which give no depth) when a hole covers at least ``MIN_HOLE_PX``; heights come
    from the region's own foreground pixels only.
    """
    labels: npt.NDArray[np.int32] = np.zeros(mask.shape, dtype=np.int32)
    box = box or foreground_box(mask)
    if box is None:
        return [], labels
    # Labelling only the foreground's bounding box is several times faster than the whole frame.
    x0, y0, x1, y1 = box[0], box[1], box[0] + box[2], box[1] + box[3]
    fg = mask[y0:y1, x0:x1]
    seeds = fg if cut is None else fg & ~cut[y0:y1, x0:x1]
    # Labels without OpenCV's statistics (those cost six times the labelling itself): areas
    # from a histogram, each kept region's box from its own pixels below.
    count, found = cv2.connectedComponents(seeds.view(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    kept, window = _keep_large(np.asarray(found, dtype=np.int32), count, min_area)
    if cut is not None and regrow_px:
        window = regrow(window, fg, regrow_px)
    regions: list[Region] = []
    for label in kept:
        wx, wy, w, h = cv2.boundingRect((window == label).view(np.uint8))
        crop = window[wy : wy + h, wx : wx + w] == label
        x, y = wx + x0, wy + y0
        region_height = height[y : y + h, x : x + w][crop]
        region_depth = depth[y : y + h, x : x + w][crop]
        finite_h = region_height[np.isfinite(region_height)]
        finite_d = region_depth[np.isfinite(region_depth)]
        if finite_h.size == 0 or finite_d.size == 0:
            continue
        crop_u8 = crop.view(np.uint8)
        # Two levels: outer contours and the holes inside them (hierarchy[..., 3] >= 0: a parent).
        found, hierarchy = cv2.findContours(crop_u8, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        parents = hierarchy[0][:, 3].tolist()  # a few contours: plain Python beats array calls
        contours = [c for c, parent in zip(found, parents, strict=True) if parent < 0]
        if any(p >= 0 and cv2.contourArea(c) >= MIN_HOLE_PX for c, p in zip(found, parents, strict=True)):
            filled = np.zeros_like(crop_u8)
            cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
            unclaimed = window[wy : wy + h, wx : wx + w] == 0  # no other region's
            crop = crop | (filled.view(bool) & unclaimed)
            crop_u8 = crop.view(np.uint8)
        outline = max(contours, key=len)  # (N, 1, 2) int32, crop coordinates
        corner = np.array([x, y], np.int32)
        contour = outline.reshape(-1, 2) + corner
        hull = cv2.convexHull(outline).reshape(-1, 2) + corner
        labels[y : y + h, x : x + w][crop] = label
        moments = cv2.moments(crop_u8, binaryImage=True)
        area = int(moments["m00"])
        regions.append(
            Region(
                label=label,
                bbox=(x, y, w, h),
                mask=crop,
                contour=contour,
                hull=hull,
                area=area,
                centroid=(x + moments["m10"] / area, y + moments["m01"] / area),
                angle=_moments_angle(moments),
                height=_quantile(finite_h, HEIGHT_PERCENTILE),
                top_depth=_quantile(finite_d, 100.0 - HEIGHT_PERCENTILE),
            )
        )
    return regions, labels
