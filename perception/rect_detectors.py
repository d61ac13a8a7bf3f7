"""The learned rectangle detectors behind ``perception.detector``: seed 003's proposal network and
seed 004's regression CNN, each turning a frame into ranked rectangles in frame pixels.

Their rectangles then take the analytic pipeline's road (:class:`perception.pipeline.GraspDetector`):
the same validation against depth, the hand model and the bin, the same ranking hooks, the same
pixel-to-world and planner. Only the proposals and their scores come from the network.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt

from perception import grpn, regression
from perception.detector_model import load_detector_cached
from perception.rgd import Window, rgd
from perception.types import DetectorInput

FloatArray = npt.NDArray[np.float64]


class RectDetector(Protocol):
    """Proposes rectangles for a frame: (N, 5) ``(u, v, opening, finger_width, angle)`` in frame
    pixels, best first, with their scores (N,)."""

    name: str

    def propose(self, seen: DetectorInput) -> tuple[FloatArray, FloatArray]: ...


class GrpnDetector:
    """Seed 003: rotated-anchor proposals over the pick bin's window, the best ``top_k`` after
    rotated non-maximum suppression, scored by the network's P(grasp).

    Raises:
        ModelError: Its weights are missing or do not fit (when built).
    """

    name = "grpn"

    def __init__(self, weights: Path | None, top_k: int) -> None:
        self.net = load_detector_cached("grpn", weights).net
        self.top_k = top_k

    def propose(self, seen: DetectorInput) -> tuple[FloatArray, FloatArray]:
        size = (seen.frame.intrinsics.width, seen.frame.intrinsics.height)
        window = Window.around(seen.box, size, grpn.MULTIPLE, grpn.SCALE)
        image = window.image(seen.frame, seen.background_depth)
        boxes, scores = grpn.propose(self.net, image, self.top_k)  # type: ignore[arg-type]
        return window.to_frame(boxes), scores


class RegressionDetector:
    """Seed 004: one regressed rectangle per object region, for the ``regions`` highest ones;
    the regression has no confidence, so the score is the region's rank (highest object first,
    the order the thesis picks in).

    Raises:
        ModelError: Its weights are missing or do not fit (when built).
    """

    name = "regression"

    def __init__(self, weights: Path | None, regions: int) -> None:
        self.net = load_detector_cached("regression", weights).net
        self.regions = regions

    def propose(self, seen: DetectorInput) -> tuple[FloatArray, FloatArray]:
        chosen = sorted(seen.regions, key=lambda r: -r.height)[: self.regions]
        full = rgd(seen.frame, seen.background_depth, seen.box)
        origin = (seen.box[0], seen.box[1])
        rects = regression.regress(self.net, full, origin, [r.centroid for r in chosen])  # type: ignore[arg-type]
        return rects, 1.0 - np.arange(len(chosen)) / max(len(chosen), 1)
