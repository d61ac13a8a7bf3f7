"""Is a frame fit to decide from? A blind, stale or frozen frame is never an empty bin.

Checked as each frame arrives (at calibration, at observe, during the transfer), against the
drivers' clock and the previous frame:

- **blind**: more than ``max_invalid_share`` of the pick bin's pixels have no depth (a covered
  lens, a saturated or failing sensor, an all-NaN frame);
- **stale**: the frame was taken more than ``max_frame_age_s`` before it arrived;
- **frozen**: the same frame again (the same sequence number and capture time, or, with
  ``identical_is_frozen``, the same pixels: a real depth sensor's noise never repeats).

Real camera drivers stamp frames on arrival where the device's clock cannot be related to the
host's (drivers/real/clock.py): for them a stale frame is one the driver itself held back, and a
frozen stream is caught by its repeated pixels.

An attempt whose frame is unusable fails as ``camera_blind``; ``max_bad_frames`` unusable frames
in a row are a camera fault.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import RGBDFrame, StrictParams


class HealthParams(StrictParams):
    """The config's ``controller.health`` section."""

    max_invalid_share: float = Field(
        0.5, gt=0.0, le=1.0, description="pick-bin pixels without depth beyond this share: a blind frame"
    )
    max_frame_age_s: float = Field(1.0, gt=0.0, description="older on arrival than this: a stale frame [s]")
    identical_is_frozen: bool = Field(
        True, description="the same pixels as the previous frame: frozen (off only for noise-free sims)"
    )
    max_bad_frames: int = Field(3, ge=1, description="this many unusable frames in a row: a camera fault")


def frame_problem(
    frame: RGBDFrame,
    previous: RGBDFrame | None,
    roi: npt.NDArray[np.bool_],
    now: float,
    params: HealthParams,
) -> str | None:
    """Why ``frame`` cannot be decided from (None if it can).

    Args:
        previous: The frame before it from the same camera, if any.
        roi: (H, W) the pick bin's image area.
        now: The drivers' clock when the frame arrived [s].
    """
    inside = frame.depth[roi] if roi.shape == frame.depth.shape and roi.any() else frame.depth
    invalid = float(np.count_nonzero(~np.isfinite(inside))) / max(inside.size, 1)
    if invalid > params.max_invalid_share:
        return f"blind: {100 * invalid:.0f} % of the pick bin without depth"
    age = now - frame.timestamp
    if age > params.max_frame_age_s:
        return f"stale: taken {age:.2f} s before it arrived"
    if previous is not None:
        if frame.seq == previous.seq and frame.timestamp == previous.timestamp:
            return f"frozen: frame {frame.seq} at {frame.timestamp:.3f} s again"
        if (
            params.identical_is_frozen
            and np.array_equal(frame.depth, previous.depth, equal_nan=True)
            and np.array_equal(frame.rgb, previous.rgb)
        ):
            return "frozen: the same pixels as the previous frame"
    return None
