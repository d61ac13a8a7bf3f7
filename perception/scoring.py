"""Grasp scoring: the thesis's heuristic (section 3.6.2), a random baseline, seed 000's CNN, and
the interface.

Heuristic: s = (s_dist + s_angle) / 2 with
- s_dist = (d_max - d_CoM) / d_max, d_CoM the grasp centre's distance to the region's centre of
  mass. The thesis chose d_max = 300 px as half its largest objects' length (600 px); pickcell
  scales d_max the same way per region (half its longest bounding-box side), so the score does
  not depend on image resolution or camera height.
- s_angle = (45 - gap) / 45 with gap the smallest angle [deg] between the closing direction and
  either principal axis. (The thesis's printed formula takes alpha_diff mod 45, which would score a
  44 degree gap as nearly worst and 46 degrees as nearly best; its text asks for the smallest
  angle to an axis, which is what is implemented.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from core import RGBDFrame
from perception.features import grasp_patches, standardise
from perception.types import GraspRect, Region

if TYPE_CHECKING:
    from perception.model import TrainedModel

FloatArray = npt.NDArray[np.float64]


class GraspScorer(Protocol):
    """Scores candidates of one frame; higher is better. A learned scorer plugs in here."""

    name: str

    def score(self, frame: RGBDFrame, rects: list[GraspRect], regions: dict[int, Region]) -> FloatArray: ...


def heuristic_scores(rects: list[GraspRect], regions: dict[int, Region]) -> FloatArray:
    """The thesis's grasp score for each rect, in [0, 1]."""
    if not rects:
        return np.zeros(0)
    own = [regions[r.region] for r in rects]
    d_max = np.maximum(np.array([max(g.bbox[2], g.bbox[3]) for g in own]) / 2.0, 1.0)
    offset = np.array([r.center for r in rects]) - np.array([g.centroid for g in own])  # (N, 2) [px]
    s_dist = np.maximum(0.0, (d_max - np.hypot(offset[:, 0], offset[:, 1])) / d_max)
    diff = np.rad2deg(np.array([g.angle for g in own]) - np.array([r.angle for r in rects])) % 90.0
    s_angle = (45.0 - np.minimum(diff, 90.0 - diff)) / 45.0
    return np.asarray((s_dist + s_angle) / 2.0, dtype=np.float64)


class HeuristicScorer:
    name = "heuristic"

    def score(self, frame: RGBDFrame, rects: list[GraspRect], regions: dict[int, Region]) -> FloatArray:
        return heuristic_scores(rects, regions)


class RandomScorer:
    """Uniform random scores: seed 000's MIP-alone baseline (a random pair of centroids)."""

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        self._rng = np.random.default_rng(seed)

    def score(self, frame: RGBDFrame, rects: list[GraspRect], regions: dict[int, Region]) -> FloatArray:
        return self._rng.random(len(rects))


class CnnScorer:
    """Seed 000's CNN: the probability that the grasp holds, from the candidate's patch.

    With ``blend`` the thesis's heuristic is averaged in (``cnn+heuristic``). Torch runs on one
    thread: a frame's batch is a few dozen patches, and the cell's other work needs the cores.
    The network re-ranks the heuristic's ``per_region`` best grasps of each of the
    ``top_regions`` highest regions: the ranking orders regions by height before score, so scores
    only ever compare grasps of one region; within a region the network's picks come first (a
    probability in [0, 1]), then the rest in the heuristic's order (its score minus 1), and lower
    regions (tried only after those above are gone) keep the heuristic's order. This bounds the
    network's batch however many candidates the generators find.
    """

    def __init__(
        self, model: TrainedModel, blend: bool = False, top_regions: int = 3, per_region: int = 6
    ) -> None:
        self.model = model
        self.blend = blend
        self.top_regions = top_regions
        self.per_region = per_region
        self.name = "cnn+heuristic" if blend else "cnn"
        import torch

        torch.set_num_threads(1)

    def score(self, frame: RGBDFrame, rects: list[GraspRect], regions: dict[int, Region]) -> FloatArray:
        heuristic = heuristic_scores(rects, regions)
        scores = heuristic.copy()
        labels = {r.region for r in rects}
        top = sorted(labels, key=lambda label: -regions[label].height)[: self.top_regions]
        chosen: list[int] = []
        for label in top:
            members = [i for i, r in enumerate(rects) if r.region == label]
            members.sort(key=lambda i: -heuristic[i])
            chosen += members[: self.per_region]
            scores[members[self.per_region :]] -= 1.0  # after the network's picks of this region
        if not chosen:
            return scores
        picked = [rects[i] for i in chosen]
        patches = standardise(grasp_patches(frame, picked, regions), self.model.mean, self.model.std)
        p = self.model.success_probability(patches)
        scores[chosen] = (p + heuristic[chosen]) / 2.0 if self.blend else p
        return scores


def rank_order(heights: FloatArray, scores: FloatArray) -> npt.NDArray[np.int64]:
    """Indices sorted highest object first, then by score (thesis section 3.6.3)."""
    return np.lexsort((-scores, -heights)).astype(np.int64)
