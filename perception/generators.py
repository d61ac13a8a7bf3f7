"""The thesis's analytic line generators (chapter 2.4), for all regions of a frame at once.

Each generator returns :class:`FrameLines`: the centre and unit closing direction of every line
and the index (into the regions it was given) of the region it belongs to, one region's lines
together, regions in the order given. Working on every region in one set of NumPy calls keeps
the cost of a frame nearly flat in the number of objects: per region, each of the dozen-odd small
array calls a generator makes costs microseconds of overhead, which for eight objects was most
of the generators' time.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from perception.types import Region

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
KERNEL_3X3 = np.ones((3, 3), np.uint8)
ONE = np.array([1.0])  # a scalar to OpenCV: the ridge starts one pixel inside the mask
CELL_KEY = 1_000_003  # > any pixel coordinate: (region, cell u, cell v) packed into one int64


@dataclass(frozen=True)
class FrameLines:
    """Candidate lines of a frame's regions.

    Attributes:
        centres: (N, 2) [px]. dirs: (N, 2) unit closing directions.
        region: (N,) index of each line's region in the list the generator was given.
    """

    centres: FloatArray
    dirs: FloatArray
    region: IntArray

    @staticmethod
    def empty() -> FrameLines:
        return FrameLines(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.intp))


def _unit(angles: FloatArray) -> FloatArray:
    """(..., 2) unit vectors at ``angles`` [rad]."""
    return np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def _runs(starts: FloatArray, counts: IntArray, step: float) -> tuple[IntArray, FloatArray]:
    """For groups of ``counts`` evenly spaced values from ``starts`` ``step`` apart: each value's
    group and the value, groups one after the other (a vectorised ``np.arange`` per group)."""
    group = np.repeat(np.arange(len(counts)), counts)
    first_of_group = np.cumsum(counts) - counts
    index = np.arange(len(group)) - first_of_group[group]
    return group, starts[group] + index * step


def pca_lines(regions: list[Region], step_px: float) -> FrameLines:
    """Grasps orthogonal to each region's major axis, then to its minor axis, every ``step_px``.

    A region's extent along each axis is taken from its contour, which bounds every pixel; its
    lines are centred at multiples of ``step_px`` from the centroid.
    """
    if not regions:
        return FrameLines.empty()
    lengths = np.array([len(r.contour) for r in regions])
    owner = np.repeat(np.arange(len(regions)), lengths)
    pts = np.concatenate([r.contour for r in regions]).astype(np.float64)  # (P, 2)
    centroid = np.array([r.centroid for r in regions])  # (R, 2)
    angle = np.array([r.angle for r in regions])
    closing = _unit(np.stack([angle + np.pi / 2, angle], axis=1))  # (R, 2 axes, 2)
    along = np.stack([-closing[..., 1], closing[..., 0]], axis=-1)  # centres move across the closing
    rel = pts - centroid[owner]
    s = np.einsum("pk,pak->pa", rel, along[owner])  # (P, 2): each contour point on both axes
    starts = np.cumsum(lengths) - lengths
    low = np.ceil(np.minimum.reduceat(s, starts, axis=0) / step_px) * step_px  # (R, 2)
    high = np.maximum.reduceat(s, starts, axis=0)
    counts = np.maximum(0, np.ceil((high + 1e-9 - low) / step_px)).astype(np.intp)
    group, offset = _runs(low.ravel(), counts.ravel(), step_px)  # group = 2 * region + axis
    centres = centroid[group // 2] + offset[:, None] * along.reshape(-1, 2)[group]
    return FrameLines(centres, closing.reshape(-1, 2)[group], group // 2)


def skeleton_points(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.int32]:
    """Medial ridge of a binary mask: pixels whose distance to the background is a local maximum,
    as (u, v) [px] in ``mask``'s coordinates, (P, 2), row by row.

    Like the thesis's thinning skeleton it runs midway between the contours; it need not be
    connected, since only its points and their local orientation are used. OpenCV throughout
    (compares and findNonZero): NumPy's boolean ops and nonzero cost twice as much on these
    small crops.
    """
    padded = cv2.copyMakeBorder(mask.view(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 3)
    ridge = cv2.bitwise_and(
        cv2.compare(dist, cv2.dilate(dist, KERNEL_3X3), cv2.CMP_GE), cv2.compare(dist, ONE, cv2.CMP_GE)
    )
    points = cv2.findNonZero(ridge)
    if points is None:
        return np.zeros((0, 2), np.int32)
    return np.asarray(points, dtype=np.int32).reshape(-1, 2) - 1  # the border pixel is never a ridge


@functools.cache
def _disk(radius_px: float) -> tuple[IntArray, IntArray, FloatArray]:
    """Pixel offsets (du, dv), each (D,), within ``radius_px`` of a pixel, itself included, and
    their monomials (D, 5): du, dv, du^2, dv^2, du dv."""
    reach = int(radius_px)
    dv, du = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    inside = du**2 + dv**2 <= radius_px**2
    du, dv = du[inside], dv[inside]
    monomials = np.column_stack([du, dv, du * du, dv * dv, du * dv]).astype(np.float64)
    for shared in (du, dv, monomials):  # cached: every caller gets these same arrays
        shared.flags.writeable = False
    return du, dv, monomials


def skeleton_lines(regions: list[Region], step_px: float, radius_px: float) -> FrameLines:
    """Grasps orthogonal to the local skeleton orientation (thesis eqs. 2.2-2.8).

    Centres are skeleton pixels thinned to one per ``step_px`` cell; the orientation at each is
    the major axis of its region's skeleton pixels within ``radius_px``, read from a label image
    of every region's skeleton around each centre (a fixed disk, whatever the skeleton's size).
    """
    ridges = [skeleton_points(region.mask) + np.array(region.bbox[:2], np.int32) for region in regions]
    if not regions or not sum(len(r) for r in ridges):
        return FrameLines.empty()
    uv = np.concatenate(ridges).astype(np.intp)
    u, v = uv[:, 0], uv[:, 1]
    owner = np.repeat(np.arange(len(regions)), [len(r) for r in ridges])
    cell_u, cell_v = (np.floor(w / step_px).astype(np.int64) for w in (u, v))
    _, first = np.unique((owner * CELL_KEY + cell_u) * CELL_KEY + cell_v, return_index=True)
    first.sort()  # one region's centres together, in the skeleton's scan order
    cu, cv, c_owner = u[first], v[first], owner[first]
    # Every region's skeleton in one label image (regions' pixels are disjoint), padded by the
    # radius so each centre's disk can be read without bounds checks.
    reach = int(radius_px)
    x0, y0 = int(u.min()) - reach, int(v.min()) - reach
    image = np.full((int(v.max()) - y0 + reach + 1, int(u.max()) - x0 + reach + 1), -1, np.intp)
    image[v - y0, u - x0] = owner
    du, dv, monomials = _disk(radius_px)
    near = image[(cv - y0)[:, None] + dv, (cu - x0)[:, None] + du] == c_owner[:, None]  # (K, D)
    # Second moments of each centre's neighbours from their sums: one (K, D) x (D, 5) product.
    sums = near.astype(np.float64) @ monomials
    count = near.sum(axis=1)
    mean_u, mean_v = sums[:, 0] / count, sums[:, 1] / count
    sxx = sums[:, 2] - count * mean_u**2
    syy = sums[:, 3] - count * mean_v**2
    sxy = sums[:, 4] - count * mean_u * mean_v
    theta = 0.5 * np.arctan2(2 * sxy, sxx - syy) + np.pi / 2
    across = np.array([r.angle for r in regions])[c_owner] + np.pi / 2  # isolated pixel: across the body
    theta = np.where(count >= 2, theta, across)
    return FrameLines(np.column_stack([cu, cv]).astype(np.float64), _unit(theta), c_owner)


def com_rotation_lines(regions: list[Region], step_deg: float, offsets_px: tuple[float, ...]) -> FrameLines:
    """Grasps through each centre of mass every ``step_deg`` over 180 degrees, and through points
    ``offsets_px`` beside it (across each closing direction); per region offset by offset."""
    if not regions:
        return FrameLines.empty()
    dirs = _unit(np.deg2rad(np.arange(0.0, 180.0, step_deg)))  # (A, 2)
    perp = np.column_stack([-dirs[:, 1], dirs[:, 0]])
    offsets = np.asarray(offsets_px, dtype=np.float64)
    centroid = np.array([r.centroid for r in regions])
    # (R, O, A, 2): region, offset, angle
    centres = centroid[:, None, None, :] + offsets[None, :, None, None] * perp[None, None, :, :]
    per_region = len(offsets) * len(dirs)
    return FrameLines(
        centres.reshape(-1, 2),
        np.tile(dirs, (len(regions) * len(offsets), 1)),
        np.repeat(np.arange(len(regions)), per_region),
    )
