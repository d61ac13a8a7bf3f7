"""Perception on synthetic frames with known answers, and on degenerate frames."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.background import DepthBackground
from perception.candidates import CandidateParams, frame_candidates
from perception.mip import hull_patches, is_rectangular, mip_grasps
from perception.pipeline import GraspDetector, PerceptionParams
from perception.regions import find_regions
from perception.types import GraspKind, GraspPose, GraspRect, Reject
from perception.validation import validate
from tests.perception.synthetic import (
    FIT,
    FLOOR,
    GRIPPER,
    HAND,
    K,
    disk_mask,
    floor,
    frame,
    rect_mask,
    with_shape,
)


def regions_of(depth: np.ndarray) -> tuple[list, np.ndarray]:
    background = DepthBackground([frame(floor())])
    f = frame(depth)
    return find_regions(background.foreground(f), background.depth - f.depth, f.depth, 40)


def test_rectangle_takes_the_special_case_with_1_3_times_the_short_edge() -> None:
    regions, _ = regions_of(with_shape(floor(), rect_mask((320, 240), (60, 30), 30.0), 0.03))
    (region,) = regions
    assert is_rectangular(region)
    (grasp,), special_case = mip_grasps(region, 10.0)
    assert special_case
    assert grasp.opening == pytest.approx(1.3 * 30, abs=2.0)
    # Closing across the short edge: the short side of a 60x30 box drawn at 30 degrees.
    assert abs(((grasp.angle - np.deg2rad(120.0)) + np.pi / 2) % np.pi - np.pi / 2) < np.deg2rad(3)
    assert np.hypot(grasp.center[0] - 320, grasp.center[1] - 240) < 1.5


def test_disk_yields_antipodal_grasps_through_its_centre() -> None:
    regions, labels = regions_of(with_shape(floor(), disk_mask((300, 200), 20), 0.04))
    (region,) = regions
    grasps = frame_candidates([region], labels, GRIPPER, K.fx, CandidateParams(generators=("com_rotation",)))
    margin_px = GRIPPER.contact_margin_m * K.fx / region.top_depth
    assert len(grasps) == 18  # every 10 degrees over 180, all antipodal on a circle
    for g in grasps:
        assert np.hypot(g.center[0] - 300, g.center[1] - 200) < 1.5
        assert g.opening == pytest.approx(41 + 2 * margin_px, abs=2.5)


def test_l_shape_has_one_hull_patch_in_its_notch() -> None:
    mask = np.zeros((480, 640), bool)
    mask[200:280, 300:320] = True  # vertical bar
    mask[260:280, 300:360] = True  # foot
    regions, _ = regions_of(with_shape(floor(), mask, 0.03))
    (region,) = regions
    assert not is_rectangular(region)
    (patch,) = hull_patches(region)
    # The notch is the triangle above the foot and right of the bar.
    assert 320 < patch[0] < 345 and 225 < patch[1] < 260


def test_neighbour_under_a_finger_is_a_collision_and_missing_depth_is_nan_depth() -> None:
    box = rect_mask((300, 240), (40, 24), 0.0)
    neighbour = rect_mask((300 + 35, 240), (16, 40), 0.0)
    depth = with_shape(with_shape(floor(), box, 0.03), neighbour, 0.06)
    regions, _ = regions_of(depth)
    by_label = {r.label: r for r in regions}
    box_label = next(r.label for r in regions if abs(r.height - 0.03) < 0.005)
    # Closing along x: the right finger lands on the taller neighbour.
    into_neighbour = GraspRect((300.0, 240.0), 0.0, 56.0, 12.0, "test", box_label)
    # Closing along y: both fingers over the floor, which we then blank out under one finger.
    across = GraspRect((300.0, 240.0), np.pi / 2, 40.0, 12.0, "test", box_label)
    holed = depth.copy()
    holed[255:275, 285:315] = np.nan
    ok, rejected = validate([into_neighbour], by_label, frame(depth), GRIPPER, FIT)
    assert not ok and rejected[0].reason is Reject.COLLISION
    ok, rejected = validate([across], by_label, frame(holed), GRIPPER, FIT)
    assert not ok and rejected[0].reason is Reject.NAN_DEPTH
    ok, _ = validate([across], by_label, frame(depth), GRIPPER, FIT)
    assert len(ok) == 1


def test_rectangle_against_a_wall_falls_back_to_grasps_along_the_wall() -> None:
    """The rectangle's one MIP grasp (across its short edge) would put a finger on the wall;
    the line generators then close along the wall instead."""
    wall = np.zeros((480, 640), bool)
    wall[190:222, 200:440] = True  # a 0.10 m wall 3 px above the box's long side (in the background)
    empty = with_shape(floor(), wall, 0.10)
    depth = with_shape(empty, rect_mask((320, 240), (50, 30), 0.0), 0.03)
    detector = GraspDetector(PerceptionParams(scorer="heuristic"), DepthBackground([frame(empty)]), HAND)
    result = detector.detect(frame(depth))
    assert any(r.rect.source == "mip" and r.reason is Reject.COLLISION for r in result.rejected)
    assert result.grasps
    for grasp in result.grasps:
        assert grasp.rect.source != "mip"
        assert abs(np.sin(grasp.rect.angle)) < 0.3  # closing along u, parallel to the wall


def test_world_pose_of_a_centred_box() -> None:
    depth = with_shape(floor(), rect_mask((319.5, 239.5), (50, 30), 0.0), 0.03)
    detector = GraspDetector(PerceptionParams(), DepthBackground([frame(floor())]), HAND)
    result = detector.detect(frame(depth))
    best = result.grasps[0]
    # The camera is above (0.45, -0.25); the box's top at 0.03 m above the floor plane z = 0.
    np.testing.assert_allclose(best.position[:2], [0.45, -0.25], atol=0.002)
    assert best.object_height == pytest.approx(0.03, abs=0.002)
    # 30 px at 0.77 m is 39 mm; the fingers open a margin wider on both sides.
    assert 0.039 < best.opening < 0.039 + 2 * 0.006 + 0.004


@pytest.mark.parametrize(
    ("name", "depth"),
    [
        ("nan_only", np.full((480, 640), np.nan, np.float32)),
        ("zeros", np.zeros((480, 640), np.float32)),
        ("all_background", floor()),
        ("saturated_near", np.full((480, 640), 0.3, np.float32)),
    ],
)
def test_degenerate_frames_give_empty_results_with_a_reason(name: str, depth: np.ndarray) -> None:
    detector = GraspDetector(PerceptionParams(), DepthBackground([frame(floor())]), HAND)
    result = detector.detect(frame(depth))
    assert result.grasps == []
    assert result.reason, name


def test_background_from_nan_frames_is_unknown_not_foreground() -> None:
    background = DepthBackground([frame(np.full((480, 640), np.nan, np.float32))])
    assert not background.foreground(frame(floor())).any()


def test_rgb_gmm_background_finds_a_coloured_object_and_refresh_forgets_it() -> None:
    from core import RGBDFrame
    from perception.background import BackgroundParams, RgbGmmBackground
    from tests.perception.synthetic import T_DOWN

    rng = np.random.default_rng(0)

    def coloured(mask: np.ndarray | None) -> RGBDFrame:
        rgb = np.clip(rng.normal(128, 2, (480, 640, 3)), 0, 255).astype(np.uint8)
        if mask is not None:
            rgb[mask] = (200, 40, 40)
        return RGBDFrame(rgb, floor(), K, T_DOWN, 0.0, 0)

    box = rect_mask((320, 240), (60, 40), 10.0)
    model = RgbGmmBackground([coloured(None) for _ in range(5)], BackgroundParams(method="rgb_gmm"))
    found = model.foreground(coloured(box))
    assert (found & box).sum() / box.sum() > 0.9
    assert (found & ~box).sum() < 50
    model.refresh([coloured(box) for _ in range(5)])  # the object is now part of the bin
    assert model.foreground(coloured(box)).sum() < 50


def test_depth_background_refresh_takes_the_new_empty_bin() -> None:
    background = DepthBackground([frame(floor())])
    raised = floor() - 0.02
    assert background.foreground(frame(raised)).all()
    background.refresh([frame(raised)])
    assert not background.foreground(frame(raised)).any()


def test_an_upright_mug_seen_as_a_thin_rim_is_one_disk_to_grasp_across() -> None:
    """The depth camera sees an upright mug's one-pixel rim, NaN on its steep walls and the floor
    inside: the rim survives speckle removal, its region owns the interior, and a grasp closes
    across the whole mug rather than on the rim."""
    depth = floor()
    outer, rim = disk_mask((320, 240), 22), disk_mask((320, 240), 21)
    depth[outer & ~rim] = FLOOR - 0.06  # the one-pixel rim, 6 cm up
    depth[rim & ~disk_mask((320, 240), 18)] = np.nan  # the inner wall gives no reading
    speckle = np.random.default_rng(0).random(depth.shape) < 0.0005
    depth[speckle & ~outer] = FLOOR - 0.02  # isolated noise pixels on the floor
    detector = GraspDetector(PerceptionParams(scorer="heuristic"), DepthBackground([frame(floor())]), HAND)
    result = detector.detect(frame(depth))
    (region,) = [r for r in result.regions if r.area > 100]
    assert region.area > 0.9 * np.pi * 22**2  # the interior belongs to the mug
    assert region.height == pytest.approx(0.06, abs=0.005)  # from the rim, not the floor inside
    assert result.grasps and all(g.rect.opening > 2 * 22 for g in result.grasps)


def test_a_scored_grasp_differs_from_its_grasp_in_the_score_alone() -> None:
    """``GraspPose.scored`` builds its copy field by field: a field added later must reach it too."""
    rect = GraspRect((100.0, 80.0), 0.4, 30.0, 12.0, "pca", 3, 0.1)
    pose = GraspPose(np.array([0.3, -0.2, 0.05]), 0.4, 0.05, 0.01, 0.04, 0.1, rect, 0.17, GraspKind.TILTED)
    scored = pose.scored(0.9)
    assert scored == dataclasses.replace(pose, score=0.9, rect=dataclasses.replace(rect, score=0.9))
    assert [f.name for f in dataclasses.fields(GraspPose)] == [
        "position", "yaw", "opening", "approach_depth", "object_height", "score", "rect", "tilt", "kind"
    ]  # fmt: skip
    assert [f.name for f in dataclasses.fields(GraspRect)] == [
        "center", "angle", "opening", "finger_width", "source", "region", "score"
    ]  # fmt: skip


def test_a_region_of_interest_with_no_pixel_shows_no_object_and_one_window_shows_what_the_frame_does() -> (
    None
):
    """Background subtraction runs in the region of interest's box only: an empty region of
    interest is no object (not an error), and a box around the objects finds what the whole frame
    finds."""
    depth = with_shape(floor(), rect_mask((320.0, 240.0), (50.0, 70.0), 0.0), 0.04)
    detector = GraspDetector(PerceptionParams(scorer="heuristic"), DepthBackground([frame(floor())]), HAND)
    whole = detector.detect(frame(depth))
    detector.roi = np.zeros(depth.shape, dtype=bool)
    nothing = detector.detect(frame(depth))
    assert (nothing.regions, nothing.grasps, nothing.reason) == ([], [], "no object regions")
    detector.roi[120:360, 200:440] = True
    boxed = detector.detect(frame(depth))
    assert [r.bbox for r in boxed.regions] == [r.bbox for r in whole.regions] and whole.regions
    assert [g.position.tolist() for g in boxed.grasps] == [g.position.tolist() for g in whole.grasps]
