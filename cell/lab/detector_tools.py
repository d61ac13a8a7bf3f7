"""Sim tools of the rectangle detectors (docs/detectors.md): ``cell evaluate`` and the side-by-side
picture of ``cell detect --compare``."""

from __future__ import annotations

import argparse
import asyncio
import json
from pathlib import Path
from typing import Any

from cell.config import CellConfig, load_config
from cell.hand import config_hand
from cell.lab.sim_tools import _sim_parts
from core.errors import ConfigError


def cmd_evaluate(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from cell.lab.rect_eval import evaluate

    config = load_config(args.config)
    if not (args.data / "test_frames.npz").is_file():
        raise ConfigError(
            args.data, "test_frames.npz", f"not found: make the dataset with: cell dataset --out {args.data}"
        )
    drivers, world = _sim_parts(config)
    detectors = args.detector or ["analytic", "grpn", "regression"]
    hand = config_hand(config)

    async def run() -> dict[str, Any]:
        await world.setup()
        await drivers.camera.setup()
        try:
            with Progress(transient=True) as bar:
                task = bar.add_task("test scenes", total=None)
                return await evaluate(
                    world,
                    drivers.camera,
                    hand,
                    config.perception,
                    config.layout,
                    args.data,
                    detectors,
                    config.controller.grip_force_n,
                    progress=lambda done, total: bar.update(task, completed=done, total=total),
                )
        finally:
            await drivers.camera.shutdown()
            await world.shutdown()

    result = asyncio.run(run())
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{result['test_scenes']} test scenes (unseen objects), top-ranked grasp per scene:")
    for name, row in result["detectors"].items():
        cells = []
        for key in ("rectangle_metric", "grasp_trial"):
            r = row[key]
            low, high = r["interval"] or (0.0, 0.0)
            cells.append(
                f"{key.replace('_', ' ')} {r['hits']}/{r['scenes']} [{100 * low:.0f}-{100 * high:.0f} %]"
            )
        print(f"  {name:<10} " + ", ".join(cells) + f", no grasp in {row['no_grasp_scenes']}")
    return 0


def compare_detectors(config: CellConfig, background: Any, frame: Any, out: Path) -> None:
    """Every detector on one frame, side by side, each cropped to the pick bin."""
    import cv2

    from cell.camera_view import pick_bin_roi
    from perception.pipeline import DETECTORS, GraspDetector
    from perception.viz import annotate, side_by_side

    panels, titles = [], []
    for name in DETECTORS:
        detector = GraspDetector(
            config.perception.model_copy(update={"detector": name}),
            background,
            config_hand(config),
            config.layout.pick_bin,
        )
        detector.roi = pick_bin_roi(config.layout, frame)
        detection = detector.detect(frame)
        u0, v0, u1, v1 = detector.bin_box(frame)
        panels.append(annotate(frame, detection)[2 * v0 : 2 * v1, 2 * u0 : 2 * u1])
        titles.append(f"{name}: {len(detection.grasps)} valid grasps")
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), side_by_side(panels, titles))
    print(f"{out}: {', '.join(titles)}")
