"""``cell dataset``: labelled grasp patches from self-supervised trials in simulation.

Objects are split **by object** so the test set measures objects the network never saw:

- train: boxes, cylinders and spheres, the duck and the teddy, ``random_urdfs`` 000-699;
- val: the lego brick, ``random_urdfs`` 700-849;
- test: the mug, ``random_urdfs`` 850-999.

For each seeded scene of a split (8 objects dropped into the pick bin, camera noise on), the
perception pipeline proposes and validates candidates from every generator; up to
``per_scene`` of them, taken round-robin across generators (balanced by source), are tried with
the free-floating hand (:mod:`drivers.sim.grasp_trial`) and labelled by whether it lifted and held
an object. The label comes from the simulator's ground truth, which is what a label is.

Written to ``OUT/<split>.npz`` (``patches`` float16 (N, 7, 28, 28) raw, ``labels`` uint8,
``scene`` int32, ``source`` generator index, ``rank`` the candidate's heuristic rank in its
frame) and ``OUT/dataset.json`` (the generation config, counts, positive rates). The rectangle
detectors (seeds 003 and 004) learn from whole frames: ``OUT/<split>_frames.npz`` holds every
scene's frame and its tried rectangles with their outcomes (:mod:`perception.rect_data`), and
``OUT/background.npz`` the empty-bin frames the background model was built from.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cell.lab.grasp_trial import HandTrials
from core import BinParams
from core.gripper import HandModel
from drivers.sim.camera import SimKinectCamera
from drivers.sim.object_set import ObjectEntry
from drivers.sim.scene import generate_scene
from drivers.sim.world import SimWorld
from perception.background import make_background
from perception.candidates import GENERATORS
from perception.features import grasp_patches
from perception.pipeline import GraspDetector, PerceptionParams
from perception.rect_data import FrameRecorder, save_background
from perception.rgd import bin_box

log = logging.getLogger(__name__)
FORMAT_VERSION = 2  # 2: frames and tried rectangles for the rectangle detectors


def _random_urdfs(first: int, last: int) -> list[str]:
    return [f"random_urdfs/{n:03d}/{n:03d}.urdf" for n in range(first, last + 1)]


SPLITS: dict[str, tuple[ObjectEntry, ...]] = {
    "train": (
        ObjectEntry(kind="box"),
        ObjectEntry(kind="cylinder", weight=0.75),
        ObjectEntry(kind="sphere", size_m=(0.035, 0.075), weight=0.25),
        ObjectEntry(kind="pybullet_data", names=("duck_vhacd.urdf", "teddy_vhacd.urdf"), weight=0.4),
        ObjectEntry(kind="pybullet_data", names=tuple(_random_urdfs(0, 699)), weight=0.6),
    ),
    "val": (
        ObjectEntry(kind="pybullet_data", names=("lego/lego.urdf",), weight=0.3),
        ObjectEntry(kind="pybullet_data", names=tuple(_random_urdfs(700, 849)), weight=0.7),
    ),
    "test": (
        ObjectEntry(kind="pybullet_data", names=("objects/mug.urdf",), weight=0.3),
        ObjectEntry(kind="pybullet_data", names=tuple(_random_urdfs(850, 999)), weight=0.7),
    ),
}
SEED_BASE = {"train": 100_000, "val": 200_000, "test": 300_000}


@dataclass(frozen=True)
class DatasetConfig:
    scenes: dict[str, int]
    per_scene: int = 20
    objects: int = 8
    grip_force_n: float = 40.0
    seed: int = 0

    def as_json(self) -> dict[str, Any]:
        return {**self.__dict__, "splits": {k: [e.model_dump() for e in v] for k, v in SPLITS.items()}}


def balanced(sources: list[str], limit: int) -> list[int]:
    """Indices of up to ``limit`` candidates, round-robin across generators, best-ranked first."""
    queues = {name: [i for i, s in enumerate(sources) if s == name] for name in GENERATORS}
    out: list[int] = []
    while len(out) < limit and any(queues.values()):
        for name in GENERATORS:
            if queues[name] and len(out) < limit:
                out.append(queues[name].pop(0))
    return sorted(out)


async def generate(
    world: SimWorld,
    camera: SimKinectCamera,
    hand: HandModel,
    perception: PerceptionParams,
    pick_bin: BinParams,
    config: DatasetConfig,
    out: Path,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, Any]:
    """Run every split's scenes and trials; write the dataset; return its summary."""
    world.rebuild()
    empty = [await camera.capture() for _ in range(3)]
    background = make_background(empty, perception.background)
    # The candidates tried are the analytic pipeline's, whatever detector the config runs.
    detector = GraspDetector(
        perception.model_copy(update={"detector": "analytic"}), background, hand, pick_bin
    )
    trials = HandTrials(world, hand.spec, config.grip_force_n)
    base_scene = world.params.scene
    summary: dict[str, Any] = {
        "format": "pickcell-grasp-dataset",
        "version": FORMAT_VERSION,
        "config": config.as_json(),
        "splits": {},
    }
    out.mkdir(parents=True, exist_ok=True)
    save_background(out / "background.npz", empty)
    try:
        for split, count in config.scenes.items():
            world.params = world.params.model_copy(
                update={"scene": base_scene.model_copy(update={"object_set": SPLITS[split], "kind": "pile"})}
            )
            patches, labels, scenes, sources, ranks = [], [], [], [], []
            frames: FrameRecorder | None = None
            for k in range(count):
                seed = SEED_BASE[split] + config.seed * 10_000 + k
                generate_scene(world, seed, "pile", config.objects)
                camera.reseed(seed)
                frame = await camera.capture()
                detection = detector.detect(frame)
                grasps = detection.grasps
                chosen = balanced([g.rect.source for g in grasps], config.per_scene)
                held: list[int] = []
                if chosen:
                    rects = [grasps[i].rect for i in chosen]
                    by_label = {r.label: r for r in detection.regions}
                    patches.append(grasp_patches(frame, rects, by_label).astype(np.float16))
                    held = [int(trials.run(grasps[i])) for i in chosen]
                    labels += held
                    scenes += [seed] * len(chosen)
                    sources += [GENERATORS.index(grasps[i].rect.source) for i in chosen]
                    ranks += chosen
                if frames is None:
                    frames = FrameRecorder(bin_box(pick_bin, frame))
                frames.add(seed, frame, [grasps[i].rect for i in chosen], held)
                if progress is not None:
                    progress(split, k + 1, count)
            if frames is not None:
                frames.save(out / f"{split}_frames.npz")
            np.savez_compressed(
                out / f"{split}.npz",
                patches=np.concatenate(patches) if patches else np.zeros((0, 7, 28, 28), np.float16),
                labels=np.array(labels, np.uint8),
                scene=np.array(scenes, np.int32),
                source=np.array(sources, np.int8),
                rank=np.array(ranks, np.int32),
            )
            n = len(labels)
            summary["splits"][split] = {
                "scenes": count,
                "samples": n,
                "positive_rate": float(np.mean(labels)) if n else None,
            }
    finally:
        world.params = world.params.model_copy(update={"scene": base_scene})
    (out / "dataset.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return summary
