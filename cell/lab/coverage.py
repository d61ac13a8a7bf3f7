"""Grasp coverage of seeded sim piles: the share of visible objects that get a grasp the cell
could execute.

An object counts as covered when one of the frame's validated grasps has its centre on the
object and both finger faces off it (the opening spans it) and the planner accepts it: a whole
pick planned from the observe pose, reach, limits and the cell's collision model with the same
gripper model that validated it. The sim camera's segmentation image (ground truth) scores what
perception returned; it never feeds perception. ``cell coverage`` and
``tests/perception/test_sim_piles.py`` run this.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from cell.config import CellConfig
from cell.executive.rig import place_position
from cell.executive.skills.plan import PLANNER_REJECTION
from cell.hand import config_hand, config_robot
from core import CameraIntrinsics
from core.errors import DriverError
from drivers.sim.camera import SimKinectCamera
from drivers.sim.scene import generate_scene
from drivers.sim.world import SimWorld
from motion.collision import CellCollisionModel, layout_boxes
from motion.errors import MotionError
from motion.kinematics import ArmKinematics
from motion.plan import plan_pick
from motion.robots import robot_spec
from perception.background import make_background
from perception.geometry import project
from perception.pipeline import GraspDetector
from perception.types import GraspPose

MIN_VISIBLE_PX = 150  # an object mostly hidden under others is not expected to be graspable yet
PLAN_TRIES = 20  # grasps on one object planned before it counts as missed (the controller's grasp_tries)


@dataclass(frozen=True)
class ObjectCoverage:
    """One visible object of one scene.

    Attributes:
        seed: Scene seed. name: The object's spec name.
        visible_px: Its pixels in the segmentation image.
        covered: A validated grasp lies on it, spans it, and the planner accepts it.
        rejected: Rejection reasons of the candidates centred on it, with counts; grasps on it
            the planner refused count as ``planner_<kind>``.
    """

    seed: int
    name: str
    visible_px: int
    covered: bool
    rejected: dict[str, int]


def grasp_pixels(
    grasps: list[GraspPose], T_world_camera: npt.NDArray[np.float64], K: CameraIntrinsics
) -> list[tuple[tuple[int, int], list[tuple[int, int]]]]:
    """Each grasp's centre at its object's top and its two finger faces, as image pixels (u, v)."""
    T_camera_world = np.linalg.inv(T_world_camera)
    out = []
    for pose in grasps:
        top = pose.position + np.array([0.0, 0.0, pose.approach_depth])
        centre = project((T_camera_world[:3, :3] @ top + T_camera_world[:3, 3])[None, :], K)[0]
        faces = [tuple(np.rint(face).astype(int).tolist()) for face in pose.rect.finger_centres()]
        out.append((tuple(np.rint(centre).astype(int).tolist()), faces))
    return out


def on_object(
    centre: tuple[int, int], faces: list[tuple[int, int]], seg: npt.NDArray[np.int32], body: int
) -> bool:
    """The grasp's centre pixel lies on ``body`` and both finger faces lie off it."""
    h, w = seg.shape
    u, v = centre
    if not (0 <= u < w and 0 <= v < h) or seg[v, u] != body:
        return False
    return not any(0 <= fu < w and 0 <= fv < h and seg[fv, fu] == body for fu, fv in faces)


class PickPlanner:
    """Plans whole picks of a config's arm from its observe pose, as the controller would."""

    def __init__(self, config: CellConfig, T_world_base: npt.NDArray[np.float64]) -> None:
        hand = config_hand(config)
        self.kin = ArmKinematics(robot_spec(config_robot(config)), T_world_base)
        self.collision = CellCollisionModel(self.kin, layout_boxes(config.layout), hand)
        self.place = place_position(config.layout)
        self.params = config.motion

    def refusal(self, grasp: GraspPose) -> str:
        """ "" when the planner accepts ``grasp``, else its failure kind."""
        try:
            plan_pick(
                self.kin,
                self.collision,
                np.array(self.kin.spec.observe),
                grasp.tcp_pose(),
                grasp.opening,
                self.place,
                self.params,
            )
        except MotionError as exc:
            return exc.kind.value
        return ""


async def pile_coverage(
    world: SimWorld,
    camera: SimKinectCamera,
    config: CellConfig,
    planner: PickPlanner,
    seeds: Iterable[int],
    objects: int = 8,
) -> list[ObjectCoverage]:
    """Coverage of every visible object of the seeded ``objects``-object piles.

    The camera's noise is reseeded per scene (as ``cell detect`` does), so a scene's figure does
    not depend on which scenes ran before it. Ranking does not change coverage, so the cheap
    heuristic scorer stands in for the configured one.
    """
    params = config.perception.model_copy(update={"scorer": "heuristic"})
    world.rebuild()
    background = make_background([await camera.capture() for _ in range(3)], params.background)
    detector = GraspDetector(params, background, config_hand(config), config.layout.pick_bin)
    rows: list[ObjectCoverage] = []
    for seed in seeds:
        camera.reseed(seed)
        generate_scene(world, seed, "pile", objects)
        frame = await camera.capture()
        seg = camera.last_segmentation
        if seg is None:
            raise DriverError(camera.name, "the sim camera kept no segmentation image")
        result = detector.detect(frame)
        pixels = grasp_pixels(result.grasps, frame.T_world_camera, frame.intrinsics)
        h, w = seg.shape
        centre_ids = [
            seg[min(max(round(r.rect.center[1]), 0), h - 1), min(max(round(r.rect.center[0]), 0), w - 1)]
            for r in result.rejected
        ]
        for obj in world.scene_objects:
            visible = int(np.count_nonzero(seg == obj.body_id))
            if visible < MIN_VISIBLE_PX:
                continue
            on_it = [r for r, body in zip(result.rejected, centre_ids, strict=True) if body == obj.body_id]
            reasons = Counter(r.reason.value for r in on_it)
            spanning = [
                g
                for g, (centre, faces) in zip(result.grasps, pixels, strict=True)
                if on_object(centre, faces, seg, obj.body_id)
            ]
            covered = False
            for grasp in spanning[:PLAN_TRIES]:
                refusal = planner.refusal(grasp)
                if not refusal:
                    covered = True
                    break
                reasons[PLANNER_REJECTION + refusal] += 1
            rows.append(ObjectCoverage(seed, obj.spec.name, visible, covered, dict(reasons)))
    return rows


def coverage_summary(rows: list[ObjectCoverage]) -> dict[str, Any]:
    """Covered / visible, and every miss with what rejected the candidates on it."""
    covered = sum(r.covered for r in rows)
    return {
        "visible": len(rows),
        "covered": covered,
        "fraction": round(covered / len(rows), 4) if rows else 0.0,
        "misses": [
            {"seed": r.seed, "object": r.name, "visible_px": r.visible_px, "rejected": r.rejected}
            for r in rows
            if not r.covered
        ],
    }
