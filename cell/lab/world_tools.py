"""Sim-side tools behind ``cell world show`` and ``cell bench world``.

They read simulator ground truth (the segmentation image, object counts) to draw and measure the
world; the controller never calls them.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from core.errors import DriverError
from drivers.sim.camera import SimKinectCamera
from drivers.sim.scene import SceneKind, SceneRecord, generate_scene
from drivers.sim.world import SimWorld

INVALID_BGR = (255, 0, 255)  # magenta marks pixels with no depth reading


def colorize_depth(
    depth: npt.NDArray[np.float32], lo: float | None = None, hi: float | None = None
) -> npt.NDArray[np.uint8]:
    """BGR image of a depth map [m]: near is warm, far is cold, invalid pixels magenta."""
    valid = np.isfinite(depth)
    out = np.zeros((*depth.shape, 3), dtype=np.uint8)
    if valid.any():
        lo = float(np.nanpercentile(depth, 1)) if lo is None else lo
        hi = float(np.nanpercentile(depth, 99)) if hi is None else hi
        scaled = np.clip((np.nan_to_num(depth, nan=hi) - lo) / max(hi - lo, 1e-6), 0, 1)
        out[:] = cv2.applyColorMap((255 * (1 - scaled)).astype(np.uint8), cv2.COLORMAP_TURBO)
    out[~valid] = INVALID_BGR
    return out


def colorize_segmentation(seg: npt.NDArray[np.int32], object_ids: list[int]) -> npt.NDArray[np.uint8]:
    """BGR image with one stable colour per object body id; the cell itself in grey."""
    out = np.full((*seg.shape, 3), 40, dtype=np.uint8)
    out[seg >= 0] = (90, 90, 90)
    for i, body in enumerate(object_ids):
        hue = int(179 * ((i * 0.618034) % 1.0))
        hsv = np.array([[[hue, 200, 255]]], dtype=np.uint8)
        colour = np.asarray(cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR), dtype=np.uint8)[0, 0]
        out[seg == body] = colour
    return out


def _titled(image: npt.NDArray[np.uint8], title: str) -> npt.NDArray[np.uint8]:
    bar = np.full((28, image.shape[1], 3), 255, dtype=np.uint8)
    cv2.putText(bar, title, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([bar, image])


async def scene_picture(world: SimWorld, camera: SimKinectCamera, seed: int, out: Path) -> SceneRecord:
    """Generate scene ``seed``, capture one frame and write RGB | depth | segmentation to ``out``."""
    record = generate_scene(world, seed)
    camera.reseed(seed)
    frame = await camera.capture()
    seg = camera.last_segmentation
    if seg is None:  # capture always sets it; keeps the type checker honest
        raise DriverError(camera.name, "capture left no segmentation image")
    ids = [o.body_id for o in world.scene_objects]
    invalid = 100.0 * float(np.mean(~frame.valid))
    panels = [
        _titled(
            np.ascontiguousarray(frame.rgb[:, :, ::-1]),
            f"RGB  seed {seed}  {record.kind}: {len(record.objects)} objects",
        ),
        _titled(
            colorize_depth(frame.depth),
            f"depth [m] {np.nanmin(frame.depth):.3f}-{np.nanmax(frame.depth):.3f}, "
            f"invalid {invalid:.1f}% (magenta)",
        ),
        _titled(colorize_segmentation(seg, ids), "segmentation (ground truth)"),
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), np.hstack(panels)):
        raise OSError(f"could not write {out}")
    return record


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


async def bench_world(world: SimWorld, camera: SimKinectCamera, repeats: int = 5) -> dict[str, Any]:
    """Scene generation and settle time per scene kind, and camera capture time per frame."""
    kinds: dict[SceneKind, int] = {"single": 1, "pile": 8, "packed": 40}
    result: dict[str, Any] = {"scene": {}, "camera": {}}
    for kind, count in kinds.items():
        wall, sim = [], []
        for seed in range(repeats):
            t0 = time.perf_counter()
            record = generate_scene(world, seed, kind, count)
            wall.append(time.perf_counter() - t0)
            sim.append(record.settle_time_s)
        result["scene"][kind] = {
            "objects": count,
            "wall_s_median": statistics.median(wall),
            "wall_s_max": max(wall),
            "settle_sim_s_median": statistics.median(sim),
        }
    generate_scene(world, 0, "pile", 8)
    render, total = [], []
    for _ in range(max(10, repeats * 4)):
        t0 = time.perf_counter()
        camera.render()
        render.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        await camera.capture()
        total.append(time.perf_counter() - t0)
    result["camera"] = {
        "resolution": [camera.params.width, camera.params.height],
        "capture_ms_p50": 1000 * statistics.median(total),
        "capture_ms_p95": 1000 * _percentile(total, 95),
        "render_only_ms_p50": 1000 * statistics.median(render),
        "noise_ms_p50": 1000 * (statistics.median(total) - statistics.median(render)),
        "frames": len(total),
    }
    return result
