"""The frame-wide line generators and label reads against their one-region, bounds-checked forms."""

from __future__ import annotations

import numpy as np
import pytest

from perception.background import DepthBackground
from perception.candidates import CandidateParams, second_pass
from perception.generators import com_rotation_lines, pca_lines, skeleton_lines, skeleton_points
from perception.lines import LabelReader, sample_uv
from perception.regions import find_regions
from perception.types import Region
from tests.perception.synthetic import disk_mask, floor, frame, rect_mask, with_shape


def _regions() -> list[Region]:
    """A frame of four separate objects of different shapes, sizes and angles."""
    depth = floor()
    depth = with_shape(depth, rect_mask((200, 150), (60, 30), 20), 0.05)
    depth = with_shape(depth, disk_mask((330, 240), 22), 0.04)
    depth = with_shape(depth, rect_mask((450, 330), (80, 25), -35), 0.03)
    depth = with_shape(depth, rect_mask((250, 360), (40, 40), 0) | rect_mask((270, 340), (40, 14), 0), 0.06)
    background = DepthBackground([frame(floor())])
    f = frame(depth)
    regions, _ = find_regions(background.foreground(f), background.depth - depth, depth, 40)
    assert len(regions) == 4
    return regions


def _by_region(lines: tuple[np.ndarray, np.ndarray, np.ndarray], i: int) -> tuple[np.ndarray, np.ndarray]:
    centres, dirs, owner = lines
    return centres[owner == i], dirs[owner == i]


@pytest.mark.parametrize("generator", ["pca", "skeleton", "com_rotation"])
def test_a_frames_lines_are_each_regions_own_lines_in_region_order(generator: str) -> None:
    regions = _regions()
    make = {
        "pca": lambda rs: pca_lines(rs, 8.0),
        "skeleton": lambda rs: skeleton_lines(rs, 10.0, 6.0),
        "com_rotation": lambda rs: com_rotation_lines(rs, 10.0, (0.0, -4.0, 4.0)),
    }[generator]
    together = make(regions)
    assert np.all(np.diff(together.region) >= 0)  # one region's lines together, in order
    for i, region in enumerate(regions):
        alone = make([region])
        centres, dirs = _by_region((together.centres, together.dirs, together.region), i)
        np.testing.assert_allclose(centres, alone.centres, atol=1e-9)
        np.testing.assert_allclose(dirs, alone.dirs, atol=1e-9)
        assert len(centres) > 0


def test_skeleton_orientation_is_the_major_axis_of_the_ridge_pixels_within_the_radius() -> None:
    regions = _regions()
    lines = skeleton_lines(regions, 10.0, 6.0)
    checked = 0
    for i, region in enumerate(regions):
        ridge = skeleton_points(region.mask) + np.array(region.bbox[:2])
        centres, dirs = _by_region((lines.centres, lines.dirs, lines.region), i)
        for centre, direction in zip(centres, dirs, strict=True):
            near = ridge[((ridge - centre) ** 2).sum(axis=1) <= 36.0].astype(float)
            if len(near) < 2:
                continue
            spread = np.cov((near - near.mean(axis=0)).T)
            axis = np.linalg.eigh(spread)[1][:, -1]
            if np.ptp(np.linalg.eigvalsh(spread)) < 1e-9:
                continue  # no major axis to compare with
            assert abs(float(axis @ direction)) < 1e-6  # closes across the local skeleton
            checked += 1
    assert checked >= 10


def test_a_rectangles_skeleton_runs_along_its_middle() -> None:
    mask = np.zeros((20, 60), bool)
    mask[5:16, 5:56] = True  # 11 px tall: the middle row is row 10
    points = skeleton_points(mask)
    middle = points[(points[:, 0] > 12) & (points[:, 0] < 48)]
    assert len(middle) > 30 and set(middle[:, 1].tolist()) == {10}


def test_label_reads_equal_bounds_checked_sampling_on_and_off_the_image() -> None:
    rng = np.random.default_rng(3)
    labels = rng.integers(0, 5, (48, 64)).astype(np.int32)
    for lo, hi in [((10.0, 10.0), (50.0, 30.0)), ((-20.0, -7.5), (70.0, 60.0)), ((-3.0, 40.0), (5.0, 55.0))]:
        u = rng.uniform(lo[0], hi[0], (40, 7))
        v = rng.uniform(lo[1], hi[1], (40, 7))
        expected, _ = sample_uv(labels, u, v, 0)
        reader = LabelReader.around(labels, np.array(lo), np.array(hi))
        np.testing.assert_array_equal(reader.read(u.copy(), v.copy()), expected)


def test_second_pass_is_denser_and_keeps_to_the_configured_generators() -> None:
    params = CandidateParams()
    dense = second_pass(params)
    assert dense.generators == ("pca", "com_rotation")
    assert dense.pca_step_px == pytest.approx(params.pca_step_px / 3)
    assert dense.com_offsets_px == params.second_pass_com_offsets_px
    only_mip_and_pca = second_pass(params.model_copy(update={"generators": ("mip", "pca")}))
    assert only_mip_and_pca.generators == ("pca",)
