"""One frame in, ranked validated world grasps out: the perception pipeline.

background -> regions -> candidates (configured generators) -> validation -> scoring -> ranking ->
pixel to world. Pure: it works on frames and arrays only, and a frame with nothing graspable
returns an empty result with the reason, never an exception.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import BinParams, RGBDFrame
from core.gripper import HandModel
from core.params import StrictParams
from perception.background import BackgroundError, BackgroundModel, BackgroundParams
from perception.candidates import CandidateParams, frame_candidates, line_candidates, second_pass
from perception.gripper import GraspParams, GripperGeometry
from perception.hand_fit import BinBounds, HandFit
from perception.push import PushParams
from perception.regions import find_regions
from perception.scoring import CnnScorer, GraspScorer, HeuristicScorer, RandomScorer, rank_order
from perception.segmentation import SegmentationParams, edge_cut, foreground_box
from perception.types import Detection, GraspPose, Reject, Rejected
from perception.validation import validate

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
        self.scorer = scorer or make_scorer(params)
        self.roi: npt.NDArray[np.bool_] | None = None  # (H, W): only here can objects be (the pick bin)

    def detect(self, frame: RGBDFrame, avoid: Sequence[GraspPose] = ()) -> Detection:
        """Ranked validated grasps of ``frame``; ``avoid`` holds grasps that failed before."""
        t0 = time.perf_counter()
        timings: dict[str, float] = {}

        def lap(name: str) -> None:
            nonlocal t0
            now = time.perf_counter()
            timings[name] = 1000 * (now - t0)
            t0 = now

        depth = frame.depth  # float32, NaN where invalid (the RGBDFrame contract; drivers convert)
        if depth.shape != self.background.depth.shape:
            raise BackgroundError(f"frame is {depth.shape}, background is {self.background.depth.shape}")
        height = self.background.depth - depth  # (H, W) [m], NaN where either is unknown
        mask = self.background.foreground(frame, height)
        if self.roi is not None:
            mask &= self.roi
        fraction = cv2.countNonZero(mask.view(np.uint8)) / mask.size
        if fraction > MAX_FOREGROUND_FRACTION:
            return Detection(
                [],
                [],
                [],
                f"foreground covers {100 * fraction:.0f}% of the frame (camera blocked or background stale)",
                timings,
            )
        lap("background")
        seg = self.params.segmentation
        box = foreground_box(mask)
        cut = edge_cut(mask, depth, frame.rgb, seg, box)
        regions, labels = find_regions(
            mask, height, depth, self.params.background.min_region_px, cut, seg.regrow_px, box
        )
        lap("regions")
        if not regions:
            reason = "no object regions" if np.isfinite(depth).any() else "no valid depth in the frame"
            return Detection([], [], [], reason, timings)
        by_label = {r.label: r for r in regions}
        fx = frame.intrinsics.fx
        gripper, candidates = self.gripper, self.params.candidates
        rects = frame_candidates(regions, labels, gripper, fx, candidates)
        lap("candidates")
        min_valid = self.params.min_valid_fraction
        # With the bin known in 3-D, depth that reads the empty bin is left to the 3-D check.
        static = self.background.depth if self.fit.bin is not None else None
        valid, rejected = validate(rects, by_label, frame, gripper, self.fit, min_valid, static)
        lap("validation")
        # Second pass: a region left without a valid grasp (a rectangle whose MIP grasp met a wall,
        # an object squeezed between neighbours) gets the line generators again, denser and with
        # CoM lines beside the centre too, so a finger can find a gap. Only the hard regions
        # pay for it, and at most ``second_pass_regions`` of them, the highest first (the ranking
        # takes the highest object first anyway), so a frame of packed boxes stays cheap.
        held = {v.rect.region for v in valid}
        hard = sorted((r for r in regions if r.label not in held), key=lambda r: -r.height)
        hard = hard[: candidates.second_pass_regions]
        if hard and candidates.second_pass_density > 1.0:
            more = line_candidates(hard, labels, gripper, fx, second_pass(candidates), regions)
            ok, no = validate(more, by_label, frame, gripper, self.fit, min_valid, static)
            valid, rejected = valid + ok, rejected + no
            rects = rects + more
        lap("second_pass")
        if not valid:
            reason = "no candidate grasps" if not rects else "no candidate passed validation"
            return Detection([], rejected, regions, reason, timings)
        scores = self.scorer.score(frame, [v.rect for v in valid], by_label)
        grasp = self.params.grasp
        if grasp.max_tilt_deg > 0.0:  # vertical preferred: a tilted grasp loses score with its tilt
            tilt = np.abs(np.array([v.tilt for v in valid]))
            scores = scores - grasp.tilt_penalty * tilt / np.deg2rad(grasp.max_tilt_deg)
        order = rank_order(np.array([v.object_height for v in valid]), scores)
        lap("scoring")
        poses = [
            dataclasses.replace(v, score=score, rect=dataclasses.replace(v.rect, score=score))
            for v, score in zip((valid[i] for i in order), scores[order].tolist(), strict=True)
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
