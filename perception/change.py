"""Has the depth changed between two frames, beyond the sensor's noise and a pixel's jitter?

One test for the controller's failure memory (did anything move around a failed action) and for
a push's verdict (did its object move): each pixel of the later crop is compared with the range
of the earlier crop within ``SHIFT_PX`` of it, widened by a change threshold (a few sensor
sigmas). Noise and an edge that shifted by a pixel or two are no change; an object that moved,
left or arrived is. Unknown depth (NaN) on either side is no evidence either way.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from perception.types import Region

SHIFT_PX = 2  # an edge that moved this little is not a change (a nudge, the sensor's jitter) [px]
# An object's surroundings (or the object) changed once pixels as many as this share of its own
# area changed: what frees a remembered failure, and what makes a push one that moved its object.
CHANGED_SHARE = 0.1
# A pushed object moved once it shifted this far: the truth's rule for an object that moved
# (cell/lab/scenario.py MOVED_M), measured here from depth alone [m].
PUSH_MOVED_M = 0.005
SHIFT_SEARCH_M = 0.02  # shifts searched for the object's new place, each way [m]


def changed_mask(
    before: npt.NDArray[np.float32], after: npt.NDArray[np.float32], change_m: float
) -> npt.NDArray[np.bool_]:
    """(H, W) where ``after`` left the range of ``before`` around it by more than ``change_m`` [m]
    (two crops of one shape, depth [m])."""
    if not before.size:
        return np.zeros(before.shape, dtype=bool)
    window = np.ones((2 * SHIFT_PX + 1, 2 * SHIFT_PX + 1), np.uint8)
    lowest = cv2.erode(np.nan_to_num(before, nan=np.inf), window)
    highest = cv2.dilate(np.nan_to_num(before, nan=-np.inf), window)
    known = np.isfinite(lowest) & np.isfinite(highest)
    with np.errstate(invalid="ignore"):
        return np.asarray(known & ((after < lowest - change_m) | (after > highest + change_m)))


def object_shift_m(
    region: Region,
    depth_before: npt.NDArray[np.float32],
    depth_after: npt.NDArray[np.float32],
    fx_px: float,
) -> float:
    """How far the object of ``region`` (in the frame before) slid between the frames [m]: the
    image shift, up to ``SHIFT_SEARCH_M`` each way at the object's depth, that best lays its
    depth in the frame after over its depth before (the median absolute difference over its
    pixels, known in both), scaled to metres at its top's depth; 0 where it fits best unmoved.

    A nudge of a few millimetres moves an edge by two or three pixels, which
    :func:`changed_mask` forgives as jitter; the best fit over all shifts sees it.
    """
    x, y = region.bbox[:2]
    reach = max(int(np.ceil(SHIFT_SEARCH_M * fx_px / max(region.top_depth, 1e-3))), 1)
    height, width = depth_after.shape
    ys, xs = np.nonzero(region.mask)
    ys, xs = ys + y, xs + x
    own = depth_before[ys, xs]
    known = np.isfinite(own)
    ys, xs, own = ys[known], xs[known], own[known]
    if own.size == 0:
        return 0.0
    best, best_cost = (0, 0), np.inf
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            v, u = ys + dy, xs + dx
            inside = (v >= 0) & (v < height) & (u >= 0) & (u < width)
            if inside.sum() < 0.5 * own.size:
                continue
            diff = np.abs(depth_after[v[inside], u[inside]] - own[inside])
            diff = diff[np.isfinite(diff)]
            if diff.size < 0.5 * own.size:
                continue
            cost = float(np.median(diff))
            if cost < best_cost or (cost == best_cost and dx * dx + dy * dy < best[0] ** 2 + best[1] ** 2):
                best, best_cost = (dx, dy), cost
    return float(np.hypot(*best)) * region.top_depth / fx_px


def region_moved(
    region: Region,
    depth_before: npt.NDArray[np.float32],
    depth_after: npt.NDArray[np.float32],
    change_m: float,
    fx_px: float,
) -> bool:
    """Did the object of ``region`` (in the frame before) move? Its depth changed
    (:func:`changed_mask`, ``change_m`` [m]) on at least ``CHANGED_SHARE`` of its pixels (it
    left its place, turned over or slid far: the memory's rule for a change around a failure),
    or it slid ``PUSH_MOVED_M`` or more (:func:`object_shift_m`; ``fx_px``: the camera's focal
    length [px])."""
    x, y, w, h = region.bbox
    changed = changed_mask(depth_before[y : y + h, x : x + w], depth_after[y : y + h, x : x + w], change_m)
    if np.count_nonzero(changed & region.mask) >= CHANGED_SHARE * max(region.area, 1):
        return True
    return object_shift_m(region, depth_before, depth_after, fx_px) >= PUSH_MOVED_M
