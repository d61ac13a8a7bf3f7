"""The one gripper model at work: tilted grasps off a wall, flush grasps against one, fingertips
kept off the floor, and the planner's collision model agreeing with what perception validated.

The scenes are synthetic depth frames of the default layout's pick bin (its floor, and its
walls' rims seen from above) under the synthetic camera, with boxes placed at known distances
from a wall.
"""

from __future__ import annotations

import numpy as np
import pytest

from core import CellLayout
from core.gripper import HandModel, grasp_frame
from motion.collision import CellCollisionModel, layout_boxes
from motion.errors import PlanCollision
from motion.kinematics import ArmKinematics
from motion.plan import plan_pick
from motion.robots import robot_spec
from perception.background import DepthBackground
from perception.geometry import deproject
from perception.gripper import GraspParams
from perception.hand_fit import BinBounds, HandFit
from perception.pipeline import GraspDetector, PerceptionParams
from perception.types import GraspKind, GraspPose
from tests.perception.synthetic import HAND, T_DOWN, K, frame

LAYOUT = CellLayout()
BIN = LAYOUT.pick_bin
BOUNDS = BinBounds.of(BIN)
CAMERA_Z = T_DOWN[2, 3]
# World xy of every pixel on the bin floor's plane (the camera looks straight down).
_UV = np.stack(np.meshgrid(np.arange(K.width), np.arange(K.height)), axis=-1).astype(float)
_XYZ = deproject(_UV, np.full(_UV.shape[:2], CAMERA_Z - BOUNDS.floor_z), K) @ T_DOWN[:3, :3].T + T_DOWN[:3, 3]
X, Y = _XYZ[..., 0], _XYZ[..., 1]


def bin_depth() -> np.ndarray:
    """The empty bin: its floor, the walls' rims (10 mm wide) and the table around it."""
    depth = np.full(X.shape, CAMERA_Z, np.float32)  # the table, z = 0
    inner = (BOUNDS.lo[0] <= X) & (BOUNDS.hi[0] >= X) & (BOUNDS.lo[1] <= Y) & (BOUNDS.hi[1] >= Y)
    t = BIN.wall_thickness
    outer = (
        (BOUNDS.lo[0] - t <= X) & (BOUNDS.hi[0] + t >= X) & (BOUNDS.lo[1] - t <= Y) & (BOUNDS.hi[1] + t >= Y)
    )
    depth[outer & ~inner] = CAMERA_Z - BOUNDS.rim_z
    depth[inner] = CAMERA_Z - BOUNDS.floor_z
    return depth


def with_box(
    depth: np.ndarray, centre: tuple[float, float], size: tuple[float, float], height: float
) -> np.ndarray:
    """A box standing on the bin floor, axis-aligned, ``size`` (x, y) [m] at ``centre`` [m]."""
    out = depth.copy()
    box = (np.abs(X - centre[0]) <= size[0] / 2) & (np.abs(Y - centre[1]) <= size[1] / 2)
    out[box] = CAMERA_Z - BOUNDS.floor_z - height
    return out


def detect(depth: np.ndarray, params: PerceptionParams | None = None) -> list[GraspPose]:
    params = params or PerceptionParams(scorer="heuristic")
    detector = GraspDetector(params, DepthBackground([frame(bin_depth())]), HAND, BIN)
    return detector.detect(frame(depth)).grasps


def fits(pose: GraspPose, fit: HandFit) -> bool:
    T = pose.tcp_pose()[None]
    return not fit.outside_bin(T, np.array([pose.opening]))[0]


FIT = HandFit(HAND, GraspParams(), BOUNDS)
WALL_Y = BOUNDS.lo[1]  # the -y wall's inner face [m]


BESIDE_WALL = ((BIN.center[0], WALL_Y + 0.035), (0.03, 0.05), 0.04)  # centre, size, height [m]


def test_a_box_beside_a_wall_is_grasped_tilted_away_from_it() -> None:
    """A 30 x 50 mm box whose centre is 35 mm from the -y wall: closing across its 30 mm the palm
    (90 mm across the fingers) would meet the wall; closing along its 50 mm a finger would not
    fit in the 10 mm gap. Tilted about the closing axis, the palm leans off the wall."""
    grasps = detect(with_box(bin_depth(), *BESIDE_WALL))
    assert grasps
    best = grasps[0]
    assert best.kind is GraspKind.TILTED
    assert 0 < abs(best.tilt) <= np.deg2rad(25.0) + 1e-9
    back = -best.tcp_pose()[:3, 2]  # from the fingertips up to the palm
    assert back[1] > 0.1  # the palm leans towards the bin's centre, away from the wall
    assert fits(best, FIT)
    upright = GraspPose(
        best.position, best.yaw, best.opening, best.approach_depth, best.object_height, 0.0, best.rect
    )
    assert not fits(upright, FIT)  # the same grasp vertical would put the palm into the wall
    for grasp in grasps:  # every grasp returned fits the hand model
        assert fits(grasp, FIT)


