"""Rotated rectangles: corners, exact intersection over union, non-maximum suppression and the
seeds' rectangle metric.

A rectangle is a row ``(cx, cy, w, h, theta)`` [px, px, px, px, rad]: centre, extent along the
closing direction (the opening, finger to finger), extent across it (the fingers' width), and the
closing direction's angle in the image. Seed 003 writes it ``G = (x, y, w, h, theta)``; a grasp
rectangle and its half turn are the same grasp, so angles compare modulo pi.

The intersection of two convex quadrilaterals is found exactly, vectorised over pairs: its
vertices are the corners of each inside the other and the crossings of their edges; sorted by
angle about their mean, the shoelace formula gives the area.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
EPS = 1e-9
RECT_IOU = 0.25  # the seeds' rectangle metric: Jaccard index above this ...
RECT_ANGLE_DEG = 30.0  # ... and orientation error below this [deg]


def as_rects(rects: npt.ArrayLike) -> FloatArray:
    """``rects`` as an (N, 5) float array (one row is accepted as well)."""
    out = np.asarray(rects, dtype=np.float64)
    if out.ndim == 1:
        out = out[None, :]
    if out.ndim != 2 or out.shape[1] != 5:
        raise ValueError(f"rectangles must be (N, 5) (cx, cy, w, h, theta), got {out.shape}")
    return out


def corners(rects: npt.ArrayLike) -> FloatArray:
    """(N, 4, 2) the corners, counter-clockwise in the (x, y) axes of the rows' coordinates."""
    r = as_rects(rects)
    d = np.stack([np.cos(r[:, 4]), np.sin(r[:, 4])], axis=1)  # along the closing direction
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)  # across it: d turned by +90 degrees
    half_w, half_h = r[:, 2:3] / 2, r[:, 3:4] / 2
    c = r[:, :2]
    return np.stack(
        [
            c + half_w * d + half_h * n,
            c - half_w * d + half_h * n,
            c - half_w * d - half_h * n,
            c + half_w * d - half_h * n,
        ],
        axis=1,
    )


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _inside(points: FloatArray, quad: FloatArray) -> npt.NDArray[np.bool_]:
    """(N, P) whether each of ``points`` (N, P, 2) lies in the counter-clockwise ``quad`` (N, 4, 2)."""
    edges = np.roll(quad, -1, axis=1) - quad  # (N, 4, 2)
    rel = points[:, :, None, :] - quad[:, None, :, :]  # (N, P, 4, 2)
    scale = np.maximum(np.abs(edges).max(axis=(1, 2)), 1.0)[:, None, None]
    out: npt.NDArray[np.bool_] = (_cross(edges[:, None, :, :], rel) >= -EPS * scale * scale).all(axis=-1)
    return out


def intersection_area(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """(N,) area shared by rectangles ``a[i]`` and ``b[i]`` (rows broadcast: one against many)."""
    ra, rb = np.broadcast_arrays(as_rects(a), as_rects(b))
    if len(ra) == 0:
        return np.zeros(0)
    qa, qb = corners(ra), corners(rb)
    # Edge crossings: edge i of a (p + t r) against edge j of b (q + s u), 0 <= t, s <= 1.
    p, r = qa[:, :, None, :], (np.roll(qa, -1, axis=1) - qa)[:, :, None, :]
    q, u = qb[:, None, :, :], (np.roll(qb, -1, axis=1) - qb)[:, None, :, :]
    denom = _cross(r, u)  # (N, 4, 4)
    parallel = np.abs(denom) < EPS
    safe = np.where(parallel, 1.0, denom)
    t = _cross(q - p, u) / safe
    s = _cross(q - p, r) / safe
    crossing = ~parallel & (t >= -EPS) & (t <= 1 + EPS) & (s >= -EPS) & (s <= 1 + EPS)
    hits = (p + t[..., None] * r).reshape(len(ra), 16, 2)
    points = np.concatenate([qa, qb, hits], axis=1)  # (N, 24, 2)
    valid = np.concatenate([_inside(qa, qb), _inside(qb, qa), crossing.reshape(len(ra), 16)], axis=1)
    count = valid.sum(axis=1)
    mean = (points * valid[..., None]).sum(axis=1) / np.maximum(count, 1)[:, None]
    angle = np.arctan2(points[..., 1] - mean[:, None, 1], points[..., 0] - mean[:, None, 0])
    order = np.argsort(np.where(valid, angle, np.inf), axis=1, kind="stable")
    ordered = np.take_along_axis(points, order[..., None], axis=1)
    ranked_valid = np.take_along_axis(valid, order, axis=1)
    ordered = np.where(ranked_valid[..., None], ordered, ordered[:, :1, :])  # unused slots: the first vertex
    area = 0.5 * np.abs(_cross(ordered, np.roll(ordered, -1, axis=1)).sum(axis=1))
    out: FloatArray = np.where(count >= 3, area, 0.0)
    return out


def iou(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """(N,) intersection over union of ``a[i]`` and ``b[i]`` (rows broadcast)."""
    ra, rb = np.broadcast_arrays(as_rects(a), as_rects(b))
    inter = intersection_area(ra, rb)
    union = ra[:, 2] * ra[:, 3] + rb[:, 2] * rb[:, 3] - inter
    out: FloatArray = np.where(union > EPS, inter / np.maximum(union, EPS), 0.0)
    return out


def pairwise_iou(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """(N, M) intersection over union of every ``a`` with every ``b``."""
    ra, rb = as_rects(a), as_rects(b)
    if len(ra) == 0 or len(rb) == 0:
        return np.zeros((len(ra), len(rb)))
    return iou(np.repeat(ra, len(rb), axis=0), np.tile(rb, (len(ra), 1))).reshape(len(ra), len(rb))


def angle_error(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """|a - b| modulo pi, in [0, pi/2] [rad]: a grasp and its half turn are one grasp."""
    d = np.mod(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64), np.pi)
    out: FloatArray = np.minimum(d, np.pi - d)
    return out


def nms(
    rects: npt.ArrayLike, scores: Sequence[float] | FloatArray, threshold: float, limit: int | None = None
) -> IntArray:
    """Indices of the rectangles greedy non-maximum suppression keeps, best score first: each
    kept one removes the rest that overlap it by more than ``threshold`` (IoU); ``limit`` stops
    after that many kept."""
    r = as_rects(rects) if len(np.asarray(rects)) else np.zeros((0, 5))
    order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")
    keep: list[int] = []
    while len(order) and (limit is None or len(keep) < limit):
        best, rest = int(order[0]), order[1:]
        keep.append(best)
        if len(rest):
            rest = rest[iou(r[best], r[rest]) <= threshold]
        order = rest
    return np.array(keep, dtype=np.int64)


def matches(
    predicted: npt.ArrayLike,
    truth: npt.ArrayLike,
    min_iou: float = RECT_IOU,
    max_angle_deg: float = RECT_ANGLE_DEG,
) -> npt.NDArray[np.bool_]:
    """(N,) whether each predicted rectangle meets the rectangle metric against any of ``truth``
    (IoU > ``min_iou`` and angle error < ``max_angle_deg``), as seeds 003 and 004 score."""
    p, t = as_rects(predicted), np.asarray(truth, dtype=np.float64).reshape(-1, 5)
    if len(p) == 0 or len(t) == 0:
        return np.zeros(len(p), dtype=bool)
    close = angle_error(p[:, None, 4], t[None, :, 4]) < np.deg2rad(max_angle_deg)
    out: npt.NDArray[np.bool_] = (close & (pairwise_iou(p, t) > min_iou)).any(axis=1)
    return out
