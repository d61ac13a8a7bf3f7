"""Perception latency benchmark: raw frame to ranked validated grasps, by object count.

The caller supplies the frames (``cell bench perception`` renders seeded sim scenes); timing
covers :meth:`GraspDetector.detect` only, on one thread.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from core import RGBDFrame
from perception.pipeline import GraspDetector


def bench_perception(
    frames_by_count: Mapping[int, Sequence[RGBDFrame]], detector: GraspDetector, repeats: int
) -> dict[str, Any]:
    """p50/p95 latency [ms] per object count, each frame detected ``repeats`` times."""
    rows = {}
    for count, frames in frames_by_count.items():
        times, grasps = [], []
        stages: dict[str, list[float]] = {}
        for frame in frames:
            detector.detect(frame)  # warm-up
            for _ in range(repeats):
                t0 = time.perf_counter()
                result = detector.detect(frame)
                times.append(1000 * (time.perf_counter() - t0))
                for stage, ms in result.timings_ms.items():
                    stages.setdefault(stage, []).append(ms)
            grasps.append(len(result.grasps))
        rows[str(count)] = {
            "p50_ms": round(statistics.median(times), 2),
            "min_ms": round(min(times), 2),
            "p95_ms": round(float(np.percentile(times, 95)), 2),
            "frames": len(frames),
            "detections": len(times),
            "valid_grasps_median": statistics.median(grasps),
            "stage_p50_ms": {k: round(statistics.median(v), 2) for k, v in stages.items()},
        }
    return {"latency_by_objects": rows}
