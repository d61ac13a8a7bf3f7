"""``cell bench record``: what ``--record`` costs — wall time per scene with and without the
recording, and the recording's size per attempt.

The same seeded sim scenes run unrecorded and recorded, alternating which goes first in each
repeat, so drift of the machine's speed falls on both; the figure is the median over the pairs
(a scene recorded against the same scene unrecorded in the same repeat) of their wall-time ratio,
with the ratio of the totals beside it.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cell.config import load_config
from cell.recording import RECORDING, require_rerun


@dataclass
class SceneRuns:
    """One pass over the seeds: each scene's wall time [s], attempts and recorder CPU [s]."""

    walls: list[float] = field(default_factory=list)
    attempts: list[int] = field(default_factory=list)
    recorder_cpu: list[float] = field(default_factory=list)
    size: int = 0  # the recordings' bytes in all


def _scene_walls(config_path: Path, seeds: list[int], objects: int, record: bool) -> SceneRuns:
    """Run each seeded one-scene session once, unrecorded or recorded."""
    from cell.lab.scenario import sim_stage
    from cell.run import run_session

    config = load_config(config_path)
    runs = SceneRuns()
    with tempfile.TemporaryDirectory() as root:
        for seed in seeds:
            started = time.perf_counter()
            result = run_session(
                config, 1, seed, None, Path(root), objects=objects, stage=sim_stage, record=record
            )
            runs.walls.append(time.perf_counter() - started)
            runs.attempts.append(result.metrics.attempts)
            if record:
                runs.size += (result.folder / RECORDING).stat().st_size
                runs.recorder_cpu.append(result.recorder_cpu_s or 0.0)
    return runs


def bench_record(config_path: Path, scenes: int, objects: int, repeats: int, seed: int) -> dict[str, Any]:
    """Median wall time per scene unrecorded and recorded, their ratio, bytes per attempt.

    Raises:
        CellError: Rerun is not installed.
    """
    require_rerun()
    seeds = list(range(seed, seed + scenes))
    plain: list[float] = []
    recorded: list[float] = []
    plain_attempts: list[int] = []
    recorded_attempts: list[int] = []
    recorder_cpu: list[float] = []
    size = 0
    _scene_walls(config_path, seeds[:1], objects, record=True)  # warm-up: imports, CNN weights, caches
    for repeat in range(repeats):
        order = (False, True) if repeat % 2 == 0 else (True, False)
        for record in order:
            runs = _scene_walls(config_path, seeds, objects, record)
            (recorded if record else plain).extend(runs.walls)
            (recorded_attempts if record else plain_attempts).extend(runs.attempts)
            recorder_cpu.extend(runs.recorder_cpu)
            size += runs.size
    attempts = sum(recorded_attempts)
    # Each recorded scene against the same scene unrecorded in the same repeat: the pairs' ratios.
    ratios = [r / p for p, r in zip(plain, recorded, strict=True)]
    return {
        "benchmark": "record",
        "config": str(config_path),
        "scenes": scenes,
        "objects": objects,
        "repeats": repeats,
        "scene_wall_s_median": {
            "unrecorded": round(statistics.median(plain), 3),
            "recorded": round(statistics.median(recorded), 3),
        },
        "overhead_median_of_pairs": round(statistics.median(ratios) - 1.0, 4),
        "overhead_of_totals": round(sum(recorded) / sum(plain) - 1.0, 4),
        "pair_ratios": [round(x, 3) for x in ratios],
        # The recorder thread's own CPU against the recorded scene's wall time: a low-noise view of
        # the cost (Rerun's own writer threads not counted; what the GIL makes the controller wait
        # for, not measured).
        "recorder_thread_cpu_share_median": round(
            statistics.median(c / w for c, w in zip(recorder_cpu, recorded, strict=True)), 4
        ),
        # The same decisions either way make the same attempts (tests/cell/test_recording.py).
        "pair_attempts": [[p, r] for p, r in zip(plain_attempts, recorded_attempts, strict=True)],
        "recording_bytes_per_attempt": round(size / attempts) if attempts else None,
        "recording_bytes_per_scene": round(size / (scenes * repeats)),
        "attempts_recorded": attempts,
    }
