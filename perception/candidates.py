"""Candidate grasp generators, selectable and combinable from config.

``mip`` is seed 000's Algorithm 1 (:mod:`perception.mip`). ``pca``, ``skeleton`` and
``com_rotation`` are the thesis's analytic generators (chapter 2.4); their lines, from every
region of the frame, go through trimming, the other-object check and the antipodal check of
:mod:`perception.lines` in one vectorised pass.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core.params import StrictParams
from perception.generators import FrameLines, com_rotation_lines, pca_lines, skeleton_lines
from perception.gripper import GripperGeometry
from perception.lines import LineBatch, NormalField, grasps_from_lines, normal_field
from perception.mip import mip_grasps
from perception.types import GraspRect, Region

FloatArray = npt.NDArray[np.float64]
Generator = Literal["mip", "pca", "skeleton", "com_rotation"]
GENERATORS: tuple[Generator, ...] = ("mip", "pca", "skeleton", "com_rotation")
LINE_SOURCES: tuple[str, ...] = ("pca", "skeleton", "com_rotation")


class CandidateParams(StrictParams):
    generators: tuple[Generator, ...] = GENERATORS
    pca_step_px: float = Field(8.0, gt=0.0, description="spacing of PCA grasps along an axis [px]")
    skeleton_step_px: float = Field(10.0, gt=0.0, description="spacing of skeleton grasp centres [px]")
    skeleton_radius_px: float = Field(6.0, gt=0.0, description="r of the local skeleton orientation [px]")
    com_step_deg: float = Field(10.0, gt=0.0, le=90.0, description="theta_rot_step [deg]")
    com_offsets_px: tuple[float, ...] = Field(
        (0.0,), min_length=1, description="CoM lines also pass this far beside the centre [px]"
    )
    friction_cone_deg: float = Field(15.0, ge=0.0, le=45.0, description="arctan(mu), mu = 0.3 -> 15 deg")
    antipodal_sigma_px: float = Field(
        2.5, gt=0.0, le=10.0, description="outline smoothing for contact normals (r_antipodal) [px]"
    )
    second_pass_density: float = Field(
        3.0, ge=1.0, description="a region without a valid grasp gets lines this many times denser; 1 off"
    )
    second_pass_regions: int = Field(
        3, ge=0, description="at most this many regions (the highest first) get the second pass"
    )
    second_pass_generators: tuple[Generator, ...] = Field(
        ("pca", "com_rotation"),
        description="line generators of the second pass (dense skeleton lines added no grasp on 96 piles)",
    )
    second_pass_com_offsets_px: tuple[float, ...] = Field(
        (0.0, -4.0, 4.0, -8.0, 8.0), min_length=1, description="CoM line offsets in the second pass [px]"
    )
    rectangle_shortcut: bool = Field(
        True, description="seed 000: a rectangular region gets only its MIP grasp (faster, fewer options)"
    )


LINE_GENERATORS: dict[str, Callable[[list[Region], CandidateParams], FrameLines]] = {
    "pca": lambda regions, p: pca_lines(regions, p.pca_step_px),
    "skeleton": lambda regions, p: skeleton_lines(regions, p.skeleton_step_px, p.skeleton_radius_px),
    "com_rotation": lambda regions, p: com_rotation_lines(regions, p.com_step_deg, p.com_offsets_px),
}


def second_pass(params: CandidateParams) -> CandidateParams:
    """The generators' settings for the second pass: steps divided by ``second_pass_density``, and
    only those of ``second_pass_generators`` that are configured at all."""
    k = params.second_pass_density
    return params.model_copy(
        update={
            "generators": tuple(g for g in params.second_pass_generators if g in params.generators),
            "pca_step_px": params.pca_step_px / k,
            "skeleton_step_px": params.skeleton_step_px / k,
            "com_step_deg": params.com_step_deg / k,
            "com_offsets_px": params.second_pass_com_offsets_px,
        }
    )


def regions_window(regions: list[Region]) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) [px]: the bounding box of ``regions``' boxes (``x1``, ``y1`` exclusive)."""
    return (
        min(r.bbox[0] for r in regions),
        min(r.bbox[1] for r in regions),
        max(r.bbox[0] + r.bbox[2] for r in regions),
        max(r.bbox[1] + r.bbox[3] for r in regions),
    )


