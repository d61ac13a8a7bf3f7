"""The place bin's spots: spread releases, piles counted, releases above them, and the depart."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cell.config import CellConfig, load_config
from cell.executive.place_fill import SPOT_INSET_M, PlaceFill, reachable_spots, spot_grid, wall_distance
from cell.executive.rig import place_position
from core import StepName, T_from_xyz_rpy
from motion.kinematics import ArmKinematics
from motion.plan import Carry, plan_pick
from motion.release import DEPART_MARGIN_M
from motion.robots import robot_spec
from tests.cell.fakes import REPO, ROBOTS


def kinematics(robot: str) -> tuple[ArmKinematics, CellConfig]:
    config = load_config(REPO / "configs" / f"{robot}_sim.yaml")
    arm = config.drivers["arm"].params
    return ArmKinematics(robot_spec(robot), T_from_xyz_rpy(arm.base_xyz, arm.base_rpy)), config


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_spot_lies_inside_the_place_bin_and_the_arm_reaches_each(robot: str) -> None:
    kin, config = kinematics(robot)
    b = config.layout.place_bin
    grid = spot_grid(config.layout)
    assert len(grid) >= 9  # a 3 x 3 grid at least in every shipped place bin
    assert np.allclose(grid[0], b.center)  # the most central first
    distances = [np.hypot(*(xy - np.array(b.center))) for xy in grid]
    assert distances == sorted(distances)
    for xy in grid:
        assert wall_distance(xy, config.layout) >= SPOT_INSET_M - 1e-9
    release_z = float(place_position(config.layout)[2]) + config.motion.place_height_m
    reached = reachable_spots(kin, config.layout, release_z)
    assert len(reached) == len(grid)


def test_the_next_spot_is_the_least_loaded_and_an_object_on_its_way_counts() -> None:
    fill = PlaceFill([np.array([0.0, 0.0]), np.array([0.1, 0.0]), np.array([0.2, 0.0])], [0.1, 0.08, 0.04])
    order = []
    for _ in range(6):
        spot = fill.choose(0.02)
        order.append(spot)
        fill.released(spot, 0.03)
    assert order == [0, 1, 2, 0, 1, 2]  # each spot once before any twice, the most central first
    assert fill.pile_m(0) == pytest.approx(0.06)
    assert fill.choose(0.02, pending=(0, 0.05)) == 1  # the pick being placed at 0 loads it
    assert fill.pile_m(1, pending=(1, 0.05)) == pytest.approx(0.11)
    assert fill.nearest(np.array([0.19, 0.01, 0.3])) == 2
    fill.released(0, 0.05)  # the centre now the most loaded: a large object still goes only there
    assert fill.choose(0.075) == 0  # room for 0.075 + 0.01: spot 0 alone (1 and 2 too near a wall)
    assert fill.choose(0.05) == 1  # a smaller one fits at 1, the least loaded of those with room
    assert fill.choose(0.2) == 0  # room nowhere: the most central spot


def test_the_release_clears_the_pile_at_its_spot_as_it_clears_the_rim() -> None:
    _, config = kinematics("ur5")
    layout, motion = config.layout, config.motion
    place_z = float(place_position(layout)[2])
    bare = Carry.of(layout, (0.04, 0.04), 0.02, 0.0)
    rim = layout.place_bin.floor_thickness + layout.place_bin.wall_height
    assert bare.release_z(place_z, motion) == pytest.approx(
        np.clip(rim + 0.02 + motion.clearance_m, place_z, place_z + motion.place_height_m)
    )
    wall = layout.place_bin.wall_height
    low_pile = Carry.of(layout, (0.04, 0.04), 0.02, 0.0, place_pile_m=wall - 0.005)  # up to the rim
    assert low_pile.release_z(place_z, motion) == pytest.approx(bare.release_z(place_z, motion))
    tall = Carry.of(layout, (0.04, 0.04), 0.02, 0.0, place_pile_m=wall + 0.01)  # a pile over the rim
    top = rim + 0.01
    assert tall.release_z(place_z, motion) == pytest.approx(
        min(top + 0.02 + motion.clearance_m, place_z + motion.place_height_m)
    )
    towering = Carry.of(layout, (0.04, 0.04), 0.02, 0.0, place_pile_m=0.5)  # never above the place height
    assert towering.release_z(place_z, motion) == pytest.approx(place_z + motion.place_height_m)


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_fingers_rise_straight_up_before_leaving_a_spot_where_something_lies(robot: str) -> None:
    kin, config = kinematics(robot)
    layout, motion = config.layout, config.motion
    spec = kin.spec
    observe = np.array(spec.observe)
    centre = layout.pick_bin.center
    T_grasp = np.eye(4)
    T_grasp[:3, :3] = np.diag([1.0, -1.0, -1.0])  # vertical, pointing down
    T_grasp[:3, 3] = (*centre, layout.pick_bin.floor_thickness + 0.02)
    wall = layout.place_bin.wall_height
    for pile, departs in ((0.0, False), (wall + 0.2, True)):  # a bare spot; a pile the release cannot clear
        carry = replace(Carry.of(layout, (0.04, 0.04), 0.02, 0.0, place_pile_m=pile), held_above_m=0.02)
        plan = plan_pick(kin, None, observe, T_grasp, 0.04, place_position(layout), motion, carry)
        names = [s.name for s in plan.steps]
        assert (StepName.DEPART in names) is departs
        if departs:
            depart = plan.step(StepName.DEPART).trajectory
            assert depart is not None
            start, end = kin.fk(depart.positions[0]), kin.fk(depart.positions[-1])
            rise = spec.gripper.finger_size_m[2] + DEPART_MARGIN_M
            assert end[:3, 3] - start[:3, 3] == pytest.approx([0.0, 0.0, rise], abs=1e-3)
            assert names.index(StepName.DEPART) == names.index(StepName.RELEASE) + 1
            retreat = plan.step(StepName.RETREAT).trajectory
            assert retreat is not None and np.allclose(retreat.positions[0], depart.positions[-1])
