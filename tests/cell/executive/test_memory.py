"""The failure memory forgets where the depth changed, and only there.

Synthetic frames (tests/perception/synthetic.py): a failure is remembered with its object's
neighbourhood; sensor noise and a nudge of a pixel keep it, a push, a neighbour's removal or a
settle elsewhere in the neighbourhood free it, and changes elsewhere in the frame do not.
"""

from __future__ import annotations

import numpy as np

from cell.executive.memory import FailureMemory, changed_pixels
from perception.background import DepthBackground
from perception.pipeline import GraspDetector, PerceptionParams
from perception.types import Region
from tests.perception.synthetic import FLOOR, HAND, K, floor, frame, rect_mask, with_shape

NOISE = 0.0015  # [m], about the Kinect's axial sigma at 0.8 m


def scene(*boxes: tuple[tuple[float, float], tuple[float, float], float]) -> np.ndarray:
    depth = floor()
    for centre, size, height in boxes:
        depth = with_shape(depth, rect_mask(centre, size, 0.0), height)
    return depth


def regions(depth: np.ndarray) -> list[Region]:
    detector = GraspDetector(PerceptionParams(scorer="heuristic"), DepthBackground([frame(floor())]), HAND)
    return detector.detect(frame(depth)).regions


def noisy(depth: np.ndarray, seed: int) -> np.ndarray:
    return (depth + np.random.default_rng(seed).normal(0.0, NOISE, depth.shape)).astype(np.float32)


BOX = ((320.0, 240.0), (50.0, 70.0), 0.04)  # centre [px], size [px], height [m]
NEIGHBOUR = ((380.0, 240.0), (40.0, 60.0), 0.03)
FAR = ((150.0, 100.0), (40.0, 40.0), 0.03)


def remembered(depth: np.ndarray) -> FailureMemory:
    memory = FailureMemory(0.006)
    target = min(regions(depth), key=lambda r: abs(r.centroid[0] - 320))
    memory.add(np.array([0.45, -0.25]), target, noisy(depth, 0), K.fx, None, "push")
    return memory


def test_noise_and_a_nudge_keep_a_failure_remembered() -> None:
    before = scene(BOX, NEIGHBOUR)
    memory = remembered(before)
    assert memory.refresh(noisy(before, 1)) == 0
    nudged = scene(((321.0, 240.0), BOX[1], BOX[2]), NEIGHBOUR)  # a pixel: the failed grasp touched it
    assert memory.refresh(noisy(nudged, 2)) == 0
    assert memory.refresh(noisy(scene(BOX, NEIGHBOUR, FAR), 3)) == 0  # a change elsewhere in the frame
    assert len(memory.failures) == 1


def test_a_push_a_neighbours_removal_or_a_settle_frees_the_failure() -> None:
    before = scene(BOX, NEIGHBOUR)
    pushed = scene(((320.0, 180.0), BOX[1], BOX[2]), NEIGHBOUR)
    neighbour_gone = scene(BOX)
    settled = scene((BOX[0], BOX[1], 0.025), NEIGHBOUR)  # it fell onto its side: 15 mm lower
    for after in (pushed, neighbour_gone, settled):
        memory = remembered(before)
        assert memory.refresh(noisy(after, 4)) == 1
        assert memory.failures == [] and memory.forgotten == 1


def test_failures_are_counted_per_object_place() -> None:
    memory = remembered(scene(BOX))
    assert len(memory.failures_at(np.array([0.46, -0.25]))) == 1  # 10 mm off: the same object
    assert memory.failures_at(np.array([0.50, -0.25])) == []  # 50 mm off: another


def test_unknown_depth_is_no_change() -> None:
    before = np.full((20, 20), FLOOR, np.float32)
    after = before.copy()
    after[:5] = np.nan  # a reading lost is no evidence of a change
    assert changed_pixels(before, after, 0.006) == 0


def test_the_memory_as_a_frame_leaves_it_is_refreshed_for_that_frame_and_keeps_later_failures_out() -> None:
    before = scene(BOX, NEIGHBOUR)
    memory = remembered(before)
    pushed = noisy(scene(((320.0, 180.0), BOX[1], BOX[2]), NEIGHBOUR), 5)
    assert memory.as_seen_in(noisy(before, 6)).failures == memory.failures  # unchanged there: kept
    seen = memory.as_seen_in(pushed)
    assert seen.failures == [] and seen.forgotten == 1  # the frame's own refresh forgets it
    assert len(memory.failures) == 1 and memory.forgotten == 0  # the memory itself is untouched
    kept = memory.as_seen_in(noisy(before, 7))
    memory.add(np.array([0.55, -0.25]), regions(before)[0], noisy(before, 8), K.fx, None, "push")
    assert len(kept.failures) == 1  # a failure judged after the copy does not reach it
