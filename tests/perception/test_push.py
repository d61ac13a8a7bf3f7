"""Pushes planned from depth: a squeezed pair sheared apart, a crowded box pushed to free space,
and the next frame's verdict (wall drags run in the simulator: tests/cell/lab/test_push_sim.py).

Synthetic frames of the default layout's pick bin (tests/perception/test_hand_fit.py's), boxes
at known places; the pushes are checked with the same hand model the planner uses.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.gripper import grasp_frame
from perception.background import DepthBackground
from perception.change import object_shift_m, region_moved
from perception.pipeline import GraspDetector, PerceptionParams
from perception.push import PushParams, PushPlanner
from perception.types import Region
from tests.perception.synthetic import HAND, K, frame
from tests.perception.test_hand_fit import BIN, BOUNDS, FIT, bin_depth, with_box

CX, CY = BIN.center


def regions_of(depth: np.ndarray) -> list[Region]:
    detector = GraspDetector(
        PerceptionParams(scorer="heuristic"), DepthBackground([frame(bin_depth())]), HAND, BIN
    )
    return detector.detect(frame(depth)).regions


def region_at(regions: list[Region], depth: np.ndarray, x: float, y: float) -> Region:
    """The region whose points lie nearest world (x, y)."""
    from perception.push import region_points

    return min(
        regions, key=lambda r: float(np.linalg.norm(region_points(r, frame(depth))[:, :2].mean(0) - (x, y)))
    )


PLANNER = PushPlanner(FIT, PushParams())


def test_two_touching_boxes_are_sheared_apart_along_their_boundary() -> None:
    """Two 50 x 90 mm boxes side by side along x, 4 mm apart (touching, as far as a finger
    goes): the pusher cannot get between them, so it pushes one along their shared side (or
    leading away from it) from its far end."""
    depth = with_box(
        with_box(bin_depth(), (CX - 0.027, CY), (0.05, 0.09), 0.04), (CX + 0.027, CY), (0.05, 0.09), 0.025
    )
    regions = regions_of(depth)
    assert len(regions) == 2
    target = region_at(regions, depth, CX - 0.027, CY)
    pushes = PLANNER.pushes(frame(depth), regions, target)
    assert pushes
    assert "boundary_shear" in {p.policy for p in pushes}
    for push in pushes:
        d = push.direction
        assert d[0] <= 0.01  # never into the neighbour (at +x)
        if push.policy == "boundary_shear":  # along the boundary, at most 35 degrees off it (+ the estimate)
            assert abs(d[1]) >= np.cos(np.deg2rad(40.0))
        T = grasp_frame(push.start, push.yaw, push.tilt)[None]
        assert not FIT.outside_bin(T, np.array([HAND.spec.closed_width_m]))[0]
        if push.policy == "gap_drag":  # the fingertips on its top, drawn straight off the neighbour
            assert d[0] < -0.99 and push.start[2] > BOUNDS.floor_z + 0.04
            continue
        assert abs(push.start[1] - CY) > 0.045  # starts beyond the box's end, not between the boxes
        assert push.start[2] < BOUNDS.floor_z + 0.03  # a few millimetres above the floor (TCP 10 mm up)


def test_a_crowded_box_is_pushed_past_its_neighbour_into_free_space() -> None:
    """A 40 x 40 mm box 15 mm from an 80 x 60 mm one: too close to grasp across that gap, too far
    to be sheared, and the pusher does not fit in the gap to push it straight away. Pushed along
    the gap from its free end it slides past the neighbour and gains clearance."""
    depth = with_box(
        with_box(bin_depth(), (CX, CY), (0.04, 0.04), 0.04), (CX + 0.075, CY), (0.08, 0.06), 0.05
    )
    regions = regions_of(depth)
    target = region_at(regions, depth, CX, CY)
    pushes = PLANNER.pushes(frame(depth), regions, target)
    assert pushes and pushes[0].policy == "free_space"
    best = pushes[0]
    assert abs(best.direction[1]) > 0.7 and best.direction[0] <= 0.2  # along the gap, never into it
    assert best.gain_m >= PushParams().min_gain_m
    assert abs(best.start[1] - CY) > 0.02  # starts beyond the box's end


def test_the_next_frame_says_whether_the_pushed_object_moved() -> None:
    before = with_box(bin_depth(), (CX, CY), (0.04, 0.06), 0.04)
    (region,) = regions_of(before)
    moved = with_box(bin_depth(), (CX, CY - 0.06), (0.04, 0.06), 0.04)
    rng = np.random.default_rng(0)
    noisy = (before + rng.normal(0.0, 0.0015, before.shape)).astype(np.float32)
    assert region_moved(region, before, moved, 0.006, K.fx)
    assert not region_moved(region, before, noisy, 0.006, K.fx)


@pytest.mark.parametrize(("slide_m", "moved"), [(0.0, False), (0.002, False), (0.007, True), (0.012, True)])
def test_a_nudge_of_a_few_millimetres_is_measured_as_the_objects_shift(slide_m: float, moved: bool) -> None:
    """A slide of 7 mm moves the box's edges by about 3 px, which the changed-pixel rule forgives
    as jitter; the best-fitting shift measures it (the truth calls 5 mm moved)."""
    rng = np.random.default_rng(1)

    def seen(depth: np.ndarray) -> np.ndarray:
        return (depth + rng.normal(0.0, 0.0015, depth.shape)).astype(np.float32)

    before = seen(with_box(bin_depth(), (CX, CY), (0.04, 0.06), 0.04))
    (region,) = regions_of(before)
    after = seen(with_box(bin_depth(), (CX + slide_m * 0.6, CY + slide_m * 0.8), (0.04, 0.06), 0.04))
    shift = object_shift_m(region, before, after, K.fx)
    assert shift == pytest.approx(slide_m, abs=0.0025)
    assert region_moved(region, before, after, 0.006, K.fx) is moved
