"""Pick plans: segments join without jumps, the lift hands its motion to the transfer, limits hold."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core import StepName
from core.gripper import HandModel, grasp_frame
from motion.collision import CellBox, CellCollisionModel, layout_boxes
from motion.errors import MotionError
from motion.plan import Carry, PlanParams, plan_pick
from motion.push_plan import plan_push
from tests.motion.sampled import assert_within
from tests.motion.test_ik import cell


def rig_place(layout) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Where the cell releases (the controller's place point: 4 cm above the place bin's floor)."""
    place = layout.place_bin
    return np.array([*place.center, place.floor_thickness + 0.04])


def test_lift_and_transfer_join_in_motion_and_segments_are_continuous() -> None:
    kin, layout = cell("ur5")
    b, place = layout.pick_bin, layout.place_bin  # type: ignore[attr-defined]
    handed_over = 0
    for yaw in (-1.2, -0.4, 0.3, 1.0):
        plan = plan_pick(
            kin,
            None,
            np.array(kin.spec.observe),
            grasp_frame(np.array([b.center[0], b.center[1], 0.03]), yaw),
            0.06,
            np.array([place.center[0], place.center[1], 0.05]),
            PlanParams(),
        )
        lift, transfer = plan.step("lift").trajectory, plan.step("transfer").trajectory
        assert lift is not None and transfer is not None
        # The transfer starts from exactly the lift's final motion (at rest or not).
        np.testing.assert_allclose(transfer.velocities[0], lift.velocities[-1], atol=1e-9)
        handed_over += bool(np.abs(lift.velocities[-1]).max() > 0.01)
        moves = [s.trajectory for s in plan.steps if s.trajectory is not None]
        for a, c in itertools.pairwise(moves):
            np.testing.assert_allclose(c.positions[0], a.positions[-1], atol=1e-6)
        for traj in moves:
            assert np.all(np.abs(traj.velocities) <= kin.limits.velocity + 1e-6)
    assert handed_over >= 1  # the lift hands its motion over to the transfer


@pytest.mark.parametrize("robot", ["ur5", "baxter", "yumi"])
def test_every_planned_pick_holds_the_joint_limits_read_off_its_samples(robot: str) -> None:
    """Picks one after the other (each from the last one's release, blended hand-overs, tilted
    grasps): positions, velocities and accelerations from the samples alone stay in the limits."""
    kin, layout = cell(robot)
    hand = HandModel(kin.spec.gripper, approach_m=PlanParams().pregrasp_height_m)
    collision = CellCollisionModel(kin, layout_boxes(layout), hand)
    b = layout.pick_bin  # type: ignore[attr-defined]
    place = rig_place(layout)  # type: ignore[arg-type]
    rng = np.random.default_rng(7)
    q = np.array(kin.spec.observe)
    planned = 0
    for _ in range(8):
        x, y = np.asarray(b.center) + rng.uniform(-0.25, 0.25, 2) * np.asarray(b.inner_size)
        tilt = float(np.deg2rad(rng.choice([0.0, 15.0, -20.0])))
        T = grasp_frame(np.array([x, y, b.floor_thickness + 0.03]), float(rng.uniform(-1.5, 1.5)), tilt)
        carry = Carry.of(layout, (0.07, 0.07), 0.03, float(rng.uniform(0.0, 0.06)))  # type: ignore[arg-type]
        try:
            plan = plan_pick(kin, collision, q, T, 0.06, place, PlanParams(), carry, 0.085)
        except MotionError:
            continue
        planned += 1
        moves = {s.name: s.trajectory for s in plan.steps if s.trajectory is not None}
        for move in moves.values():
            assert_within([move], kin.limits)
        for before, after in ((StepName.PREGRASP, StepName.APPROACH), (StepName.LIFT, StepName.TRANSFER)):
            assert_within([moves[before], moves[after]], kin.limits)  # across the hand-overs
        q = plan.step(StepName.TRANSFER).trajectory.positions[-1]  # type: ignore[union-attr]
    assert planned >= 5


