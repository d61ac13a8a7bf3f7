"""Candidate grasp generators, selectable and combinable from config.

``mip`` is seed 000's Algorithm 1 (:mod:`perception.mip`). ``pca``, ``skeleton`` and
``com_rotation`` are the thesis's analytic generators (chapter 2.4); their lines go through
trimming, the other-object check and the antipodal check of :mod:`perception.lines`.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import Field

from drivers.params import StrictParams
from perception.lines import LineSpec, grasps_from_lines, region_normals
from perception.mip import mip_grasps
from perception.types import GraspRect, Region

FloatArray = npt.NDArray[np.float64]
Generator = Literal["mip", "pca", "skeleton", "com_rotation"]
GENERATORS: tuple[Generator, ...] = ("mip", "pca", "skeleton", "com_rotation")


class CandidateParams(StrictParams):
    generators: tuple[Generator, ...] = GENERATORS
    pca_step_px: float = Field(8.0, gt=0.0, description="spacing of PCA grasps along an axis [px]")
    skeleton_step_px: float = Field(8.0, gt=0.0, description="spacing of skeleton grasp centres [px]")
    skeleton_radius_px: float = Field(6.0, gt=0.0, description="r of the local skeleton orientation [px]")
    com_step_deg: float = Field(15.0, gt=0.0, le=90.0, description="theta_rot_step [deg]")
    friction_cone_deg: float = Field(15.0, ge=0.0, le=45.0, description="arctan(mu), mu = 0.3 -> 15 deg")


def _axis_lines(region: Region, closing_angle: float, step: float) -> tuple[FloatArray, FloatArray]:
    """Lines closing along ``closing_angle``, centred every ``step`` px along the other axis."""
    vs, us = np.nonzero(region.mask)
    pts = np.column_stack([us + region.bbox[0], vs + region.bbox[1]]).astype(np.float64)
    c = np.asarray(region.centroid)
    d = np.array([np.cos(closing_angle), np.sin(closing_angle)])
    axis = np.array([-d[1], d[0]])
    s = (pts - c) @ axis
    offsets = np.arange(np.ceil(s.min() / step) * step, s.max() + 1e-9, step)
    centres = c + offsets[:, None] * axis
    return centres, np.repeat(d[None, :], len(centres), axis=0)


def pca_lines(region: Region, params: CandidateParams) -> tuple[FloatArray, FloatArray]:
    """Grasps orthogonal to the major axis and to the minor axis, every ``pca_step_px``."""
    across_major = _axis_lines(region, region.angle + np.pi / 2, params.pca_step_px)
    across_minor = _axis_lines(region, region.angle, params.pca_step_px)
    return np.vstack([across_major[0], across_minor[0]]), np.vstack([across_major[1], across_minor[1]])


def skeleton(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Morphological (Lantuejoul) skeleton of a binary mask."""
    img = np.pad(mask.astype(np.uint8), 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    skel = np.zeros_like(img)
    while img.any():
        eroded = np.asarray(cv2.erode(img, kernel), dtype=np.uint8)
        opened = np.asarray(cv2.dilate(eroded, kernel), dtype=np.uint8)
        skel |= img & (1 - opened)
        img = eroded
    return skel[1:-1, 1:-1].astype(bool)


def skeleton_lines(region: Region, params: CandidateParams) -> tuple[FloatArray, FloatArray]:
    """Grasps orthogonal to the local skeleton orientation (thesis eqs. 2.2-2.8)."""
    vs, us = np.nonzero(skeleton(region.mask))
    if len(us) == 0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    pts = np.column_stack([us + region.bbox[0], vs + region.bbox[1]]).astype(np.float64)
    cells = np.floor(pts / params.skeleton_step_px).astype(np.int64)
    _, first = np.unique(cells, axis=0, return_index=True)
    centres = pts[np.sort(first)]
    r2 = params.skeleton_radius_px**2
    dirs = []
    for q in centres:
        near = pts[((pts - q) ** 2).sum(axis=1) <= r2]
        if len(near) < 2:
            dirs.append([np.cos(region.angle + np.pi / 2), np.sin(region.angle + np.pi / 2)])
            continue
        centred = near - near.mean(axis=0)
        cov = centred.T @ centred
        theta = 0.5 * np.arctan2(2 * cov[0, 1], cov[0, 0] - cov[1, 1]) + np.pi / 2
        dirs.append([np.cos(theta), np.sin(theta)])
    return centres, np.asarray(dirs)


def com_rotation_lines(region: Region, params: CandidateParams) -> tuple[FloatArray, FloatArray]:
    """Grasps through the centre of mass every ``com_step_deg`` over 180 degrees."""
    angles = np.deg2rad(np.arange(0.0, 180.0, params.com_step_deg))
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    return np.repeat(np.asarray(region.centroid)[None, :], len(angles), axis=0), dirs


LINE_GENERATORS = {"pca": pca_lines, "skeleton": skeleton_lines, "com_rotation": com_rotation_lines}


def region_candidates(
    region: Region,
    labels: npt.NDArray[np.int32],
    spec: LineSpec,
    params: CandidateParams,
) -> list[GraspRect]:
    """Every configured generator's candidates for one region."""
    out: list[GraspRect] = []
    normals = None
    for name in params.generators:
        if name == "mip":
            out.extend(mip_grasps(region, spec.finger_width_px))
            continue
        if normals is None:
            normals = region_normals(region)
        centres, dirs = LINE_GENERATORS[name](region, params)
        out.extend(grasps_from_lines(centres, dirs, region, labels, normals, spec, name))
    return out
