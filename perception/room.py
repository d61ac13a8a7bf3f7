"""How much room an object has on the bin's floor, and the slides that would make room for a finger.

Points are world xy [m]: the object's (its visible top and sides, above push height) and its
neighbours'; the walls are the bin's inner rectangle ``lo``-``hi``.

- :func:`room_ahead` — how far the object can slide along a heading before it meets a wall or a
  neighbour in its swath (what free-space pushes and drags are sized by);
- :func:`finger_room_slides` — the **gap drag**'s geometry: an object hemmed in along one of its
  axes (a gap too narrow for a finger on one side, so no grasp can close along that axis) but
  with room for both fingers along it in all, slid along the axis until each side has a finger's
  room. The packed boxes of a tray are the case: 8-16 mm between neighbours, 18 mm or more
  wanted beside a box for a 12 mm finger, and a hole or a removed box's place beside some.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
MAX_POINTS = 256  # point sets are thinned to this many for pairwise distances


def thin_points(points: FloatArray) -> FloatArray:
    """At most ``MAX_POINTS`` of ``points``, evenly through the array (deterministic)."""
    if len(points) <= MAX_POINTS:
        return points
    return points[np.linspace(0, len(points) - 1, MAX_POINTS).astype(int)]


def room_ahead(
    xy: FloatArray, d: FloatArray, obstacles_xy: FloatArray, lo: FloatArray, hi: FloatArray
) -> float:
    """How far [m] the object of points ``xy`` (N, 2) can slide along the unit heading ``d``
    before it meets a wall it moves towards or a neighbour's point in its swath."""
    room = np.inf
    for axis in (0, 1):
        if abs(d[axis]) < 1e-6:
            continue  # sliding along these walls
        if d[axis] > 0:
            room = min(room, (hi[axis] - float(xy[:, axis].max())) / d[axis])
        else:
            room = min(room, (lo[axis] - float(xy[:, axis].min())) / d[axis])
    if len(obstacles_xy):
        across = np.array([-d[1], d[0]])
        lateral, side = xy @ across, obstacles_xy @ across
        lead = float((xy @ d).max())
        ahead = obstacles_xy[
            (side >= lateral.min()) & (side <= lateral.max()) & (obstacles_xy @ d > lead - 1e-3)
        ]
        if len(ahead):
            room = min(room, float((ahead @ d).min()) - lead)
    return max(float(room), 0.0)


def principal_axes(xy: FloatArray) -> FloatArray:
    """(2, 2) the unit axes of the point set ``xy`` (N, 2), the longest first (rows)."""
    centred = xy - xy.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return np.asarray(vectors[:, ::-1].T)


@dataclass(frozen=True)
class Slide:
    """A slide along ``d`` (2,) by ``distance`` [m] that leaves ``room_after`` [m] on the
    tighter side of the object along that axis (``room_before`` before it)."""

    d: FloatArray
    distance: float
    room_before: float
    room_after: float


def finger_room_slides(
    xy: FloatArray,
    obstacles_xy: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    finger_room_m: float,
    max_span_m: float,
    min_slide_m: float,
    max_slide_m: float,
) -> list[Slide]:
    """Slides of the object ``xy`` (N, 2) along its principal axes that give each of its sides
    along the axis at least ``finger_room_m`` [m] of room, where one side has less today.

    An axis counts only where a grasp could close along it (the object's span there at most
    ``max_span_m``) and where the room on both sides together allows it; the slide centres the
    object in that room, from ``min_slide_m`` up to ``max_slide_m`` [m]. Tightest first.
    """
    out = []
    for axis in principal_axes(xy):
        along = xy @ axis
        if float(along.max() - along.min()) > max_span_m:
            continue
        ahead = room_ahead(xy, axis, obstacles_xy, lo, hi)
        behind = room_ahead(xy, -axis, obstacles_xy, lo, hi)
        if min(ahead, behind) >= finger_room_m:
            continue  # a finger fits on both sides already: something else stops its grasps
        # Slide along +axis by s (negative: along -axis): behind + s and ahead - s each at least
        # the finger's room, the object centred between them where it can be.
        low, high = finger_room_m - behind, ahead - finger_room_m
        if low > high:
            continue
        centred = float(np.clip((ahead - behind) / 2, low, high))
        s = float(np.copysign(np.clip(abs(centred), min_slide_m, max_slide_m), centred))
        if not low - 1e-9 <= s <= high + 1e-9:
            continue  # too short to be worth the motion, or longer than a drag goes
        distance = abs(s)
        after = min(behind + s, ahead - s)
        d = axis if s >= 0 else -axis
        out.append(Slide(np.asarray(d, dtype=float), distance, min(ahead, behind), after))
    return sorted(out, key=lambda s: s.room_before)