def test_the_transfer_is_as_low_as_the_carried_object_clears_the_bins() -> None:
    kin, layout = cell("ur5")
    hand = HandModel(kin.spec.gripper, approach_m=PlanParams().pregrasp_height_m)
    collision = CellCollisionModel(kin, layout_boxes(layout), hand)
    b = layout.pick_bin  # type: ignore[attr-defined]
    T = grasp_frame(np.array([b.center[0], b.center[1], b.floor_thickness + 0.03]), 0.3)
    place = rig_place(layout)  # type: ignore[arg-type]

    def lift_top(below: float, contents: float) -> float:
        carry = Carry.of(layout, (0.06, 0.06), below, contents)  # type: ignore[arg-type]
        plan = plan_pick(kin, collision, np.array(kin.spec.observe), T, 0.06, place, PlanParams(), carry)
        return float(kin.fk(plan.step(StepName.LIFT).trajectory.positions[-1])[2, 3])  # type: ignore[union-attr]

    rim = b.floor_thickness + b.wall_height
    short, long, crowded = lift_top(0.02, 0.0), lift_top(0.12, 0.0), lift_top(0.02, 0.15)
    assert rim + 0.02 < short < PlanParams().safe_height_m  # a short object: low over the rim
    assert long > short + 0.05 and crowded > short + 0.04  # taller, or over taller neighbours
    # The carried object itself is in the collision model: a box hanging 12 cm below a TCP just
    # above the rim meets the wall.
    q_low = (
        plan_pick(kin, collision, np.array(kin.spec.observe), T, 0.06, place, PlanParams())
        .step(StepName.APPROACH)
        .trajectory.positions[-1]
    )  # type: ignore[union-attr]
    assert collision.held_collision(q_low, (0.06, 0.06), 0.12, []) is not None
    assert collision.held_collision(q_low, (0.06, 0.06), 0.0, []) is None


def test_the_fingers_close_beside_a_pushs_first_move_only_where_that_sweep_is_clear() -> None:
    """A push's fingers close during its move to the pre-grasp; a post that the fingers touch
    anywhere on their way, where that move starts, makes them close first."""
    kin, layout = cell("ur5")
    gripper = kin.spec.gripper
    hand = HandModel(gripper, approach_m=PlanParams().pregrasp_height_m)
    b = layout.pick_bin  # type: ignore[attr-defined]
    start = np.array([*b.center, b.floor_thickness + 0.02])
    T_start, end = grasp_frame(start, 0.3, 0.0), start + np.array([0.06, 0.0, 0.0])
    q0 = np.array(kin.spec.observe)
    T0 = kin.fk(q0)
    beside_open_finger = np.eye(4)
    beside_open_finger[:3, 3] = T0[:3, 3] + T0[:3, 0] * (gripper.max_width_m / 2 + 0.004)
    boxes = layout_boxes(layout)
    post = CellBox("post", (0.004, 0.004, 0.004), beside_open_finger)
    with_post = CellCollisionModel(kin, [*boxes, post], hand)
    with_post.set_opening(gripper.max_width_m)
    assert with_post.first_collision(q0) is not None
    with_post.set_opening(gripper.closed_width_m)
    assert with_post.first_collision(q0) is None

    clear = CellCollisionModel(kin, boxes, hand)
    beside = plan_push(kin, clear, q0, T_start, end, PlanParams(), gripper.max_width_m)
    first = plan_push(kin, with_post, q0, T_start, end, PlanParams(), gripper.max_width_m)
    closed = plan_push(kin, with_post, q0, T_start, end, PlanParams(), gripper.closed_width_m)
    assert [s.name for s in beside.steps[:2]] == [StepName.CLOSE, StepName.PREGRASP]
    assert beside.steps[0].overlap and not first.steps[0].overlap and closed.steps[0].overlap

    # A post that only the fingers on their way reach, neither the open nor the closed ones.
    on_the_way = np.eye(4)
    on_the_way[:3, 3] = T0[:3, 3] - T0[:3, 0] * (gripper.max_width_m / 4 + gripper.finger_size_m[0] / 2)
    between = CellCollisionModel(kin, [*boxes, CellBox("post", (0.004, 0.004, 0.004), on_the_way)], hand)
    for width, hits in ((gripper.max_width_m, False), (gripper.max_width_m / 2, True), (0.0, False)):
        between.set_opening(width)
        assert (between.first_collision(q0) is not None) == hits
    assert not plan_push(kin, between, q0, T_start, end, PlanParams(), gripper.max_width_m).steps[0].overlap
