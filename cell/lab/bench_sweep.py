"""``cell bench sweep``: scenes per hour of one suite on the local engine and on Ray, by workers.

Each leg is a whole ``cell scenario`` run in a process of its own (the same seeds every leg), timed
by the run's own clock (``wall_s`` of its report: from the first scene handed out to the report,
Ray's connection and task start-up included). Ray runs on a cluster of as many CPUs as the leg has
workers: the loopback-only one ``cell scenario --engine ray`` starts for a run
(:mod:`cell.lab.ray_loopback`; its start is reported apart, as a cluster is started once for
many runs), or the running cluster at ``--ray-address``. Every leg must give the same rates:
the engine and the workers change the time, never the report.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cell.lab.ray_loopback import STARTED, check_namespace
from cell.lab.scenario_report import RATES as REPORT_RATES
from cell.lab.scene_engines import require_ray
from core.errors import CellError

RATES = (*(key for key, _ in REPORT_RATES), "failure_kinds")  # what every leg must agree on
LEG_TIMEOUT_S = 3600.0


def _scenario_argv(suite: Path, robot: str, scenes: int, workers: int, out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "cell.cli",
        "scenario",
        str(suite),
        "--robot",
        robot,
        "--scenes",
        str(scenes),
        "--workers",
        str(workers),
        "--out",
        str(out),
        "--json",
    ]


def run_leg(
    suite: Path, robot: str, scenes: int, engine: str, workers: int, out: Path, ray_address: str | None
) -> dict[str, Any]:
    """One timed ``cell scenario`` run; its wall time, scenes per hour and rates.

    Raises:
        CellError: The run failed (its last lines of output in the message).
    """
    argv = _scenario_argv(suite, robot, scenes, workers, out)
    if engine == "ray":  # without an address: a loopback-only cluster of ``workers`` CPUs per run
        argv += ["--engine", "ray", *(["--address", ray_address] if ray_address else [])]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=LEG_TIMEOUT_S, check=False)
    if done.returncode != 0:
        tail = " | ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
        raise CellError(f"bench sweep: the {engine} run with {workers} worker(s) failed: {tail}")
    report = json.loads(done.stdout.strip().splitlines()[-1])  # --json: the report less scene rows
    wall_s = float(report["wall_s"])
    row = report["robots"][robot]
    leg: dict[str, Any] = {
        "engine": engine,
        "workers": workers,
        "wall_s": wall_s,
        "scenes_per_hour": round(row["scenes"] * 3600.0 / wall_s, 1),
        "rates": {k: row[k] for k in RATES},
    }
    found = re.search(rf"{STARTED} ([0-9.]+)", done.stderr)
    if found:
        leg["cluster_start_s"] = round(float(found.group(1)), 1)
    return leg


def sweep(
    suite: Path,
    robot: str,
    scenes: int,
    workers: Sequence[int],
    ray_address: str | None,
    on_leg: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Every (engine, workers) leg, Ray's overhead per worker count and the speed-up by workers.

    Raises:
        CellError: Ray is not installed, or (without ``ray_address``) no loopback-only namespace
            can hold its cluster here.
    """
    require_ray()
    if ray_address is None:
        check_namespace()
    legs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="pickcell-sweep-") as root:
        for engine in ("local", "ray"):
            for count in workers:
                leg = run_leg(
                    suite, robot, scenes, engine, count, Path(root) / f"{engine}-{count}", ray_address
                )
                legs.append(leg)
                if on_leg is not None:
                    on_leg(leg)
    by = {(leg["engine"], leg["workers"]): leg for leg in legs}
    first = min(workers)
    return {
        "suite": suite.stem,
        "robot": robot,
        "scenes": scenes,
        "cpus": os.cpu_count(),
        "ray_cluster": ray_address or "loopback-only namespace, one per leg",
        "legs": [{k: v for k, v in leg.items() if k != "rates"} for leg in legs],
        "ray_overhead": {
            str(n): round(1.0 - by[("ray", n)]["scenes_per_hour"] / by[("local", n)]["scenes_per_hour"], 3)
            for n in workers
        },
        "speedup": {
            engine: {
                str(n): round(by[(engine, n)]["scenes_per_hour"] / by[(engine, first)]["scenes_per_hour"], 2)
                for n in workers
            }
            for engine in ("local", "ray")
        },
        "same_rates": all(leg["rates"] == legs[0]["rates"] for leg in legs),
        "rates": legs[0]["rates"],
    }