def test_a_long_box_close_to_a_wall_gets_a_flush_grasp() -> None:
    """A 100 x 30 mm box along the -y wall, 15 mm off it: too long to close along, and the gap
    is too narrow for a finger with the usual margins; flush, the wall-side finger runs along
    the wall with the opening narrowed."""
    centre = (BIN.center[0], WALL_Y + 0.015 + 0.015)
    grasps = detect(with_box(bin_depth(), centre, (0.10, 0.03), 0.04))
    flush = [g for g in grasps if g.kind is GraspKind.FLUSH]
    assert flush, [g.kind for g in grasps]
    p = GraspParams()
    for g in flush:
        assert abs(np.cos(g.yaw)) < 0.5  # closing across the wall
        assert g.opening < 0.030 + 2 * p.contact_margin_m  # narrowed on the wall's side
        assert fits(
            g, HandFit(HAND, p.model_copy(update={"wall_margin_m": p.flush_wall_margin_m - 1e-4}), BOUNDS)
        )
    # Without flush grasps (margins that leave no room) nothing fits this box.
    none = PerceptionParams(scorer="heuristic", grasp=GraspParams(flush_contact_m=p.contact_margin_m))
    assert not [
        g
        for g in detect(with_box(bin_depth(), centre, (0.10, 0.03), 0.04), none)
        if g.kind is GraspKind.FLUSH
    ]


def test_fingertips_stay_above_the_floor_on_a_thin_object() -> None:
    grasps = detect(with_box(bin_depth(), BIN.center, (0.05, 0.03), 0.012))
    assert grasps
    for g in grasps:
        tips = HAND.finger_tips(g.opening) @ g.tcp_pose()[:3, :3].T + g.position
        assert tips[:, 2].min() >= BOUNDS.floor_z + GraspParams().floor_margin_m - 1e-6


def test_the_planner_accepts_what_perception_validated_and_refuses_the_vertical_twin() -> None:
    """One model: the tilted grasp off the wall plans; the same grasp vertical collides with the
    wall in the planner too."""
    best = detect(with_box(bin_depth(), *BESIDE_WALL))[0]
    assert best.kind is GraspKind.TILTED
    kin = ArmKinematics(robot_spec("ur5"))
    hand = HandModel(kin.spec.gripper)
    collision = CellCollisionModel(kin, layout_boxes(LAYOUT), hand)
    place = np.array([*LAYOUT.place_bin.center, 0.05])
    plan = plan_pick(kin, collision, np.array(kin.spec.observe), best.tcp_pose(), best.opening, place)
    np.testing.assert_allclose(
        kin.fk(plan.step("approach").trajectory.positions[-1])[:3, 3], best.position, atol=2e-3
    )  # type: ignore[union-attr]
    with pytest.raises(PlanCollision) as info:
        plan_pick(
            kin,
            collision,
            np.array(kin.spec.observe),
            grasp_frame(best.position, best.yaw),
            best.opening,
            place,
        )
    assert "pick_bin_wall" in info.value.pair[1]


def test_the_planner_places_the_fingers_at_the_planned_opening() -> None:
    """A grasp closing across the -y wall with a 40 mm opening whose fingers stand 10 mm off the
    wall: fully open (85 mm) the wall-side finger would be inside the wall; at the planned opening
    (plus the model's margin) the plan is accepted."""
    kin = ArmKinematics(robot_spec("ur5"))
    collision = CellCollisionModel(kin, layout_boxes(LAYOUT), HandModel(kin.spec.gripper))
    opening = 0.040
    thickness = kin.spec.gripper.finger_size_m[0]
    y = WALL_Y + 0.010 + thickness + 0.5 * float(collision.hand.modelled_width(np.array(opening)))
    T = grasp_frame(np.array([BIN.center[0], y, BOUNDS.floor_z + 0.02]), np.pi / 2)
    place = np.array([*LAYOUT.place_bin.center, 0.05])
    plan_pick(kin, collision, np.array(kin.spec.observe), T, opening, place)
    with pytest.raises(PlanCollision) as info:
        plan_pick(kin, collision, np.array(kin.spec.observe), T, kin.spec.gripper.max_width_m, place)
    assert info.value.pair[0].startswith("gripper_finger") and "pick_bin_wall" in info.value.pair[1]
