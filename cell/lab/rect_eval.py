"""``cell evaluate``: each detector's top-ranked grasp on the dataset's held-out test scenes, by the
seeds' rectangle metric and by a grasp trial in simulation.

Every test scene of ``cell dataset`` is made again from its seed (the frame is the one the
dataset holds: checked), and each detector — the analytic pipeline, seed 003's GRPN, seed 004's
regression — runs the cell's whole perception on it (validation against depth, hand model and
bin included). Its top-ranked grasp is scored twice:

- **rectangle metric** (the seeds' own, IoU > 0.25 and angle error < 30 degrees) against the
  scene's held rectangles. Those are grasps the analytic pipeline proposed and the hand held, so
  the metric favours the analytic pipeline: a network's grasp that holds but matches none of
  them counts as a miss;
- **grasp trial**: the free-floating hand (:mod:`cell.lab.grasp_trial`) tries that grasp, which
  judges every detector the same way (the seeds' physical grasps, here in simulation).

Rates carry Wilson 95 % intervals; a scene where a detector returns no grasp counts as a miss.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cell.camera_view import pick_bin_roi
from cell.lab.grasp_dataset import SEED_BASE, SPLITS
from cell.lab.grasp_trial import HandTrials
from cell.lab.scenario_score import wilson_interval
from core.gripper import HandModel
from core.layout import CellLayout
from drivers.sim.camera import SimKinectCamera
from drivers.sim.scene import generate_scene
from drivers.sim.world import SimWorld
from perception.background import make_background
from perception.pipeline import DetectorName, GraspDetector, PerceptionParams
from perception.rect_data import load_background, load_scenes, rect_row
from perception.rotated import matches


def _rate(hits: int, n: int) -> dict[str, Any]:
    interval = wilson_interval(hits, n)
    return {"hits": hits, "scenes": n, "rate": hits / n if n else None, "interval": interval}


async def evaluate(
    world: SimWorld,
    camera: SimKinectCamera,
    hand: HandModel,
    perception: PerceptionParams,
    layout: CellLayout,
    data: Path,
    detectors: Sequence[DetectorName],
    grip_force_n: float,
    objects: int = 8,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Score each of ``detectors`` on ``data``'s test scenes; the result as a JSON-able dict.

    Raises:
        ValueError: A regenerated scene's frame differs from the dataset's (another config or
            code than the dataset was made with).
    """
    test = load_scenes(data / "test_frames.npz")
    background = make_background(load_background(data / "background.npz"), perception.background)
    world.rebuild()
    base_scene = world.params.scene
    world.params = world.params.model_copy(
        update={"scene": base_scene.model_copy(update={"object_set": SPLITS["test"], "kind": "pile"})}
    )
    by_name = {
        name: GraspDetector(
            perception.model_copy(update={"detector": name}), background, hand, layout.pick_bin
        )
        for name in detectors
    }
    trials = HandTrials(world, hand.spec, grip_force_n)
    rect_hits = dict.fromkeys(detectors, 0)
    held = dict.fromkeys(detectors, 0)
    none = dict.fromkeys(detectors, 0)
    latency: dict[str, list[float]] = {name: [] for name in detectors}
    try:
        for i, seed in enumerate(test.seeds.tolist()):
            if seed < SEED_BASE["test"]:
                raise ValueError(f"{data}: scene seed {seed} is not a test seed")
            generate_scene(world, seed, "pile", objects)
            camera.reseed(seed)
            frame = await camera.capture()
            if not np.array_equal(np.nan_to_num(frame.depth), np.nan_to_num(test.frames[i].depth)):
                raise ValueError(f"test scene {seed}: the frame differs from the dataset's (another config?)")
            truth = test.positives(i)
            roi = pick_bin_roi(layout, frame)
            for name, detector in by_name.items():
                detector.roi = roi
                detection = detector.detect(frame)
                latency[name].append(sum(detection.timings_ms.values()))
                if not detection.grasps:
                    none[name] += 1
                    continue
                top = detection.grasps[0]
                rect_hits[name] += bool(matches(np.array(rect_row(top.rect)), truth)[0])
                held[name] += int(trials.run(top))
            if progress is not None:
                progress(i + 1, len(test.frames))
    finally:
        world.params = world.params.model_copy(update={"scene": base_scene})
    n = len(test.frames)
    return {
        "benchmark": "rectangles",
        "data": str(data),
        "test_scenes": n,
        "held_rectangles": int(test.held.sum()),
        "detectors": {
            name: {
                "rectangle_metric": _rate(rect_hits[name], n),
                "grasp_trial": _rate(held[name], n),
                "no_grasp_scenes": none[name],
                "perception_p50_ms": round(float(np.median(latency[name])), 2),
            }
            for name in detectors
        },
    }
