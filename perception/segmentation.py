"""Foreground to labelled objects: touching objects part where depth or colour steps between them.

Connected components of the foreground alone read touching objects as one region (the thesis's
weak spot in clutter). Here the foreground is first cut along edges — a depth step larger than
``depth_step_m`` within 3x3 px, or a colour step larger than ``colour_step`` in any channel —
then labelled, and the cut pixels are grown back into the neighbouring labels, so every region
keeps its full silhouette (contours, trimming and finger checks need the true outline). Pieces
smaller than ``min_region_px`` are not seeds; they are grown over by their neighbours.

Curved surfaces are steep at their rims, so a depth step alone would also shave a sphere's rim;
the regrowth gives that rim back. A textured object can be over-cut by colour: raise
``colour_step`` or set it to 0 for such objects.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import Field

from core.params import StrictParams

Mask = npt.NDArray[np.bool_]
KERNEL_3X3 = np.ones((3, 3), np.uint8)


class SegmentationParams(StrictParams):
    depth_step_m: float = Field(
        0.0, ge=0.0, description="depth range within 3x3 px that separates objects [m]; 0 off"
    )
    chroma_step: float = Field(
        0.12, ge=0.0, le=1.0, description="chromaticity range in 3x3 px that separates objects; 0 off"
    )
    regrow_px: int = Field(4, ge=0, le=20, description="how far cut pixels are grown back [px]")


def _range_3x3(image: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """max - min over each pixel's 3x3 neighbourhood (per channel for colour)."""
    return np.asarray(cv2.subtract(cv2.dilate(image, KERNEL_3X3), cv2.erode(image, KERNEL_3X3)))


CHROMA_SCALE = 255.0  # chromaticity is kept as uint8 in 1/255 steps (the edge threshold is ~30 of them)


def chromaticity(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """255 (r, g, b) / (r + g + b + 30): colour without brightness, so shading on one surface
    barely moves it; the constant damps dark pixels, whose ratios are noise. OpenCV calls
    throughout (NumPy's broadcasting over the channel axis costs several times more), and uint8
    out, so the 3x3 range filters that follow run on bytes."""
    f = rgb.astype(np.float32)
    total = cv2.transform(f, np.ones((1, 3), np.float32)) + np.float32(30.0)
    chroma = cv2.divide(f, cv2.merge([total, total, total]), scale=CHROMA_SCALE, dtype=cv2.CV_8U)
    return np.asarray(chroma, dtype=np.uint8)


def _max_channel(image: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """Per-pixel maximum over the three channels (split first: OpenCV copies strided channel views)."""
    first, second, third = cv2.split(image)
    return np.asarray(cv2.max(cv2.max(first, second), third))


Box = tuple[int, int, int, int]  # (x, y, w, h) [px]


def foreground_box(mask: Mask) -> Box | None:
    """Bounding box of ``mask``'s pixels; None when it has none."""
    if not mask.size:
        return None
    x, y, w, h = cv2.boundingRect(np.ascontiguousarray(mask).view(np.uint8))
    return None if w == 0 else (x, y, w, h)


def edge_cut(
    mask: Mask,
    depth: npt.NDArray[np.float32],
    rgb: npt.NDArray[np.uint8],
    params: SegmentationParams,
    box: Box | None = None,
) -> Mask | None:
    """Foreground pixels on a depth or colour step; None when both cuts are off or ``mask`` is empty.

    Only the foreground's bounding box (padded by a pixel) is filtered, which keeps the cost in
    proportion to what the bin holds rather than to the frame. ``box`` is that bounding box
    (:func:`foreground_box`) where the caller has it.
    """
    if params.depth_step_m <= 0 and params.chroma_step <= 0:
        return None
    box = box or foreground_box(mask)
    if box is None:
        return None
    h, w = mask.shape
    y0, y1 = max(box[1] - 1, 0), min(box[1] + box[3] + 1, h)
    x0, x1 = max(box[0] - 1, 0), min(box[0] + box[2] + 1, w)
    win = (slice(y0, y1), slice(x0, x1))
    edges = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    if params.depth_step_m > 0:
        d = depth[win]
        far = np.where(np.isfinite(d), d, np.float32(0.0))
        near = np.where(np.isfinite(d), d, np.float32(1e3))
        step = cv2.dilate(far, KERNEL_3X3) - cv2.erode(near, KERNEL_3X3)
        edges |= (step > params.depth_step_m) & (step < 1e2)  # invalid neighbours are not steps
    if params.chroma_step > 0:
        edges |= _max_channel(_range_3x3(chromaticity(rgb[win]))) > params.chroma_step * CHROMA_SCALE
    # The outline against the floor is cut too (an interior-only cut leaves one-pixel bridges
    # where a boundary between objects meets the outline); regrowth gives it back.
    cut = np.zeros_like(mask)
    cut[win] = edges & mask[win]
    return cut


def regrow(seeds: npt.NDArray[Any], mask: Mask, iterations: int) -> npt.NDArray[Any]:
    """Grow labels into unlabelled ``mask`` pixels, one 3x3 ring per iteration (the largest
    neighbouring label wins). Returns labels of ``seeds``' dtype."""
    # OpenCV dilates 8- and 16-bit and float images; labels up to 2**24 are exact in float32.
    grown = seeds.copy() if seeds.dtype in (np.uint8, np.uint16) else seeds.astype(np.float32)
    free = mask & (grown == 0)
    for _ in range(iterations):
        if not free.any():
            break
        np.copyto(grown, cv2.dilate(grown, KERNEL_3X3), where=free)
        free &= grown == 0
    return grown.astype(seeds.dtype, copy=False)
