"""Touching objects part along colour and depth edges; one shaded object stays whole."""

from __future__ import annotations

import numpy as np

from core import RGBDFrame
from perception.background import DepthBackground
from perception.candidates import CandidateParams, frame_candidates
from perception.regions import find_regions
from perception.segmentation import SegmentationParams, edge_cut, regrow
from tests.perception.synthetic import (
    FLOOR,
    GRIPPER,
    T_DOWN,
    K,
    disk_mask,
    floor,
    frame,
    rect_mask,
    with_shape,
)

LEFT = rect_mask((280, 240), (40, 40), 0.0)  # columns 260..299
RIGHT = rect_mask((320, 240), (40, 40), 0.0)  # columns 300..339: touches LEFT


def coloured(depth: np.ndarray, paint: list[tuple[np.ndarray, tuple[int, int, int]]]) -> RGBDFrame:
    rgb = np.full((480, 640, 3), 128, np.uint8)
    for mask, colour in paint:
        rgb[mask] = colour
    return RGBDFrame(rgb, depth.astype(np.float32), K, T_DOWN, 0.0, 0)


def segment(f: RGBDFrame, params: SegmentationParams) -> tuple[list, np.ndarray]:
    background = DepthBackground([frame(floor())])
    mask = background.foreground(f)
    depth = f.depth
    cut = edge_cut(mask, depth, f.rgb, params)
    return find_regions(mask, background.depth - depth, depth, 40, cut, params.regrow_px)


def test_touching_objects_of_one_height_part_by_colour_and_keep_their_full_outline() -> None:
    depth = with_shape(floor(), LEFT | RIGHT, 0.03)
    f = coloured(depth, [(LEFT, (200, 40, 40)), (RIGHT, (40, 60, 200))])
    regions, labels = segment(f, SegmentationParams())
    assert len(regions) == 2
    # Regrowth gives the cut pixels back: together the two regions cover the whole foreground.
    assert sum(r.area for r in regions) == (LEFT | RIGHT).sum()
    for obj in (LEFT, RIGHT):
        inside = labels[obj]
        majority = np.bincount(inside).argmax()
        assert (inside == majority).mean() > 0.95
    # Without the colour cut they read as one region, as in the thesis.
    merged, _ = segment(f, SegmentationParams(chroma_step=0.0))
    assert len(merged) == 1


def test_touching_objects_of_one_colour_part_at_a_depth_step() -> None:
    depth = with_shape(with_shape(floor(), LEFT, 0.03), RIGHT, 0.06)
    f = coloured(depth, [(LEFT | RIGHT, (200, 40, 40))])
    assert len(segment(f, SegmentationParams(depth_step_m=0.012))[0]) == 2
    assert len(segment(f, SegmentationParams())[0]) == 1  # the depth cut is off by default


def test_a_shaded_object_stays_one_region() -> None:
    # A disk lit from one side: brightness falls from 250 to 60 across it, hue stays.
    disk = disk_mask((320, 240), 30)
    depth = with_shape(floor(), disk, 0.04)
    rgb = np.full((480, 640, 3), 128, np.uint8)
    shade = np.clip(np.linspace(250, 60, 640), 0, 255)[None, :].repeat(480, axis=0)
    rgb[..., 0] = np.where(disk, shade, 128).astype(np.uint8)
    rgb[..., 1] = np.where(disk, shade * 0.5, 128).astype(np.uint8)
    rgb[..., 2] = np.where(disk, shade * 0.2, 128).astype(np.uint8)
    f = RGBDFrame(rgb, depth, K, T_DOWN, 0.0, 0)
    regions, _ = segment(f, SegmentationParams())
    (uncut,), _ = segment(f, SegmentationParams(chroma_step=0.0))
    assert len(regions) == 1 and regions[0].area == uncut.area


def test_a_lower_neighbour_beside_a_finger_is_left_to_the_depth_check() -> None:
    """Thesis recommendation: depth-aware collision instead of mask overlap.

    A 30 mm box with an 18 mm-high object beside it: the line whose finger lands on that lower
    object survives the line stage (validation then measures its 12 mm of clearance); a
    taller neighbour still removes it.
    """
    box = rect_mask((300, 240), (40, 24), 0.0)
    neighbour = rect_mask((335, 240), (16, 60), 0.0)
    params = CandidateParams(generators=("pca",))
    for neighbour_height, expect_across_x in ((0.018, True), (0.06, False)):
        depth = with_shape(with_shape(floor(), box, 0.03), neighbour, neighbour_height)
        background = DepthBackground([frame(floor())])
        f = frame(depth)
        regions, labels = find_regions(background.foreground(f), background.depth - depth, depth, 40)
        (own,) = [r for r in regions if abs((FLOOR - r.top_depth) - 0.03) < 0.004]
        rects = frame_candidates(regions, labels, GRIPPER, K.fx, params)
        across_x = [
            r for r in rects if r.region == own.label and abs(np.sin(r.angle)) < 0.1
        ]  # closing along u: the right finger lands beside or on the neighbour
        assert bool(across_x) is expect_across_x, neighbour_height


def test_regrowth_in_bytes_fills_the_same_pixels_as_the_wide_path() -> None:
    rng = np.random.default_rng(7)
    mask = rng.random((120, 90)) > 0.3
    seeds = (rng.integers(1, 9, mask.shape) * (rng.random(mask.shape) > 0.8) * mask).astype(np.uint8)
    grown = regrow(seeds, mask, 4)
    assert grown.dtype == np.uint8
    np.testing.assert_array_equal(grown, regrow(seeds.astype(np.uint16), mask, 4))
    np.testing.assert_array_equal(grown, regrow(seeds.astype(np.int32), mask, 4))
    assert np.all(grown[~mask] == seeds[~mask])  # nothing grows outside the mask


def test_more_than_256_seed_pieces_label_the_same_objects() -> None:
    """Over 256 labels the lookup-table path gives way to int32 labels; the regions are the same."""
    depth = with_shape(floor(), rect_mask((200, 200), (60, 40), 10), 0.05)
    depth = with_shape(depth, disk_mask((400, 260), 25), 0.04)
    background = DepthBackground([frame(floor())])
    f = frame(depth)
    mask = background.foreground(f)
    specks = np.zeros_like(mask)
    specks[300:460:4, 20:620:4] = True  # 1600 isolated foreground pixels: seeds too small to keep
    few, _ = find_regions(mask, background.depth - depth, depth, 40)
    many, labels = find_regions(mask | specks, background.depth - depth, depth, 40)
    assert [(r.area, r.bbox) for r in many] == [(r.area, r.bbox) for r in few]
    assert not labels[specks & ~mask].any()
