"""Rotated rectangles against hand-worked cases: IoU, non-maximum suppression, the rectangle metric,
and the maps between frame, window and crop pixels."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.rgd import Window, crop_transform, map_rects
from perception.rotated import angle_error, corners, intersection_area, iou, matches, nms, pairwise_iou

SQUARE = (0.0, 0.0, 1.0, 1.0, 0.0)


def test_iou_of_hand_worked_pairs() -> None:
    cases = [
        (SQUARE, SQUARE, 1.0),
        (SQUARE, (0.5, 0.0, 1.0, 1.0, 0.0), 1.0 / 3.0),  # overlap 0.5, union 1.5
        (SQUARE, (5.0, 5.0, 1.0, 1.0, 0.0), 0.0),
        (SQUARE, (0.0, 0.0, 2.0, 2.0, 0.3), 0.25),  # inside: 1 / 4, at any turn of the larger
        ((0.0, 0.0, 2.0, 1.0, 0.0), (0.0, 0.0, 2.0, 1.0, np.pi / 2), 1.0 / 3.0),  # a cross: 1 / (2 + 2 - 1)
        # A square and itself turned 45 degrees: a regular octagon of area 2 (sqrt 2 - 1).
        (SQUARE, (0.0, 0.0, 1.0, 1.0, np.pi / 4), 2 * (np.sqrt(2) - 1) / (2 - 2 * (np.sqrt(2) - 1))),
        (SQUARE, (1.0, 0.0, 1.0, 1.0, 0.0), 0.0),  # touching edges share no area
    ]
    for a, b, want in cases:
        assert iou(a, b)[0] == pytest.approx(want, abs=1e-9), (a, b)
        assert iou(b, a)[0] == pytest.approx(want, abs=1e-9), (b, a)


def test_a_half_turn_is_the_same_rectangle() -> None:
    a = (3.0, -2.0, 4.0, 1.5, 0.4)
    assert iou(a, (3.0, -2.0, 4.0, 1.5, 0.4 + np.pi))[0] == pytest.approx(1.0)
    assert angle_error(0.1, np.pi - 0.1) == pytest.approx(0.2)
    assert angle_error(0.0, np.pi / 2) == pytest.approx(np.pi / 2)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.5, 6), st.floats(0.5, 6), st.floats(0, np.pi)),
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.5, 6), st.floats(0.5, 6), st.floats(0, np.pi)),
)
def test_iou_agrees_with_a_fine_raster(a: tuple[float, ...], b: tuple[float, ...]) -> None:
    grid = np.linspace(-10, 10, 801)
    u, v = np.meshgrid(grid, grid)
    points = np.stack([u.ravel(), v.ravel()], axis=1)

    def inside(rect: tuple[float, ...]) -> np.ndarray:
        cx, cy, w, h, t = rect
        d = points - (cx, cy)
        along = d @ (np.cos(t), np.sin(t))
        across = d @ (-np.sin(t), np.cos(t))
        return (np.abs(along) <= w / 2) & (np.abs(across) <= h / 2)

    ia, ib = inside(a), inside(b)
    cell = (grid[1] - grid[0]) ** 2
    assert intersection_area(a, b)[0] == pytest.approx((ia & ib).sum() * cell, abs=0.25)
    assert intersection_area(a, b)[0] <= min(a[2] * a[3], b[2] * b[3]) + 1e-9


def test_corners_run_counter_clockwise_around_the_centre() -> None:
    quad = corners((2.0, 1.0, 4.0, 2.0, 0.0))[0]
    np.testing.assert_allclose(quad, [[4, 2], [0, 2], [0, 0], [4, 0]])


def test_nms_keeps_the_best_of_each_overlapping_group() -> None:
    rects = [
        (0.0, 0.0, 10.0, 4.0, 0.0),
        (1.0, 0.0, 10.0, 4.0, 0.0),  # overlaps the first by 9 x 4 / (2 x 40 - 36) = 0.82
        (30.0, 0.0, 10.0, 4.0, 0.0),
        (0.0, 0.0, 10.0, 4.0, np.pi / 2),  # the first turned: a cross, 16 / 64 = 0.25
    ]
    scores = [0.5, 0.9, 0.1, 0.4]
    assert nms(rects, scores, 0.3).tolist() == [1, 3, 2]
    assert nms(rects, scores, 0.2).tolist() == [1, 2]  # the cross overlaps by more than 0.2
    assert nms(rects, scores, 0.3, limit=2).tolist() == [1, 3]
    assert nms(np.zeros((0, 5)), [], 0.3).tolist() == []


def test_the_rectangle_metric_needs_overlap_and_orientation() -> None:
    truth = np.array([(0.0, 0.0, 10.0, 4.0, 0.0), (50.0, 0.0, 10.0, 4.0, 1.0)])
    predicted = np.array(
        [
            (1.0, 0.5, 10.0, 4.0, np.deg2rad(20.0)),  # near the first, 20 degrees off: a match
            (0.0, 0.0, 10.0, 4.0, np.deg2rad(35.0)),  # on it, 35 degrees off: not
            (50.0, 0.0, 10.0, 4.0, 1.0 + np.pi),  # the second's half turn: a match
            (20.0, 0.0, 10.0, 4.0, 0.0),  # beside both: not
        ]
    )
    assert matches(predicted, truth).tolist() == [True, False, True, False]
    assert matches(predicted, np.zeros((0, 5))).tolist() == [False] * 4
    assert pairwise_iou(predicted, truth).shape == (4, 2)


def test_rectangles_map_through_window_and_crop_and_back() -> None:
    rects = np.array([(300.0, 200.0, 40.0, 17.0, 0.3), (250.0, 260.0, 60.0, 17.0, 2.9)])
    window = Window.around((191, 69, 449, 411), (640, 480), 16, 2.0)
    assert (window.width % 16, window.height % 16) == (0, 0)
    assert window.width >= 449 - 191 and window.height >= 411 - 69
    np.testing.assert_allclose(window.to_frame(window.to_window(rects)), rects)
    T = crop_transform((300.0, 200.0), 0.7, 112.0, 224)
    there = map_rects(rects, T)
    assert there[0, :2] == pytest.approx((111.5, 111.5))  # the centre lands mid-crop
    assert there[0, 2] == pytest.approx(80.0)  # twice the size
    assert angle_error(there[0, 4], 0.3 - 0.7) == pytest.approx(0.0, abs=1e-9)
    back = map_rects(there, np.linalg.inv(np.vstack([T, [0, 0, 1]]))[:2])
    np.testing.assert_allclose(back[:, :4], rects[:, :4], atol=1e-9)
    assert angle_error(back[:, 4], rects[:, 4]) == pytest.approx([0.0, 0.0], abs=1e-9)
    mirror = np.array([[-1.0, 0.0, 100.0], [0.0, 1.0, 0.0]])  # x -> 100 - x
    assert map_rects(np.array([(10.0, 5.0, 4.0, 2.0, 0.3)]), mirror)[0, 4] == pytest.approx(np.pi - 0.3)
