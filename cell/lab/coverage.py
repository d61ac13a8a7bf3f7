"""Grasp coverage of seeded sim piles: the share of visible objects that get a validated grasp.

An object counts as covered when one of the frame's validated grasps has its centre on the
object and both finger faces off it (the opening spans it). The sim camera's segmentation image
(ground truth) scores what perception returned; it never feeds perception. ``cell coverage``
and ``tests/perception/test_sim_piles.py`` run this.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from core import CameraIntrinsics
from core.errors import DriverError
from drivers.sim.camera import SimKinectCamera
from drivers.sim.scene import generate_scene
from drivers.sim.world import SimWorld
from perception.background import make_background
from perception.geometry import project
from perception.pipeline import GraspDetector, PerceptionParams
from perception.types import GraspPose

MIN_VISIBLE_PX = 150  # an object mostly hidden under others is not expected to be graspable yet


@dataclass(frozen=True)
class ObjectCoverage:
    """One visible object of one scene.

    Attributes:
        seed: Scene seed. name: The object's spec name.
        visible_px: Its pixels in the segmentation image.
        covered: A validated grasp lies on it and spans it.
        rejected: Rejection reasons of the candidates centred on it, with counts.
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


async def pile_coverage(
    world: SimWorld,
    camera: SimKinectCamera,
    params: PerceptionParams,
    seeds: Iterable[int],
    objects: int = 8,
) -> list[ObjectCoverage]:
    """Coverage of every visible object of the seeded ``objects``-object piles.

    The camera's noise is reseeded per scene (as ``cell detect`` does), so a scene's figure does
    not depend on which scenes ran before it. Ranking does not change coverage, so the cheap
    heuristic scorer stands in for the configured one.
    """
    params = params.model_copy(update={"scorer": "heuristic"})
    world.rebuild()
    background = make_background([await camera.capture() for _ in range(3)], params.background)
    detector = GraspDetector(params, background)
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
            covered = any(on_object(centre, faces, seg, obj.body_id) for centre, faces in pixels)
            on_it = [r for r, body in zip(result.rejected, centre_ids, strict=True) if body == obj.body_id]
            reasons = Counter(r.reason.value for r in on_it)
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
