"""``cell scenario``: a suite's scenes on every robot asked for, one process per scene.

Each scene is a full session of the real controller on sim drivers (``runs/<suite run>/<robot>/
seed<N>/<session>/`` holds its journal, config snapshot and detection images); ground truth is
journaled beside the controller's records and scored after the scene (:mod:`cell.scenario_score`).
Scenes are independent processes (spawned, not forked: PyBullet and Zenoh keep state), so the
result of a scene depends only on its seed, not on the worker count or the order.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from cell.allocator import keep_freed_memory
from cell.executive.controller import CellFault
from cell.journal import read_journal
from cell.lab.fault_score import fault_row
from cell.lab.scenario_score import SceneScore, score_scene, summarise
from cell.lab.scenario_suite import Suite, load_suite
from cell.session import JOURNAL
from cell.session_page import write_session_page
from core.errors import CellError, ConfigError
from perception.pipeline import make_scorer


@dataclass(frozen=True)
class SceneJob:
    """One scene to run: which suite, robot and seed, and the folder its session goes in."""

    suite_path: str
    robot: str
    seed: int
    folder: str
    scorer: str | None = None
    fault: int | None = None  # a fault suite: which of its faults this scene injects
    record: bool = False  # write the scene's session.rrd (cell.recording)


def _quiet_worker() -> None:
    """One compute thread per worker process: the scenes themselves fill the cores. A spawned
    worker does not run ``cell``'s startup, so it keeps freed memory here (cell/allocator.py)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    keep_freed_memory()
    import cv2

    cv2.setNumThreads(1)
    import logging

    logging.getLogger().setLevel(logging.WARNING)


def run_scene_job(job: SceneJob) -> dict[str, Any]:
    """Run and score one scene (in a worker process); returns the scene's score as JSON data."""
    from cell.lab.scenario import sim_stage
    from cell.run import run_session

    suite = load_suite(job.suite_path)
    fault = suite.faults[job.fault] if job.fault is not None else None
    config = suite.config_for(job.robot, job.scorer, fault)
    root = Path(job.folder)
    error = ""
    try:
        run_session(config, 1, job.seed, None, root, stage=sim_stage, record=job.record)
    except CellFault:
        pass  # journaled as a fault; the scene is scored as it stands
    except CellError as exc:  # failed outside a scene (calibration, spawning): say so, run on
        error = f"{type(exc).__name__}: {exc}"
    sessions = [d for d in root.iterdir() if (d / JOURNAL).is_file()] if root.is_dir() else []
    records = read_journal(sessions[0] / JOURNAL) if sessions else []
    if sessions:
        write_session_page(sessions[0])
    score = score_scene(records, job.seed)
    result = {"robot": job.robot, "session": str(sessions[0]) if sessions else "", **score.as_json()}
    if error and not result["fault"]:
        result["fault"] = error
    if fault is not None:
        folder = sessions[0] if sessions else None
        result["injected"] = {
            "fault_index": job.fault,
            "name": fault.label,
            "kind": fault.kind,
            **fault_row(folder),
        }
    return result


def _scene_from_json(data: dict[str, Any]) -> SceneScore:
    from cell.lab.scenario_score import AttemptScore

    fields = {k: v for k, v in data.items() if k in SceneScore.__dataclass_fields__}
    fields["attempts"] = [AttemptScore(**a) for a in data["attempts"]]
    return SceneScore(**fields)


