"""From grasp lines to trimmed, collision-free, antipodal image grasps (thesis chapter 2.5).

A generator proposes lines (centre and closing direction) at the gripper's full opening. Each line
is sampled pixel by pixel against the frame's label image, vectorised over all lines of a region:

1. drop lines whose ends lie on the object (it is wider than the stroke there);
2. trim each end toward the object, leaving ``contact_margin`` between finger and object;
3. drop lines whose finger footprints touch another region;
4. antipodal check: the outer two contacts (where the line enters and leaves the object) must
   see the closing direction inside the friction cone of the surface normal there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from perception.types import GraspRect, Region

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LineSpec:
    """Sizes in pixels at the region's depth, and the friction cone."""

    half_opening_px: int
    margin_px: float
    finger_width_px: float
    finger_thickness_px: float
    cone_rad: float


def region_normals(region: Region, pad: int = 4) -> tuple[FloatArray, FloatArray, tuple[int, int]]:
    """Outward unit normal fields (gx, gy) of a region's smoothed mask and their image offset."""
    m = np.pad(region.mask.astype(np.float32), pad)
    smooth = cv2.GaussianBlur(m, (7, 7), 1.5)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    norm = np.hypot(gx, gy) + 1e-9
    x, y = region.bbox[:2]
    return -gx / norm, -gy / norm, (x - pad, y - pad)  # gradient points inward


def sample_pixels(
    image: npt.NDArray[Any], pts: FloatArray, outside: float
) -> tuple[npt.NDArray[Any], npt.NDArray[np.bool_]]:
    """Nearest-pixel values of ``image`` at ``pts`` (..., 2) [u, v], ``outside`` off the image.

    Returns the values (same dtype as ``image``) and where the points fall inside the image.
    """
    h, w = image.shape
    u = np.rint(pts[..., 0]).astype(np.int64)
    v = np.rint(pts[..., 1]).astype(np.int64)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    values = np.full(u.shape, outside, dtype=image.dtype)
    values[inside] = image[v[inside], u[inside]]
    return values, inside


def finger_samples(
    centres: FloatArray,
    dirs: FloatArray,
    half_open: FloatArray,
    thickness_px: FloatArray | float,
    width_px: FloatArray | float,
) -> FloatArray:
    """Sample points (N, 2, S, 2) covering both finger footprints, outward from the inner faces.

    ``thickness_px`` and ``width_px`` are scalars or (N,) arrays (each candidate's own scale).
    """
    n = len(centres)
    perp = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    a0, c0 = (g.ravel() for g in np.meshgrid(np.linspace(0.0, 1.0, 3), np.linspace(-0.5, 0.5, 5)))
    a = np.broadcast_to(np.asarray(thickness_px, dtype=float), (n,))[:, None] * a0[None, :]  # (N, S)
    c = np.broadcast_to(np.asarray(width_px, dtype=float), (n,))[:, None] * c0[None, :]
    out = []
    for sign in (-1.0, 1.0):
        face = centres + sign * dirs * half_open[:, None]
        pts = face[:, None, :] + sign * dirs[:, None, :] * a[:, :, None] + perp[:, None, :] * c[:, :, None]
        out.append(pts)
    return np.stack(out, axis=1)


def grasps_from_lines(
    centres: FloatArray,
    dirs: FloatArray,
    region: Region,
    labels: npt.NDArray[np.int32],
    normals: tuple[FloatArray, FloatArray, tuple[int, int]],
    spec: LineSpec,
    source: str,
) -> list[GraspRect]:
    """Trim, collision-check and antipodal-check lines (N, 2) through ``region``."""
    if len(centres) == 0:
        return []
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    t = np.arange(-spec.half_opening_px, spec.half_opening_px + 1, dtype=np.float64)
    pts = centres[:, None, :] + t[None, :, None] * dirs[:, None, :]  # (N, L, 2)
    values, _ = sample_pixels(labels, pts, 0)
    own = values == region.label
    keep = own.any(axis=1) & ~own[:, 0] & ~own[:, -1]
    if not keep.any():
        return []
    centres, dirs, own, pts = centres[keep], dirs[keep], own[keep], pts[keep]
    first = own.argmax(axis=1)
    last = own.shape[1] - 1 - own[:, ::-1].argmax(axis=1)
    n = np.arange(len(first))
    entry, exit_ = pts[n, first], pts[n, last]
    # Trimmed fingers: inner faces a margin outside the outer contacts.
    inner = (last - first) / 2.0 + 0.5 + spec.margin_px
    mid = (entry + exit_) / 2.0
    samples = finger_samples(mid, dirs, inner, spec.finger_thickness_px, spec.finger_width_px)
    hit, _ = sample_pixels(labels, samples, 0)
    clear = ~((hit != 0) & (hit != region.label)).reshape(len(mid), -1).any(axis=1)
    gx, gy, (ox, oy) = normals
    antipodal = np.ones(len(mid), dtype=bool)
    cos_cone = np.cos(spec.cone_rad)
    for contact, sign in ((entry, -1.0), (exit_, 1.0)):
        u = np.clip(np.rint(contact[:, 0] - ox).astype(int), 0, gx.shape[1] - 1)
        v = np.clip(np.rint(contact[:, 1] - oy).astype(int), 0, gx.shape[0] - 1)
        normal = np.stack([gx[v, u], gy[v, u]], axis=1)
        antipodal &= (normal * (sign * dirs)).sum(axis=1) >= cos_cone
    ok = clear & antipodal
    angles = np.arctan2(dirs[:, 1], dirs[:, 0]) % np.pi
    return [
        GraspRect(
            (float(mid[i, 0]), float(mid[i, 1])),
            float(angles[i]),
            float(2 * inner[i]),
            spec.finger_width_px,
            source,
            region.label,
        )
        for i in np.nonzero(ok)[0]
    ]
