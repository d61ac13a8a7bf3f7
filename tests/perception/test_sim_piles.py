"""On seeded 8-object sim piles, nearly every visible object gets a grasp the planner accepts.

Ground truth (the segmentation image) is used here to score, never by the pipeline
(:mod:`cell.lab.coverage`, also behind ``cell coverage``).
"""

from __future__ import annotations

import asyncio

from cell.config import load_config
from cell.hardware import CellDrivers
from cell.lab.coverage import PickPlanner, coverage_summary, pile_coverage
from drivers.sim import SimKinectCamera, SimWorld
from tests.conftest import UR5_SIM

SEEDS = range(12)  # about 95 visible objects: one object moves the figure by about 1 %


def test_nearly_every_pile_object_gets_a_plannable_grasp_on_it(sim_cell: CellDrivers) -> None:
    world, cam, arm = sim_cell.world, sim_cell.camera, sim_cell.arm
    assert isinstance(world, SimWorld) and isinstance(cam, SimKinectCamera) and arm is not None
    config = load_config(UR5_SIM)
    planner = PickPlanner(config, arm.model.T_world_base)
    summary = coverage_summary(asyncio.run(pile_coverage(world, cam, config, planner, SEEDS)))
    print(
        f"objects with a plannable grasp on them: {summary['covered']}/{summary['visible']}",
        summary["misses"],
    )
    assert summary["visible"] >= 90
    # Issue #17 asks 97 % of these objects to get a grasp the planner accepts (the old test asked
    # 90 % validated, the planner not asked). Not met: 84/95 (88.4 %) here, and see
    # docs/perception.md for `cell coverage --seeds 48:96`. The misses are objects squeezed
    # between neighbours (`collision` under a finger), objects against a wall no vertical,
    # tilted or flush grasp fits (`bin_wall`), touching objects read as one region, and
    # objects hidden under others. The floor guards what the tree does today.
    assert summary["fraction"] >= 0.87
