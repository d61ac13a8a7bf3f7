"""The gap drag's geometry: slides along an object's axes that make room for a finger on each side."""

from __future__ import annotations

import numpy as np
import pytest

from perception.room import finger_room_slides, principal_axes, room_ahead

LO, HI = np.array([0.0, 0.0]), np.array([0.4, 0.3])  # the bin's inner rectangle [m]
ROOM = 0.021  # a 12 mm finger, 6 mm off the object, 3 mm to spare [m]


def box_points(cx: float, cy: float, sx: float, sy: float) -> np.ndarray:
    """(N, 2) points about every 2 mm, edges included, over a box's footprint centred at (cx, cy),
    sizes sx x sy [m]."""
    along_x = np.linspace(-sx / 2, sx / 2, round(sx / 0.002) + 1)
    along_y = np.linspace(-sy / 2, sy / 2, round(sy / 0.002) + 1)
    xs, ys = np.meshgrid(along_x, along_y)
    return np.column_stack([xs.ravel() + cx, ys.ravel() + cy])


def slides(xy: np.ndarray, obstacles: np.ndarray, max_span: float = 0.08) -> list:
    return finger_room_slides(xy, obstacles, LO, HI, ROOM, max_span, 0.015, 0.04)


def test_principal_axes_put_the_longest_first() -> None:
    axes = principal_axes(box_points(0.2, 0.15, 0.055, 0.04))
    assert abs(axes[0] @ [1.0, 0.0]) == pytest.approx(1.0, abs=1e-6)
    assert abs(axes[1] @ [0.0, 1.0]) == pytest.approx(1.0, abs=1e-6)


def test_room_ahead_stops_at_the_neighbour_in_the_swath_and_at_the_wall() -> None:
    box = box_points(0.2, 0.15, 0.055, 0.04)
    neighbour = box_points(0.2 + 0.055 + 0.012, 0.15, 0.055, 0.04)
    assert room_ahead(box, np.array([1.0, 0.0]), neighbour, LO, HI) == pytest.approx(0.012, abs=1e-6)
    assert room_ahead(box, np.array([-1.0, 0.0]), neighbour, LO, HI) == pytest.approx(0.2 - 0.0275, abs=1e-6)


def test_a_box_12_mm_from_its_neighbour_slides_away_until_a_finger_fits_between() -> None:
    """Neighbours 12 mm away at +x and at +y and -y (a row of a packed tray), free at -x."""
    box = box_points(0.2, 0.15, 0.055, 0.04)
    others = np.concatenate(
        [
            box_points(0.2 + 0.067, 0.15, 0.055, 0.04),
            box_points(0.2, 0.15 + 0.052, 0.055, 0.04),
            box_points(0.2, 0.15 - 0.052, 0.055, 0.04),
        ]
    )
    (slide,) = slides(box, others)  # along y both sides are 12 mm: no slide opens both
    assert slide.d == pytest.approx([-1.0, 0.0], abs=1e-6)
    assert slide.distance == pytest.approx(0.04)  # centring would take it further: a drag's length
    assert slide.room_before == pytest.approx(0.012, abs=1e-6)
    assert slide.room_after >= ROOM


def test_no_slide_where_a_finger_fits_already_or_the_room_is_too_small_or_the_grasp_too_wide() -> None:
    box = box_points(0.2, 0.15, 0.055, 0.04)
    assert slides(box, np.zeros((0, 2))) == []  # free on every side
    # Two neighbours 12 mm away on both sides along x and y: 24 mm in all, 42 mm wanted.
    hemmed = np.concatenate(
        [
            box_points(0.2 + sx * 0.067, 0.15 + sy * 0.052, 0.055, 0.04)
            for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1))
        ]
    )
    assert slides(box, hemmed) == []
    # The neighbour at +x only, but the fingers cannot span the box along x or y.
    assert slides(box, box_points(0.2 + 0.067, 0.15, 0.055, 0.04), max_span=0.03) == []
