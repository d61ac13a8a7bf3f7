"""What the camera sees of a pick: the arm in or out of the bin's view, objects that left."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from cell.camera_view import CameraView, arm_in_view, objects_gone, split_for_capture
from cell.config import load_config
from cell.hardware import build_drivers, connected
from core.gripper import grasp_frame
from motion.collision import CellCollisionModel, layout_boxes
from motion.kinematics import ArmKinematics
from motion.plan import plan_pick
from motion.robots import robot_spec
from perception.background import DepthBackground
from perception.pipeline import GraspDetector, PerceptionParams
from perception.types import Detection
from tests.conftest import REPO
from tests.perception.synthetic import HAND, floor, frame, rect_mask, with_shape


@pytest.mark.parametrize("robot", ["ur5", "yumi"])
def test_the_arm_is_out_of_view_at_observe_and_in_it_over_the_bin(robot: str) -> None:
    config = load_config(REPO / "configs" / f"{robot}_sim.yaml")
    drivers = build_drivers(config)

    async def view_of() -> CameraView:
        async with connected(drivers):
            return CameraView.of(config.layout, await drivers.camera.capture())

    view = asyncio.run(view_of())
    assert drivers.arm is not None
    kin = ArmKinematics(robot_spec(robot), drivers.arm.model.T_world_base)
    radius = config.controller.arm_radius_m
    assert not arm_in_view(kin, np.array(kin.spec.observe), view, radius)
    b = config.layout.pick_bin
    place = np.array([*config.layout.place_bin.center, config.layout.place_bin.floor_thickness + 0.04])
    plan = plan_pick(
        kin,
        CellCollisionModel(kin, layout_boxes(config.layout), HAND),
        np.array(kin.spec.observe),
        grasp_frame(np.array([b.center[0], b.center[1], 0.04]), 0.3),
        0.04,
        place,
        config.motion,
    )
    close = plan.step("approach").trajectory
    assert close is not None and arm_in_view(kin, close.positions[-1], view, radius)
    steps, capture_at = split_for_capture(plan.steps, kin, view, radius)
    names = [s.name for s in steps]
    assert capture_at in names or capture_at is None
    if capture_at in ("transfer_out", "retreat_out"):
        out = steps[names.index(capture_at)].trajectory
        before = steps[names.index(capture_at) - 1].trajectory
        assert out is not None and before is not None
        assert not arm_in_view(kin, out.positions[0], view, radius)
        assert arm_in_view(kin, before.positions[-2], view, radius)


def detect(boxes: list[tuple[tuple[float, float], float]]) -> Detection:
    depth = floor()
    for centre, height in boxes:
        depth = with_shape(depth, rect_mask(centre, (40, 30), 0.0), height)
    detector = GraspDetector(PerceptionParams(), DepthBackground([frame(floor())]), HAND)
    return detector.detect(frame(depth))


def test_objects_gone_counts_what_left_not_what_moved() -> None:
    a, b = ((280.0, 240.0), 0.04), ((360.0, 240.0), 0.03)
    before = detect([a, b])
    grasped = next(r.label for r in before.regions if abs(r.centroid[0] - 280) < 5)
    shape = (480, 640)
    assert objects_gone(before, detect([b]), grasped, shape) == 1
    assert objects_gone(before, detect([]), grasped, shape) == 2
    pushed = ((360.0, 330.0), 0.03)  # the neighbour was shoved aside, not lifted
    assert objects_gone(before, detect([pushed]), grasped, shape) == 1