def frame_normals(
    regions: list[Region], labels: npt.NDArray[np.int32], params: CandidateParams
) -> NormalField:
    """The contact normals around every region of a frame, blurred once for both passes."""
    return normal_field(labels, regions_window(regions), params.antipodal_sigma_px)


def frame_candidates(
    regions: list[Region],
    labels: npt.NDArray[np.int32],
    gripper: GripperGeometry,
    fx: float,
    params: CandidateParams,
    normals: NormalField | None = None,
) -> list[GraspRect]:
    """Every configured generator's candidates for every region of a frame.

    Gripper sizes are converted to pixels at each region's top depth (``fx`` [px]). With
    ``rectangle_shortcut`` a rectangular region gets its MIP grasp alone (seed 000); when that
    grasp fails validation the pipeline's second pass asks :func:`line_candidates` for lines.
    """
    out: list[GraspRect] = []
    with_lines: list[Region] = []
    for region in regions:
        if "mip" in params.generators:
            mip, rectangular = mip_grasps(region, gripper.finger_width_m * fx / region.top_depth)
            out.extend(mip)
            if params.rectangle_shortcut and rectangular:
                continue  # seed 000: the special case's grasp is used directly
        with_lines.append(region)
    out.extend(line_candidates(with_lines, labels, gripper, fx, params, regions, normals))
    return out


def line_candidates(
    regions: list[Region],
    labels: npt.NDArray[np.int32],
    gripper: GripperGeometry,
    fx: float,
    params: CandidateParams,
    frame_regions: list[Region],
    normals: NormalField | None = None,
) -> list[GraspRect]:
    """The configured line generators' checked grasps for ``regions``.

    ``labels`` and ``frame_regions`` are the whole frame's: every neighbour's top counts.
    ``normals`` covers ``regions`` (:func:`frame_normals`); blurred here when not given.
    """
    parts = [
        (LINE_GENERATORS[name](regions, params), source)
        for source, name in enumerate(LINE_SOURCES)
        if name in params.generators
    ]
    if not parts or not sum(len(lines.region) for lines, _ in parts):
        return []
    region_of = np.concatenate([lines.region for lines, _ in parts])
    sources = np.concatenate([np.full(len(lines.region), s, np.int32) for lines, s in parts])
    order = np.lexsort((sources, region_of))  # region by region, generators in order (stable)
    region_of, sources = region_of[order], sources[order]
    px_per_line = (fx / np.array([r.top_depth for r in regions]))[region_of]
    batch = LineBatch(
        centres=np.vstack([lines.centres for lines, _ in parts])[order],
        dirs=np.vstack([lines.dirs for lines, _ in parts])[order],
        labels=np.array([r.label for r in regions], np.int32)[region_of],
        sources=sources,
        half_opening=np.maximum(2, np.rint(gripper.max_opening_m * px_per_line / 2)).astype(np.int64),
        margin=gripper.contact_margin_m * px_per_line,
        finger_width=gripper.finger_width_m * px_per_line,
        finger_thickness=gripper.finger_thickness_m * px_per_line,
    )
    if normals is None:
        normals = frame_normals(regions, labels, params)
    top_depth = np.full(max(r.label for r in frame_regions) + 1, np.inf)  # by label; 0 stays +inf
    top_depth[[r.label for r in frame_regions]] = [r.top_depth for r in frame_regions]
    return grasps_from_lines(
        batch,
        labels,
        normals,
        np.deg2rad(params.friction_cone_deg),
        LINE_SOURCES,
        top_depth,
        gripper.clearance_m,
    )
