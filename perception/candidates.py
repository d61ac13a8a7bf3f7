"""Candidate grasp generators, selectable and combinable from config.

``mip`` is seed 000's Algorithm 1 (:mod:`perception.mip`). ``pca``, ``skeleton`` and
``com_rotation`` are the thesis's analytic generators (chapter 2.4); their lines, from every
region of the frame, go through trimming, the other-object check and the antipodal check of
:mod:`perception.lines` in one vectorised pass.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import Field

from drivers.params import StrictParams
from perception.gripper import GripperGeometry
from perception.lines import LineBatch, grasps_from_lines, normal_field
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
    second_pass_com_offsets_px: tuple[float, ...] = Field(
        (0.0, -4.0, 4.0, -8.0, 8.0), min_length=1, description="CoM line offsets in the second pass [px]"
    )
    rectangle_shortcut: bool = Field(
        True, description="seed 000: a rectangular region gets only its MIP grasp (faster, fewer options)"
    )


Lines = tuple[FloatArray, FloatArray]  # centres (N, 2) [px], unit closing directions (N, 2)


def _axis_lines(pts: FloatArray, centre: FloatArray, closing_angle: float, step: float) -> Lines:
    """Lines closing along ``closing_angle``, centred every ``step`` px along the other axis."""
    d = np.array([np.cos(closing_angle), np.sin(closing_angle)])
    axis = np.array([-d[1], d[0]])
    s = (pts - centre) @ axis
    offsets = np.arange(np.ceil(s.min() / step) * step, s.max() + 1e-9, step)
    return centre + offsets[:, None] * axis, np.repeat(d[None, :], len(offsets), axis=0)


def pca_lines(region: Region, params: CandidateParams) -> Lines:
    """Grasps orthogonal to the major axis and to the minor axis, every ``pca_step_px``.

    The region's extent along each axis is taken from its contour, which bounds every pixel.
    """
    pts, c = region.contour.astype(np.float64), np.asarray(region.centroid)
    a = _axis_lines(pts, c, region.angle + np.pi / 2, params.pca_step_px)
    b = _axis_lines(pts, c, region.angle, params.pca_step_px)
    return np.vstack([a[0], b[0]]), np.vstack([a[1], b[1]])


def skeleton(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Medial ridge of a binary mask: pixels whose distance to the background is a local maximum.

    Like the thesis's thinning skeleton it runs midway between the contours; it need not be
    connected, since only its points and their local orientation are used.
    """
    padded = cv2.copyMakeBorder(mask.view(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 3)
    ridge = (dist >= cv2.dilate(dist, np.ones((3, 3), np.uint8))) & (dist >= 1.0)
    return np.asarray(ridge[1:-1, 1:-1], dtype=bool)


def skeleton_lines(region: Region, params: CandidateParams) -> Lines:
    """Grasps orthogonal to the local skeleton orientation (thesis eqs. 2.2-2.8).

    Centres are skeleton pixels thinned to one per ``skeleton_step_px`` cell; the orientation at
    each is the major axis of the skeleton pixels within ``skeleton_radius_px``.
    """
    vs, us = np.nonzero(skeleton(region.mask))
    if len(us) == 0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    pts = np.column_stack([us + region.bbox[0], vs + region.bbox[1]]).astype(np.float64)
    cells = np.floor(pts / params.skeleton_step_px).astype(np.int64)
    _, first = np.unique(cells[:, 0] * 1_000_003 + cells[:, 1], return_index=True)
    centres = pts[np.sort(first)]
    offsets = pts[None, :, :] - centres[:, None, :]  # (K, P, 2)
    near = ((offsets**2).sum(axis=2) <= params.skeleton_radius_px**2).astype(np.float64)  # (K, P)
    count = near.sum(axis=1)
    mean = (near[:, :, None] * offsets).sum(axis=1) / count[:, None]
    centred = (offsets - mean[:, None, :]) * near[:, :, None]
    sxx = (centred[:, :, 0] ** 2).sum(axis=1)
    syy = (centred[:, :, 1] ** 2).sum(axis=1)
    sxy = (centred[:, :, 0] * centred[:, :, 1]).sum(axis=1)
    theta = 0.5 * np.arctan2(2 * sxy, sxx - syy) + np.pi / 2
    theta = np.where(count >= 2, theta, region.angle + np.pi / 2)  # isolated pixel: across the body
    return centres, np.column_stack([np.cos(theta), np.sin(theta)])


def com_rotation_lines(region: Region, params: CandidateParams) -> Lines:
    """Grasps through the centre of mass every ``com_step_deg`` over 180 degrees, and through
    points ``com_offsets_px`` beside it (across each closing direction)."""
    angles = np.deg2rad(np.arange(0.0, 180.0, params.com_step_deg))
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    offsets = np.asarray(params.com_offsets_px, dtype=np.float64)
    perp = np.column_stack([-dirs[:, 1], dirs[:, 0]])
    centres = np.asarray(region.centroid)[None, None, :] + offsets[:, None, None] * perp[None, :, :]
    return centres.reshape(-1, 2), np.tile(dirs, (len(offsets), 1))


LINE_GENERATORS: dict[str, Callable[[Region, CandidateParams], Lines]] = {
    "pca": pca_lines,
    "skeleton": skeleton_lines,
    "com_rotation": com_rotation_lines,
}


def second_pass(params: CandidateParams) -> CandidateParams:
    """The generators' settings for the second pass: steps divided by ``second_pass_density``."""
    k = params.second_pass_density
    return params.model_copy(
        update={
            "pca_step_px": params.pca_step_px / k,
            "skeleton_step_px": params.skeleton_step_px / k,
            "com_step_deg": params.com_step_deg / k,
            "com_offsets_px": params.second_pass_com_offsets_px,
        }
    )


def frame_candidates(
    regions: list[Region],
    labels: npt.NDArray[np.int32],
    gripper: GripperGeometry,
    fx: float,
    params: CandidateParams,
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
    out.extend(line_candidates(with_lines, labels, gripper, fx, params, regions))
    return out


def line_candidates(
    regions: list[Region],
    labels: npt.NDArray[np.int32],
    gripper: GripperGeometry,
    fx: float,
    params: CandidateParams,
    frame_regions: list[Region],
) -> list[GraspRect]:
    """The configured line generators' checked grasps for ``regions``.

    ``labels`` and ``frame_regions`` are the whole frame's: every neighbour's top counts.
    """
    parts: list[tuple[Lines, Region, int]] = []
    for region in regions:
        for source, name in enumerate(LINE_SOURCES):
            if name in params.generators:
                parts.append((LINE_GENERATORS[name](region, params), region, source))
    parts = [p for p in parts if len(p[0][0])]
    if not parts:
        return []
    counts = [len(lines[0]) for lines, _, _ in parts]
    px_per_line = np.repeat([fx / r.top_depth for _, r, _ in parts], counts)
    batch = LineBatch(
        centres=np.vstack([lines[0] for lines, _, _ in parts]),
        dirs=np.vstack([lines[1] for lines, _, _ in parts]),
        labels=np.repeat([r.label for _, r, _ in parts], counts).astype(np.int32),
        sources=np.repeat([s for _, _, s in parts], counts).astype(np.int32),
        half_opening=np.maximum(2, np.rint(gripper.max_opening_m * px_per_line / 2)).astype(np.int64),
        margin=gripper.contact_margin_m * px_per_line,
        finger_width=gripper.finger_width_m * px_per_line,
        finger_thickness=gripper.finger_thickness_m * px_per_line,
    )
    xs = [r.bbox[0] for r in regions]
    ys = [r.bbox[1] for r in regions]
    window = (
        min(xs),
        min(ys),
        max(r.bbox[0] + r.bbox[2] for r in regions),
        max(r.bbox[1] + r.bbox[3] for r in regions),
    )
    normals = normal_field(labels, window, params.antipodal_sigma_px)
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
