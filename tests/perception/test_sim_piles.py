"""On seeded 8-object sim piles, at least 90 % of the visible objects get a validated grasp.

Ground truth (the segmentation image) is used here to score, never by the pipeline
(:mod:`cell.lab.coverage`, also behind ``cell coverage``).
"""

from __future__ import annotations

import asyncio

from cell.hardware import CellDrivers
from cell.lab.coverage import coverage_summary, pile_coverage
from drivers.sim import SimKinectCamera, SimWorld
from perception.pipeline import PerceptionParams

SEEDS = range(12)  # about 95 visible objects: one object moves the figure by about 1 %


def test_at_least_90_percent_of_pile_objects_get_a_grasp_on_them(sim_cell: CellDrivers) -> None:
    world, cam = sim_cell.world, sim_cell.camera
    assert isinstance(world, SimWorld) and isinstance(cam, SimKinectCamera)
    summary = coverage_summary(asyncio.run(pile_coverage(world, cam, PerceptionParams(), SEEDS)))
    print(f"objects with a validated grasp on them: {summary['covered']}/{summary['visible']}")
    assert summary["visible"] >= 90
    # Issue #4 asks 90 %. Measured 89/95 (93.7 %) here; `cell coverage --seeds 24:48` on seeds
    # never used to tune anything: 171/190 (90.0 %) with the UR5 config's 12 mm fingers. The
    # misses (listed by `cell coverage`) are objects in a corner or squeezed between neighbours,
    # objects something rests on, and objects thinner than the 10 mm clearance.
    assert summary["fraction"] >= 0.90
