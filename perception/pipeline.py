"""One frame in, ranked validated world grasps out: the perception pipeline.

background -> regions -> candidates (configured generators) -> validation -> scoring -> ranking ->
pixel to world. Pure: it works on frames and arrays only, and a frame with nothing graspable
returns an empty result with the reason, never an exception.

``perception.detector`` picks where the candidates come from: ``analytic`` (the generators
above, the default), ``grpn`` (seed 003's rotated proposal network) or ``regression`` (seed
004's rectangle regression); a network's rectangles go through the same validation, ranking
and pixel-to-world, scored by the network instead of ``scorer``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import BinParams, RGBDFrame
from core.gripper import HandModel
from core.params import StrictParams
from perception.background import BackgroundError, BackgroundModel, BackgroundParams, window_slices
from perception.candidates import (
    CandidateParams,
    frame_candidates,
    frame_normals,
    line_candidates,
    second_pass,
)
from perception.gripper import GraspParams, GripperGeometry
from perception.hand_fit import BinBounds, HandFit
from perception.push import PushParams
from perception.regions import find_regions
from perception.rgd import bin_box, mask_box
from perception.scoring import CnnScorer, GraspScorer, HeuristicScorer, RandomScorer, rank_order
from perception.segmentation import Box, SegmentationParams, edge_cut, foreground_box
from perception.types import Detection, DetectorInput, GraspPose, GraspRect, Region, Reject, Rejected
from perception.validation import validate

if TYPE_CHECKING:
    from perception.rect_detectors import RectDetector  # imports torch: only where a network is asked for

FloatArray = npt.NDArray[np.float64]
DetectorName = Literal["analytic", "grpn", "regression"]
DETECTORS: tuple[DetectorName, ...] = get_args(DetectorName)
MAX_FOREGROUND_FRACTION = 0.6  # more than this is a blocked camera or a stale background


class PerceptionParams(StrictParams):
    background: BackgroundParams = BackgroundParams()
    segmentation: SegmentationParams = SegmentationParams()
    candidates: CandidateParams = CandidateParams()
    grasp: GraspParams = GraspParams()
    push: PushParams = PushParams()
    scorer: Literal["heuristic", "random", "cnn", "cnn+heuristic"] = Field(
        "cnn", description="cnn: seed 000's network (shipped weights); heuristic: the thesis's score"
    )
    scorer_weights: str | None = Field(
        None, description="cnn scorers: weights file; default the shipped perception/data/grasp_cnn.pt"
    )
    cnn_regions: int = Field(3, ge=1, description="cnn scorers: regions (highest first) the network re-ranks")
    cnn_per_region: int = Field(6, ge=1, description="cnn scorers: the heuristic's best this many per region")
    detector: DetectorName = Field(
        "analytic",
        description="candidates from: the analytic generators, seed 003's GRPN or seed 004's regression",
    )
    detector_weights: str | None = Field(
        None, description="grpn, regression: weights file; default the shipped perception/data/<detector>.pt"
    )
    detector_top_k: int = Field(20, ge=1, description="grpn: rectangles kept after rotated NMS")
    regression_regions: int = Field(4, ge=1, description="regression: highest regions, one rectangle each")
    min_valid_fraction: float = Field(0.5, gt=0.0, le=1.0, description="valid depth under each finger")
    avoid_radius_m: float = Field(
        0.015, ge=0.0, description="grasps this close to a failed one are skipped [m]"
    )
    avoid_angle_deg: float = Field(20.0, ge=0.0, le=90.0)
    seed: int = 0


def make_scorer(params: PerceptionParams) -> GraspScorer:
    """The configured scorer; a CNN scorer loads (and checks) its weights here, at startup.

    Raises:
        ModelError: The CNN's weights are missing or do not fit.
    """
    if params.scorer == "random":
        return RandomScorer(params.seed)
    if params.scorer in ("cnn", "cnn+heuristic"):
        from perception.model import DEFAULT_WEIGHTS, load_model_cached  # torch only when asked for

        path = Path(params.scorer_weights) if params.scorer_weights else DEFAULT_WEIGHTS
        model = load_model_cached(path)
        return CnnScorer(model, params.scorer == "cnn+heuristic", params.cnn_regions, params.cnn_per_region)
    return HeuristicScorer()


def make_rect_detector(params: PerceptionParams) -> RectDetector | None:
    """The configured learned detector with its weights loaded now, or None for the analytic one.

    Raises:
        ModelError: Its weights are missing or do not fit.
    """
    if params.detector == "analytic":
        return None
    from perception.rect_detectors import GrpnDetector, RegressionDetector  # torch only when asked for

    weights = Path(params.detector_weights) if params.detector_weights else None
    if params.detector == "grpn":
        return GrpnDetector(weights, params.detector_top_k)
    return RegressionDetector(weights, params.regression_regions)


def on_regions(
    rects: FloatArray, scores: FloatArray, source: str, labels: npt.NDArray[np.int32], finger_width: float
) -> tuple[list[GraspRect], list[Rejected]]:
    """A learned detector's rectangles (N, 5) with their scores (N,) as :class:`GraspRect`s of
    the region under their centres, the fingers ``finger_width`` [px] wide; one whose centre is
    on no region (or off the image) is rejected."""
    height, width = labels.shape
    out: list[GraspRect] = []
    off: list[Rejected] = []
    for (u, v, opening, _, angle), score in zip(rects.tolist(), scores.tolist(), strict=True):
        rect = GraspRect((u, v), angle % np.pi, opening, finger_width, source, 0, score)
        col, row = round(u), round(v)
        label = int(labels[row, col]) if 0 <= row < height and 0 <= col < width else 0
        if label:
            out.append(dataclasses.replace(rect, region=label))
        else:
            off.append(Rejected(rect, Reject.OFF_OBJECT, "centre on no object region"))
    return out, off


def object_regions(
    frame: RGBDFrame,
    background: BackgroundModel,
    params: PerceptionParams,
    roi: npt.NDArray[np.bool_] | None = None,
    lap: Callable[[str], None] | None = None,
) -> tuple[list[Region], npt.NDArray[np.int32], str]:
    """The frame's object regions and label image (H, W), or none and the reason: the
    background subtraction and segmentation every detector starts from (``roi``: only there
    can objects be). ``lap`` is told when each stage ends ("background", "regions").

    Raises:
        BackgroundError: The frame's size is not the background's.
    """
    depth = frame.depth  # float32, NaN where invalid (the RGBDFrame contract; drivers convert)
    if depth.shape != background.depth.shape:
        raise BackgroundError(f"frame is {depth.shape}, background is {background.depth.shape}")
    # Objects lie in the region of interest: the per-pixel work stays in its bounding box (the
    # pick bin is under a third of the frame), padded by a pixel for the 3x3 speckle count.
    window = _padded_box(roi, depth.shape) if roi is not None else None
    win = window_slices(window, depth.shape)
    height = np.full(depth.shape, np.nan, np.float32)  # (H, W) [m], NaN where either is unknown
    np.subtract(background.depth[win], depth[win], out=height[win])
    mask = background.foreground(frame, height, window)
    if roi is not None:
        mask[win] &= roi[win]
    fraction = np.count_nonzero(mask[win]) / mask.size
    if fraction > MAX_FOREGROUND_FRACTION:
        reason = f"foreground covers {100 * fraction:.0f}% of the frame (camera blocked or background stale)"
        return [], np.zeros(depth.shape, np.int32), reason
    if lap is not None:
        lap("background")
    seg = params.segmentation
    inner = foreground_box(mask[win])
    box = None if inner is None else (inner[0] + win[1].start, inner[1] + win[0].start, *inner[2:])
    cut = edge_cut(mask, depth, frame.rgb, seg, box)
    regions, labels = find_regions(
        mask, height, depth, params.background.min_region_px, cut, seg.regrow_px, box
    )
    if lap is not None:
        lap("regions")
    if not regions:
        return [], labels, "no object regions" if np.isfinite(depth).any() else "no valid depth in the frame"
    return regions, labels, ""


def _padded_box(roi: npt.NDArray[np.bool_], shape: tuple[int, ...]) -> Box:
    """``roi``'s bounding box (x, y, w, h) [px] grown by a pixel each way, within ``shape`` (the
    whole frame where ``roi`` is empty: nothing in it is foreground, as without a window)."""
    box = foreground_box(roi)
    if box is None:
        return (0, 0, shape[1], shape[0])
    x0, y0 = max(box[0] - 1, 0), max(box[1] - 1, 0)
    x1, y1 = min(box[0] + box[2] + 1, shape[1]), min(box[1] + box[3] + 1, shape[0])
    return (x0, y0, x1 - x0, y1 - y0)


def _near_failed(pose: GraspPose, avoid: Sequence[GraspPose], radius: float, angle_rad: float) -> bool:
    for failed in avoid:
        gap = abs((pose.yaw - failed.yaw + np.pi / 2) % np.pi - np.pi / 2)
        if np.linalg.norm(pose.position[:2] - failed.position[:2]) < radius and gap < angle_rad:
            return True
    return False


class GraspDetector:
    """Runs the pipeline on frames against one background model, for one cell's hand and bin.

    ``hand`` is the gripper model the planner checks with too; ``pick_bin`` (the layout's) gives
    validation the walls and floor in 3-D; without it only depth bounds the hand.
    """

    def __init__(
        self,
        params: PerceptionParams,
        background: BackgroundModel,
        hand: HandModel,
        pick_bin: BinParams | None = None,
        scorer: GraspScorer | None = None,
    ) -> None:
        self.params = params
        self.background = background
        self.hand = hand
        self.gripper = GripperGeometry.of(hand, params.grasp)
        self.fit = HandFit(hand, params.grasp, BinBounds.of(pick_bin) if pick_bin is not None else None)
        # A learned detector scores its own rectangles: the configured scorer (and its network) waits.
        self.scorer = scorer or (make_scorer(params) if params.detector == "analytic" else HeuristicScorer())
        self.rect_detector = make_rect_detector(params)
        self.pick_bin = pick_bin
        self.roi: npt.NDArray[np.bool_] | None = None  # (H, W): only here can objects be (the pick bin)
        self._box: tuple[int, int, int, int] | None = None

    def bin_box(self, frame: RGBDFrame) -> tuple[int, int, int, int]:
        """The pick bin's image box (u0, v0, u1, v1) [px] a learned detector looks at: from the
        layout's bin, else the region of interest, else the whole frame (found once)."""
        if self._box is None:
            if self.pick_bin is not None:
                self._box = bin_box(self.pick_bin, frame)
            elif self.roi is not None:
                self._box = mask_box(self.roi)
            else:
                self._box = (0, 0, frame.intrinsics.width, frame.intrinsics.height)
        return self._box

    def detect(self, frame: RGBDFrame, avoid: Sequence[GraspPose] = ()) -> Detection:
        """Ranked validated grasps of ``frame``; ``avoid`` holds grasps that failed before."""
        t0 = time.perf_counter()
        timings: dict[str, float] = {}

        def lap(name: str) -> None:
            nonlocal t0
            now = time.perf_counter()
            timings[name] = 1000 * (now - t0)
            t0 = now

        regions, labels, reason = object_regions(frame, self.background, self.params, self.roi, lap)
        if not regions:
            return Detection([], [], [], reason, timings)
        by_label = {r.label: r for r in regions}
        fx = frame.intrinsics.fx
        gripper, candidates = self.gripper, self.params.candidates
        learned = self.rect_detector is not None  # its rectangles carry the network's scores
        off: list[Rejected] = []
        normals = None
        if self.rect_detector is None:
            normals = frame_normals(regions, labels, candidates)  # both passes read it
            rects = frame_candidates(regions, labels, gripper, fx, candidates, normals)
        else:
            rects, off = self._learned(frame, regions, labels)
        lap("candidates")
        min_valid = self.params.min_valid_fraction
        # With the bin known in 3-D, depth that reads the empty bin is left to the 3-D check.
        static = self.background.depth if self.fit.bin is not None else None
        valid, rejected = validate(rects, by_label, frame, gripper, self.fit, min_valid, static)
        rejected = off + rejected
        lap("validation")
        # Second pass: a region left without a valid grasp (a rectangle whose MIP grasp met a wall,
        # an object squeezed between neighbours) gets the line generators again, denser and with
        # CoM lines beside the centre too, so a finger can find a gap. Only the hard regions
        # pay for it, and at most ``second_pass_regions`` of them, the highest first (the ranking
        # takes the highest object first anyway), so a frame of packed boxes stays cheap.
        held = {v.rect.region for v in valid}
        hard = sorted((r for r in regions if r.label not in held), key=lambda r: -r.height)
        hard = hard[: candidates.second_pass_regions]
        if hard and candidates.second_pass_density > 1.0 and not learned:
            more = line_candidates(hard, labels, gripper, fx, second_pass(candidates), regions, normals)
            ok, no = validate(more, by_label, frame, gripper, self.fit, min_valid, static)
            valid, rejected = valid + ok, rejected + no
            rects = rects + more
        lap("second_pass")
        if not valid:
            reason = "no candidate grasps" if not rects and not off else "no candidate passed validation"
            return Detection([], rejected, regions, reason, timings)
        if not learned:
            scores = self.scorer.score(frame, [v.rect for v in valid], by_label)
        else:  # the network's own score, carried on the rectangle through validation
            scores = np.array([v.rect.score for v in valid])
        grasp = self.params.grasp
        if grasp.max_tilt_deg > 0.0:  # vertical preferred: a tilted grasp loses score with its tilt
            tilt = np.abs(np.array([v.tilt for v in valid]))
            scores = scores - grasp.tilt_penalty * tilt / np.deg2rad(grasp.max_tilt_deg)
        order = rank_order(np.array([v.object_height for v in valid]), scores)
        lap("scoring")
        poses = [
            valid[i].scored(score) for i, score in zip(order.tolist(), scores[order].tolist(), strict=True)
        ]
        angle = np.deg2rad(self.params.avoid_angle_deg)
        grasps: list[GraspPose] = []
        for pose in poses:
            if avoid and _near_failed(pose, avoid, self.params.avoid_radius_m, angle):
                rejected.append(Rejected(pose.rect, Reject.AVOIDED))
            else:
                grasps.append(pose)
        lap("to_world")
        reason = "" if grasps else "every valid grasp is near one that failed"
        return Detection(grasps, rejected, regions, reason, timings)

    def _learned(
        self, frame: RGBDFrame, regions: list[Region], labels: npt.NDArray[np.int32]
    ) -> tuple[list[GraspRect], list[Rejected]]:
        """The learned detector's rectangles on their regions (the network's score on each) and
        the ones off every region."""
        assert self.rect_detector is not None
        seen = DetectorInput(frame, self.background.depth, regions, self.bin_box(frame))
        boxes, scores = self.rect_detector.propose(seen)
        top_depth = float(np.median([r.top_depth for r in regions]))
        finger_px = self.gripper.finger_width_m * frame.intrinsics.fx / top_depth
        return on_regions(boxes, scores, self.rect_detector.name, labels, finger_px)
