"""Background models of the empty bin and foreground masks.

Depth (seed 000): per-pixel median of a few empty-bin frames; a pixel is foreground where the
scene is closer than the background by more than a threshold (8 mm by default, the seed's 8 Kinect
units). NaN-aware: a pixel with no valid background or no reading is not foreground, unless it
is a single dropped pixel inside an object (most of its neighbours are foreground).
RGB (seed 004): an OpenCV Gaussian-mixture model trained on the empty-bin frames, frozen after.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Literal, Protocol

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import RGBDFrame
from core.errors import CellError
from core.params import StrictParams
from perception.segmentation import Box

Mask = npt.NDArray[np.bool_]
Window = tuple[slice, slice]  # (rows, columns) of a frame


def window_slices(box: Box | None, shape: tuple[int, ...]) -> Window:
    """The slices of box (x, y, w, h) [px], or of the whole ``shape`` when ``box`` is None."""
    if box is None:
        return slice(0, shape[0]), slice(0, shape[1])
    x, y, w, h = box
    return slice(y, y + h), slice(x, x + w)


class BackgroundError(CellError):
    """A background model could not be built or does not match the frame."""


class BackgroundParams(StrictParams):
    method: Literal["depth", "rgb_gmm"] = "depth"
    threshold_m: float = Field(0.008, gt=0.0, description="depth closer than background by this [m]")
    min_valid_fraction: float = Field(0.5, gt=0.0, le=1.0, description="of frames valid per pixel")
    open_kernel_px: int | None = Field(
        None,
        ge=1,
        le=31,
        description="morphological opening [px]; default 1 (off) for depth, 3 for rgb_gmm",
    )
    min_neighbours: int = Field(
        2, ge=0, le=8, description="foreground pixels with fewer foreground 8-neighbours are speckle"
    )
    noise_factor: float = Field(
        1.0,
        ge=0.0,
        description="the threshold grows to this times the empty-bin frames' local depth range",
    )
    min_region_px: int = Field(40, ge=1, description="smaller blobs are noise [px]")
    gmm_history: int = Field(50, ge=2)
    gmm_var_threshold: float = Field(25.0, gt=0.0)


class BackgroundModel(Protocol):
    """What the pipeline needs from a background model."""

    depth: npt.NDArray[np.float32]  # (H, W) background depth [m], NaN where unknown

    def foreground(
        self,
        frame: RGBDFrame,
        height: npt.NDArray[np.float32] | None = None,
        window: Box | None = None,
    ) -> Mask:
        """(H, W) foreground of ``frame``; ``height`` is its height above ``depth`` [m] where the
        caller has computed it already (at least inside ``window``). With ``window`` (x, y, w, h)
        [px] only that box is looked at (the 3x3 speckle count treats its edge as the frame's):
        every pixel outside it is background."""
        ...

    def refresh(self, frames: Sequence[RGBDFrame]) -> None: ...


NOISE_WINDOW = np.ones((5, 5), np.uint8)  # a pixel's noise is the largest range within 2 px


def _median_depth(
    frames: Sequence[RGBDFrame], min_valid_fraction: float
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Per-pixel median depth [m] (NaN where too few frames had a reading) and depth noise [m].

    The noise is the frames' range (max - min) per pixel, spread to its 5x5 neighbourhood's
    largest: with three frames a single pixel's range is a rough estimate, its neighbours'
    agree on where the depth is noisy (bin walls seen at a grazing angle). Zero from one frame.
    """
    if not frames:
        raise BackgroundError("a background needs at least one frame of the empty bin")
    shapes = {f.depth.shape for f in frames}
    if len(shapes) != 1:
        raise BackgroundError(f"background frames differ in size: {sorted(shapes)}")
    stack = np.stack([f.depth for f in frames])
    valid_fraction = np.isfinite(stack).mean(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN pixels stay NaN
        median = np.nanmedian(stack, axis=0).astype(np.float32)
        spread = np.nanmax(stack, axis=0) - np.nanmin(stack, axis=0)
    median[valid_fraction < min_valid_fraction] = np.nan
    noise = cv2.dilate(np.nan_to_num(spread, nan=0.0).astype(np.float32), NOISE_WINDOW)
    return median, np.asarray(noise, dtype=np.float32)


HOLE_NEIGHBOURS = 6  # a pixel without a reading is foreground when this many of its 8 neighbours are


def _clean(mask: Mask, params: BackgroundParams, unknown: Mask | None = None) -> Mask:
    """Speckle removal that keeps thin structures, then an optional opening.

    A pixel stays foreground when at least ``min_neighbours`` of its 8 neighbours are: isolated
    pixels and pairs (depth noise on steep bin walls) go, a one-pixel line (an upright mug's
    rim seen from above) stays. An opening would erase that rim too, so it is off for depth by
    default and on (3 px) for the noisier colour masks. ``unknown`` pixels (no depth reading)
    with ``HOLE_NEIGHBOURS`` foreground neighbours join the foreground: a dropped pixel inside
    an object would otherwise be a hole that bends the outline's normals.
    """
    if params.min_neighbours > 0 or unknown is not None:
        u8 = mask.view(np.uint8)
        count = cv2.boxFilter(u8, cv2.CV_8U, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
        dropped = None if unknown is None else unknown & (count >= HOLE_NEIGHBOURS)
        mask = mask & (count > params.min_neighbours)  # the 3x3 sum counts the pixel itself
        if dropped is not None:
            mask |= dropped
    k = params.open_kernel_px or (3 if params.method == "rgb_gmm" else 1)
    if k > 1:
        kernel = np.ones((k, k), np.uint8)
        mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel).astype(bool)
    return mask


class DepthBackground:
    """Median depth of the empty bin; foreground = valid and closer by more than the threshold."""

    def __init__(self, frames: Sequence[RGBDFrame], params: BackgroundParams | None = None) -> None:
        self.params = params or BackgroundParams()
        self.refresh(frames)

    def refresh(self, frames: Sequence[RGBDFrame]) -> None:
        """Rebuild from new frames of the bin known to be empty (drift, moved bin)."""
        self.depth, noise = _median_depth(frames, self.params.min_valid_fraction)
        # Per-pixel foreground threshold [m]: the configured one, raised where the bin is noisy.
        self.threshold = np.maximum(np.float32(self.params.threshold_m), self.params.noise_factor * noise)

    def height(self, frame: RGBDFrame) -> npt.NDArray[np.float32]:
        """(H, W) height above the background [m]; NaN where either is unknown."""
        self._check(frame)
        return self.depth - frame.depth

    def foreground(
        self,
        frame: RGBDFrame,
        height: npt.NDArray[np.float32] | None = None,
        window: Box | None = None,
    ) -> Mask:
        self._check(frame)
        win = window_slices(window, self.depth.shape)
        near = self.depth[win] - frame.depth[win] if height is None else height[win]
        with np.errstate(invalid="ignore"):
            inside = near > self.threshold[win]  # NaN compares False
        if window is None:
            return _clean(inside, self.params, np.isnan(frame.depth))
        mask = np.zeros(self.depth.shape, dtype=bool)
        mask[win] = _clean(inside, self.params, np.isnan(frame.depth[win]))
        return mask

    def _check(self, frame: RGBDFrame) -> None:
        if frame.depth.shape != self.depth.shape:
            raise BackgroundError(f"frame is {frame.depth.shape}, background is {self.depth.shape}")


class RgbGmmBackground:
    """Gaussian-mixture colour background (seed 004), learned from empty-bin frames then frozen.

    Shadows the model flags are not foreground. Depth is still kept for object heights.
    """

    def __init__(self, frames: Sequence[RGBDFrame], params: BackgroundParams | None = None) -> None:
        self.params = params or BackgroundParams(method="rgb_gmm")
        self.refresh(frames)

    def refresh(self, frames: Sequence[RGBDFrame]) -> None:
        self.depth, _ = _median_depth(frames, self.params.min_valid_fraction)
        self._gmm = cv2.createBackgroundSubtractorMOG2(
            history=self.params.gmm_history, varThreshold=self.params.gmm_var_threshold, detectShadows=True
        )
        for _ in range(max(1, self.params.gmm_history // max(1, len(frames)))):
            for f in frames:
                self._gmm.apply(f.rgb, learningRate=-1)

    def foreground(
        self,
        frame: RGBDFrame,
        height: npt.NDArray[np.float32] | None = None,
        window: Box | None = None,
    ) -> Mask:
        if frame.depth.shape != self.depth.shape:
            raise BackgroundError(f"frame is {frame.depth.shape}, background is {self.depth.shape}")
        labels = self._gmm.apply(frame.rgb, learningRate=0)
        mask = _clean(np.asarray(labels) == 255, self.params)  # 127 marks shadows
        if window is None:
            return mask
        inside = np.zeros_like(mask)
        win = window_slices(window, mask.shape)
        inside[win] = mask[win]  # the model sees the whole frame; only the window is kept
        return inside


def make_background(frames: Sequence[RGBDFrame], params: BackgroundParams) -> BackgroundModel:
    """The background model the config selects."""
    if params.method == "rgb_gmm":
        return RgbGmmBackground(frames, params)
    return DepthBackground(frames, params)
