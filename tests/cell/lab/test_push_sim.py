"""Pushes in the simulator: objects pressed against a wall are dragged off it and become
graspable; a squeezed pair is sheared apart. Real PyBullet physics, the UR5 sim cell, the push
planned by perception, checked and planned by motion, run through the driver interfaces; ground
truth (where the object went) is read only to check the outcome."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest

from cell.config import load_config
from cell.executive.steps import run_plan
from cell.hand import config_hand
from cell.hardware import build_drivers
from cell.lab.sim_tools import _empty_bin_background
from core.gripper import grasp_frame
from drivers.sim.objects import ObjectSpec
from motion.collision import CellCollisionModel, layout_boxes
from motion.kinematics import ArmKinematics
from motion.push_plan import plan_push
from perception.change import region_moved
from perception.pipeline import GraspDetector
from perception.push import PushPlanner
from tests.conftest import UR5_SIM

RED = (0.8, 0.1, 0.1, 1.0)


@dataclass
class Cell:
    drivers: object
    config: object
    detector: GraspDetector
    planner: PushPlanner
    kin: ArmKinematics
    collision: CellCollisionModel


@pytest.fixture(scope="module")
def cell() -> Iterator[Cell]:
    config = load_config(UR5_SIM)
    drivers = build_drivers(config)

    async def setup() -> Cell:
        for d in drivers.all():
            await d.setup()
        background = await _empty_bin_background(drivers.world, drivers.camera, config)
        params = config.perception.model_copy(update={"scorer": "heuristic"})
        hand = config_hand(config)
        detector = GraspDetector(params, background, hand, config.layout.pick_bin)
        planner = PushPlanner(detector.fit, config.perception.push, background.depth)
        kin = ArmKinematics(drivers.arm.spec, drivers.arm.T_world_base)
        return Cell(
            drivers,
            config,
            detector,
            planner,
            kin,
            CellCollisionModel(kin, layout_boxes(config.layout), hand),
        )

    async def teardown() -> None:
        for d in reversed(drivers.all()):
            await d.shutdown()

    yield asyncio.run(setup())
    asyncio.run(teardown())


def push_once(
    cell: Cell, specs: list[tuple[ObjectSpec, tuple[float, float, float], tuple[float, ...]]]
) -> dict:
    """Spawn, detect, push the largest region with the best push that plans, detect again."""
    drivers, world = cell.drivers, cell.drivers.world
    world.rebuild()
    for spec, xyz, quat in specs:
        world.spawn(spec, np.array(xyz), np.array(quat))
    world.settle(2.0)

    async def run() -> dict:
        frame = await drivers.camera.capture()
        detection = cell.detector.detect(frame)
        target = max(detection.regions, key=lambda r: r.area)
        pushes = cell.planner.pushes(frame, detection.regions, target)
        q = (await drivers.arm.joint_state()).position
        for push in pushes:
            try:
                plan = plan_push(
                    cell.kin,
                    cell.collision,
                    q,
                    grasp_frame(push.start, push.yaw, push.tilt),
                    push.end,
                    cell.config.motion,
                )
            except Exception:  # refused by the planner: the next push
                continue
            before = {o.name: o.position.copy() for o in world.ground_truth().objects()}
            await run_plan(plan, drivers.arm, drivers.gripper, 40.0, lambda: world.now)
            world.settle(1.0)
            after_frame = await drivers.camera.capture()
            after = {o.name: o.position.copy() for o in world.ground_truth().objects()}
            return {
                "grasps_before": len(detection.grasps),
                "push": push,
                "moved": {n: after[n] - before[n] for n in before},
                "seen_moving": region_moved(
                    target, frame.depth, after_frame.depth, 0.006, frame.intrinsics.fx
                ),
                "grasps_after": len(cell.detector.detect(after_frame).grasps),
            }
        return {"grasps_before": len(detection.grasps), "push": None}

    return asyncio.run(run())


def wall(cell: Cell) -> tuple[float, float, float]:
    b = cell.config.layout.pick_bin
    return b.center[0] - b.inner_size[0] / 2, b.center[1], b.floor_thickness


@pytest.mark.parametrize(
    ("spec", "quat"),
    [
        (ObjectSpec("box", "box", "box", (0.04, 0.10, 0.04), "", RED), (0.0, 0.0, 0.0, 1.0)),
        (
            ObjectSpec("cylinder", "round", "cylinder", (0.02, 0.09, 0.0), "", RED),
            (0.7071068, 0.0, 0.0, 0.7071068),
        ),
    ],
    ids=["box", "lying_cylinder"],
)
def test_an_object_against_a_wall_is_dragged_off_it_and_can_then_be_grasped(
    cell: Cell, spec: ObjectSpec, quat: tuple[float, ...]
) -> None:
    x_wall, y, floor = wall(cell)
    half = 0.02  # the box's half width and the cylinder's radius [m]
    result = push_once(cell, [(spec, (x_wall + half + 0.0005, y, floor + half + 0.001), quat)])
    assert result["grasps_before"] == 0  # against the wall nothing fits around it
    push = result["push"]
    assert push is not None and push.policy == "wall_drag"
    dx, dy, _ = result["moved"][spec.name]
    # Away from the -x wall: the drag is 4 cm; the lying cylinder rolls under the fingertips and
    # moves about half of it (19.96 mm at the published speed limits, 20.2 mm at half of them).
    assert dx > 0.018 and abs(dy) < 0.01
    assert result["seen_moving"]  # the controller's verdict from depth alone agrees
    assert result["grasps_after"] > 0


def test_a_squeezed_pair_is_sheared_apart(cell: Cell) -> None:
    b = cell.config.layout.pick_bin
    cx, cy, floor = b.center[0], b.center[1], b.floor_thickness
    pair = [
        (
            ObjectSpec("left", "box", "box", (0.05, 0.09, 0.04), "", RED),
            (cx - 0.0255, cy, floor + 0.021),
            (0, 0, 0, 1.0),
        ),
        (
            ObjectSpec("right", "box", "box", (0.05, 0.09, 0.04), "", (0.1, 0.8, 0.1, 1.0)),
            (cx + 0.0255, cy, floor + 0.021),
            (0, 0, 0, 1.0),
        ),
    ]
    result = push_once(cell, pair)
    assert result["push"] is not None and result["push"].policy == "boundary_shear"
    moved = sorted(float(np.linalg.norm(v[:2])) for v in result["moved"].values())
    assert moved[0] < 0.01 and moved[1] > 0.04  # one slid along the other, that one stayed
    assert result["seen_moving"] and result["grasps_after"] > 0


def test_a_sphere_in_a_corner_is_dragged_out_of_it_diagonally(cell: Cell) -> None:
    """A 50 mm ball in the bin's corner: the fingertips by the corner on its top, drawn away from
    both walls; it rolls out and can then be grasped."""
    b = cell.config.layout.pick_bin
    x0, y0 = b.center[0] - b.inner_size[0] / 2, b.center[1] - b.inner_size[1] / 2
    ball = ObjectSpec("ball", "round", "sphere", (0.025, 0.0, 0.0), "", RED)
    result = push_once(cell, [(ball, (x0 + 0.026, y0 + 0.026, b.floor_thickness + 0.026), (0, 0, 0, 1.0))])
    assert result["grasps_before"] == 0
    push = result["push"]
    assert push is not None and push.policy == "wall_drag"
    assert push.direction == pytest.approx(np.array([1.0, 1.0]) / np.sqrt(2.0), abs=1e-6)
    dx, dy, _ = result["moved"]["ball"]
    assert dx > 0.01 and dy > 0.01
    assert result["seen_moving"] and result["grasps_after"] > 0


def test_a_box_of_a_packed_block_is_dragged_until_a_finger_fits_beside_it(cell: Cell) -> None:
    """Four 55 x 40 x 30 mm boxes in a 2 x 2 block, 12 mm apart (boxes40's gaps): too tight for
    a 12 mm finger beside any of them, too far apart to shear, no room for a floor-level pusher
    between them. The gap drag draws one off its neighbours along an axis until a finger fits on
    both sides; then it is grasped."""
    b = cell.config.layout.pick_bin
    cx, cy, floor = b.center[0], b.center[1], b.floor_thickness
    size, gap = (0.055, 0.04, 0.03), 0.012
    block = [
        (
            ObjectSpec(f"box_{i}", "box", "box", size, "", RED),
            (cx + sx * (size[0] + gap) / 2, cy + sy * (size[1] + gap) / 2, floor + size[2] / 2 + 0.001),
            (0.0, 0.0, 0.0, 1.0),
        )
        for i, (sx, sy) in enumerate(((-1, -1), (-1, 1), (1, -1), (1, 1)))
    ]
    result = push_once(cell, block)
    assert result["grasps_before"] == 0
    push = result["push"]
    assert push is not None and push.policy == "gap_drag"
    moved = sorted(float(np.linalg.norm(v[:2])) for v in result["moved"].values())
    assert moved[-1] > 0.015 and moved[-2] < 0.005  # one box drawn off the block, the rest stay
    assert result["seen_moving"] and result["grasps_after"] > 0