def run_suite(
    suite: Suite,
    robots: Sequence[str],
    scenes: int | None,
    workers: int,
    root: Path = Path("runs"),
    on_scene: Callable[[dict[str, Any], int, int], None] | None = None,
    scorer: str | None = None,
    record: bool = False,
) -> dict[str, Any]:
    """Run ``scenes`` (default: all) of the suite's seeds on each robot; returns the report.
    With ``record`` every scene's session folder gets its ``session.rrd``.

    Raises:
        ConfigError: An unknown robot, or a robot config the suite cannot apply to (checked
            before any scene starts).
    """
    for robot in robots:
        config = suite.config_for(robot, scorer)  # every config problem shows before the first scene
        make_scorer(config.perception)  # so do missing scorer weights
    seeds = suite.seeds[: scenes or len(suite.seeds)]
    if scenes and scenes > len(suite.seeds):
        raise ConfigError(suite.path, "seeds", f"{scenes} scenes asked, the suite lists {len(suite.seeds)}")
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    out = root / f"scenario-{suite.name}{'-' + scorer if scorer else ''}-{stamp}"
    if suite.faults:  # a fault suite: each seed's scene once per fault
        jobs = [
            SceneJob(
                str(suite.path),
                robot,
                seed,
                str(out / robot / f"fault{i:02d}" / f"seed{seed:05d}"),
                scorer,
                i,
                record,
            )
            for robot in robots
            for i in range(len(suite.faults))
            for seed in seeds
        ]
    else:
        jobs = [
            SceneJob(str(suite.path), robot, seed, str(out / robot / f"seed{seed:05d}"), scorer, None, record)
            for robot in robots
            for seed in seeds
        ]
    results: list[dict[str, Any]] = []
    started = time.perf_counter()
    with ProcessPoolExecutor(
        max_workers=max(1, workers), mp_context=get_context("spawn"), initializer=_quiet_worker
    ) as pool:
        futures = [pool.submit(run_scene_job, job) for job in jobs]
        for done, future in enumerate(as_completed(futures), start=1):
            result = future.result()
            results.append(result)
            if on_scene is not None:
                on_scene(result, done, len(jobs))
    report: dict[str, Any] = {
        "suite": suite.name,
        "suite_file": str(suite.path),
        "description": suite.description,
        "paper": suite.paper.model_dump() if suite.paper else None,
        "seeds": list(seeds),
        "scorer": scorer or "config",
        "workers": workers,
        "wall_s": round(time.perf_counter() - started, 1),
        "folder": str(out),
        "robots": _by_robot(results, robots),
    }
    if suite.faults:
        report["faults"] = fault_rows(results)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
    return report


def fault_rows(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A fault suite's table: one row per injected fault and scene, in the suite's order."""
    rows = [
        {"robot": r["robot"], "seed": r["seed"], "session": r["session"], **r["injected"]} for r in results
    ]
    return sorted(rows, key=lambda r: (r["robot"], r["fault_index"], r["seed"]))


def _by_robot(results: list[dict[str, Any]], robots: Sequence[str]) -> dict[str, Any]:
    by_robot: dict[str, Any] = {}
    for robot in robots:
        rows = sorted((r for r in results if r["robot"] == robot), key=lambda r: r["seed"])
        by_robot[robot] = {
            **summarise([_scene_from_json(r) for r in rows]),
            "scenes_detail": [
                {k: r[k] for k in ("seed", "objects", "placed", "dropped", "left", "cleared", "session")}
                for r in rows
            ],
        }
    return by_robot


def rescore(folder: Path) -> dict[str, Any]:
    """Recompute a scenario run's report from its scenes' journals alone (and rewrite it)."""
    path = folder / "report.json"
    if not path.is_file():
        raise ConfigError(folder, "", "no report.json here (not a scenario run?)")
    report = json.loads(path.read_text(encoding="utf-8"))
    results = []
    for robot, row in report["robots"].items():
        for scene in row["scenes_detail"]:
            journal = Path(scene["session"]) / JOURNAL
            score = score_scene(read_journal(journal), scene["seed"])
            results.append({"robot": robot, "session": scene["session"], **score.as_json()})
    report["robots"] = _by_robot(results, list(report["robots"]))
    if report.get("faults"):
        report["faults"] = [
            {**row, **fault_row(Path(row["session"]) if row["session"] else None)} for row in report["faults"]
        ]
    path.write_text(json.dumps(report, indent=2), encoding="utf-8")
    return report
