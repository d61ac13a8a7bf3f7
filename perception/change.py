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

SHIFT_PX = 2  # an edge that moved this little is not a change (a nudge, the sensor's jitter) [px]
# An object's surroundings (or the object) changed once pixels as many as this share of its own
# area changed: what frees a remembered failure, and what makes a push one that moved its object.
CHANGED_SHARE = 0.1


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
