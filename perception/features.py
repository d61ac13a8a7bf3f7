"""Seed 000's grasp patches: RGB, depth and surface normals under each candidate rectangle.

For every candidate the image is sampled on a grid aligned with the rectangle — x along the
closing direction, spanning the opening plus both fingers; y across it, spanning the same length
(1.25 x the opening: a square patch, as the seed's 24 x 24 crop of its rectangle, at its 28 x 28
network input) — in
one ``cv2.remap`` for all candidates of a frame. Channels:

- R, G, B in [0, 1];
- depth relative to the candidate's object top [m] (so the patch does not depend on how far the
  camera is), NaN (no reading) as 0;
- the surface normal from the depth image's gradient (unit length), its x and y turned into the
  patch's axes (x along the closing direction) so a patch means the same whatever the grasp's
  angle in the image.

``standardise`` applies per-channel statistics stored beside the network's weights.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from core import RGBDFrame
from perception.types import GraspRect, Region

PATCH = 28
CHANNELS = 7
SIDE_PER_OPENING = 1.25  # the patch spans the opening and the fingers' width on each side
FloatArray = npt.NDArray[np.float32]


def _grids(rects: list[GraspRect]) -> tuple[FloatArray, FloatArray]:
    """(N * PATCH, PATCH) sampling maps for cv2.remap: candidate i fills rows i*PATCH..."""
    t = (np.arange(PATCH, dtype=np.float32) + 0.5) / PATCH - 0.5  # -0.5..0.5
    gx, gy = np.meshgrid(t, t)  # x along the closing direction
    map_x = np.empty((len(rects) * PATCH, PATCH), np.float32)
    map_y = np.empty_like(map_x)
    for i, r in enumerate(rects):
        side = SIDE_PER_OPENING * r.opening
        c, s = np.cos(r.angle), np.sin(r.angle)
        u = r.center[0] + side * (gx * c - gy * s)
        v = r.center[1] + side * (gx * s + gy * c)
        map_x[i * PATCH : (i + 1) * PATCH] = u
        map_y[i * PATCH : (i + 1) * PATCH] = v
    return map_x, map_y


def grasp_patches(frame: RGBDFrame, rects: list[GraspRect], regions: dict[int, Region]) -> FloatArray:
    """(N, 7, 28, 28) patches of every candidate of ``frame``, before standardisation."""
    if not rects:
        return np.zeros((0, CHANNELS, PATCH, PATCH), np.float32)
    map_x, map_y = _grids(rects)
    rgb = cv2.remap(frame.rgb, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    n = len(rects)
    # Depth at the samples and one pixel either side of them: the normals come from those
    # central differences, so nothing is computed over the whole frame.
    depth = np.where(np.isfinite(frame.depth), frame.depth, 0.0).astype(np.float32)

    def at(du: float, dv: float) -> FloatArray:
        sampled = cv2.remap(depth, map_x + du, map_y + dv, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        return np.asarray(sampled, dtype=np.float32)

    d, left, right, up, down = at(0, 0), at(-1, 0), at(1, 0), at(0, -1), at(0, 1)
    valid = (left > 0) & (right > 0) & (up > 0) & (down > 0) & (d > 0)
    scale = np.where(valid, frame.intrinsics.fx / np.maximum(d, 1e-3), 0.0)  # px per metre
    gx = (right - left) * 0.5 * scale
    gy = (down - up) * 0.5 * scale
    norm = np.sqrt(gx * gx + gy * gy + 1.0)
    normals = np.stack([gx / norm, gy / norm, -1.0 / norm], axis=2).astype(np.float32)
    top = np.array([regions[r.region].top_depth for r in rects], np.float32)
    d = d.reshape(n, PATCH, PATCH)
    rel = np.where(d > 0, d - top[:, None, None], 0.0)
    out = np.empty((n, CHANNELS, PATCH, PATCH), np.float32)
    out[:, 0:3] = rgb.reshape(n, PATCH, PATCH, 3).transpose(0, 3, 1, 2) / np.float32(255.0)
    out[:, 3] = rel
    nrm = normals.reshape(n, PATCH, PATCH, 3).transpose(0, 3, 1, 2)
    # Normals in the patch's own axes (x along the closing direction), as the pixels are.
    c = np.cos([r.angle for r in rects]).astype(np.float32)[:, None, None]
    s = np.sin([r.angle for r in rects]).astype(np.float32)[:, None, None]
    out[:, 4] = c * nrm[:, 0] + s * nrm[:, 1]
    out[:, 5] = -s * nrm[:, 0] + c * nrm[:, 1]
    out[:, 6] = nrm[:, 2]
    return out


def standardise(patches: FloatArray, mean: FloatArray, std: FloatArray) -> FloatArray:
    """Per-channel ``(x - mean) / std``; mean and std have shape (7,)."""
    return ((patches - mean[None, :, None, None]) / std[None, :, None, None]).astype(np.float32)
