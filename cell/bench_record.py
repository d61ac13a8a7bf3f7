"""``cell bench record``: what ``--record`` costs — wall time per scene with and without the
recording, and the recording's size per attempt.

Each seeded sim scene runs unrecorded and recorded back to back, in every order in turn, so
drift of the machine's speed falls on both halves of a pair alike; the figure is the median over
the pairs of their wall-time ratio, with a bootstrap 95 % interval of that median and the ratio
of the totals beside it. With ``--baseline`` each scene also runs unrecorded a second time in
the same block: that A/A pair's figure says how far apart two identical runs land on this
machine.

The recorder's process is kept between sessions (:mod:`cell.recorder_pool`), as a scenario run's
scenes share it: after the warm-up every recorded scene writes through the same process, and its
start-up's CPU is reported once, apart. With ``fresh_recorder`` each recorded scene starts a fresh
one instead, as a one-session ``cell run --record`` does (its start-up overlapping the drivers').
"""

from __future__ import annotations

import itertools
import random
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell import recorder_pool
from cell.config import CellConfig, load_config
from cell.recording import RECORDING, RecordingCost, require_rerun

BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0  # the interval is reproducible from the pairs


@dataclass(frozen=True)
class SceneRun:
    """One seeded one-scene session: its wall time [s], attempts, and what its recording cost."""

    wall_s: float
    attempts: int
    cost: RecordingCost | None
    size: int  # the recording's bytes (0 unrecorded)


def _scene(config: CellConfig, root: Path, seed: int, objects: int, record: bool, fresh: bool) -> SceneRun:
    """Run the seeded one-scene session once, unrecorded or recorded (``fresh``: by a recorder's
    process started for it, not the one kept from the last session)."""
    from cell.lab.scenario import sim_stage
    from cell.run import run_session

    if record and fresh:
        recorder_pool.end_spare()
    started = time.perf_counter()
    result = run_session(config, 1, seed, None, root, objects=objects, stage=sim_stage, record=record)
    wall = time.perf_counter() - started
    size = (result.folder / RECORDING).stat().st_size if record else 0
    return SceneRun(wall, result.metrics.attempts, result.recording_cost, size)


def median_interval(values: list[float]) -> tuple[float, float]:
    """Bootstrap 95 % percentile interval of the median of ``values`` (seeded: reproducible)."""
    rng = random.Random(BOOTSTRAP_SEED)
    medians = sorted(
        statistics.median(rng.choices(values, k=len(values))) for _ in range(BOOTSTRAP_RESAMPLES)
    )
    return medians[int(0.025 * BOOTSTRAP_RESAMPLES)], medians[int(0.975 * BOOTSTRAP_RESAMPLES) - 1]


def _overhead(plain: list[float], other: list[float]) -> dict[str, Any]:
    """The pairs' wall-time ratios as overheads: median, its interval, the totals' ratio."""
    ratios = [o / p for p, o in zip(plain, other, strict=True)]
    low, high = median_interval(ratios)
    return {
        "overhead_median_of_pairs": round(statistics.median(ratios) - 1.0, 4),
        "overhead_median_ci95": [round(low - 1.0, 4), round(high - 1.0, 4)],
        "overhead_of_totals": round(sum(other) / sum(plain) - 1.0, 4),
        "pair_ratios": [round(x, 3) for x in ratios],
    }


def bench_record(
    config_path: Path,
    scenes: int,
    objects: int,
    repeats: int,
    seed: int,
    baseline: bool = False,
    fresh_recorder: bool = False,
    on_pair: Callable[[int, int, float], None] | None = None,
) -> dict[str, Any]:
    """Median wall time per scene unrecorded and recorded, their ratio, bytes per attempt;
    ``on_pair(done, total, ratio)`` after each pair (progress).

    Raises:
        CellError: Rerun is not installed.
    """
    require_rerun()
    config = load_config(config_path)
    seeds = list(range(seed, seed + scenes))
    plain: list[SceneRun] = []
    recorded: list[SceneRun] = []
    again: list[SceneRun] = []  # --baseline: the same scene unrecorded a second time
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        # Warm-up: imports, CNN weights, caches, and the recorder's process that the scenes share.
        warm_up = _scene(config, root, seeds[0], objects, record=True, fresh=True)
        runs = {"plain": plain, "recorded": recorded, "again": again}
        # Every order of the kinds in turn, each scene stepping through them repeat by repeat:
        # over len(orders) repeats each scene runs each kind first, second (, third) alike, and
        # each kind before each other kind as often as after it.
        orders = list(itertools.permutations(list(runs) if baseline else ["plain", "recorded"]))
        for pair, (r, i) in enumerate((r, i) for r in range(repeats) for i in range(len(seeds))):
            for kind in orders[(r + i) % len(orders)]:
                runs[kind].append(_scene(config, root, seeds[i], objects, kind == "recorded", fresh_recorder))
            if on_pair is not None:
                on_pair(pair + 1, repeats * scenes, recorded[-1].wall_s / plain[-1].wall_s)
    costs = [r.cost for r in recorded if r.cost is not None]
    walls = [r.wall_s for r in recorded]
    attempts = sum(r.attempts for r in recorded)
    size = sum(r.size for r in recorded)
    report: dict[str, Any] = {
        "benchmark": "record",
        "config": str(config_path),
        "scenes": scenes,
        "objects": objects,
        "repeats": repeats,
        "fresh_recorder": fresh_recorder,
        "pairs": len(recorded),
        "scene_wall_s_median": {
            "unrecorded": round(statistics.median(r.wall_s for r in plain), 3),
            "recorded": round(statistics.median(walls), 3),
        },
        **_overhead([r.wall_s for r in plain], walls),
        # CPU against the recorded scene's wall time, a low-noise view of the cost: the recorder's
        # own process (Rerun's writer threads included; its start-up too, with fresh_recorder),
        # and the cell's thread that pickles the events down the pipe to it (the only recording
        # work in the cell's process).
        "recorder_process_cpu_share_median": round(
            statistics.median(
                (c.process_cpu_s + c.startup_cpu_s) / w for c, w in zip(costs, walls, strict=True)
            ),
            4,
        ),
        # A recorder process's start-up, once per process (the warm-up's) [s of CPU].
        "recorder_startup_cpu_s": round(warm_up.cost.startup_cpu_s, 3) if warm_up.cost else None,
        "feeder_thread_cpu_share_median": round(
            statistics.median(c.feeder_cpu_s / w for c, w in zip(costs, walls, strict=True)), 4
        ),
        "frames_left_out": sum(c.dropped_frames for c in costs),
        # The same decisions either way make the same attempts (tests/cell/test_recording.py).
        "pair_attempts": [[p.attempts, r.attempts] for p, r in zip(plain, recorded, strict=True)],
        "recording_bytes_per_attempt": round(size / attempts) if attempts else None,
        "recording_bytes_per_scene": round(size / len(recorded)),
        "attempts_recorded": attempts,
    }
    if baseline:  # unrecorded against unrecorded: this machine's noise on the same figure
        report["baseline_unrecorded_twice"] = _overhead([r.wall_s for r in plain], [r.wall_s for r in again])
    return report
