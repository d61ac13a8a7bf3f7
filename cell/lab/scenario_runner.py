"""``cell scenario``: a suite's scenes on every robot asked for, one process per scene.

Each scene is a full session of the real controller on sim drivers (``runs/<suite run>/<robot>/
seed<N>/<session>/`` holds its journal, config snapshot and detection images); ground truth is
journaled beside the controller's records and scored after the scene (:mod:`cell.scenario_score`).
Scenes are independent processes (spawned, not forked: PyBullet and Zenoh keep state), so the
result of a scene depends only on its seed, not on the worker count or the order.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cell.journal import read_journal
from cell.lab.fault_score import fault_row
from cell.lab.scenario_score import SceneScore, score_scene, summarise
from cell.lab.scenario_suite import GRASP_METHOD, GraspMethod, Suite
from cell.lab.scene_engines import LocalEngine, SceneEngine
from cell.lab.scene_job import SceneJob, finished, scene_row
from cell.session import JOURNAL
from core.errors import ConfigError
from perception.pipeline import make_rect_detector, make_scorer


def _scene_from_json(data: dict[str, Any]) -> SceneScore:
    from cell.lab.scenario_score import AttemptScore

    fields = {k: v for k, v in data.items() if k in SceneScore.__dataclass_fields__}
    fields["attempts"] = [AttemptScore(**a) for a in data["attempts"]]
    return SceneScore(**fields)


RUN_MANIFEST = "run.json"  # what a run was asked for: a resumed run must ask for the same


def run_suite(
    suite: Suite,
    robots: Sequence[str],
    scenes: int | None,
    workers: int,
    root: Path = Path("runs"),
    on_scene: Callable[[dict[str, Any], int, int], None] | None = None,
    method: GraspMethod = GRASP_METHOD,
    record: bool = False,
    engine: SceneEngine | None = None,
    resume: Path | None = None,
) -> dict[str, Any]:
    """Run ``scenes`` (default: all) of the suite's seeds on each robot; returns the report.
    With ``record`` every scene's session folder gets its ``session.rrd``. ``engine`` runs the
    scenes (default: a local process pool of ``workers``). ``resume`` continues the run in that
    folder: scenes whose journals are complete are scored as they are, torn ones run again.

    Raises:
        ConfigError: An unknown robot, or a robot config the suite cannot apply to, or a resumed
            run that was asked for something else (all checked before any scene starts).
    """
    for robot in robots:
        config = suite.config_for(robot, method)  # every config problem shows before the first scene
        make_scorer(config.perception)  # so do missing scorer weights
        make_rect_detector(config.perception)  # and missing detector weights
    seeds = suite.seeds[: scenes or len(suite.seeds)]
    if scenes and scenes > len(suite.seeds):
        raise ConfigError(suite.path, "seeds", f"{scenes} scenes asked, the suite lists {len(suite.seeds)}")
    manifest: dict[str, Any] = {"suite": suite.name, "robots": list(robots), "seeds": list(seeds)}
    # A run from before the detector seam has no "detector": it reads as None, the configs' own.
    manifest.update(scorer=method.scorer, detector=method.detector)
    if resume is not None:
        out = resume
        check_manifest(out, manifest)
    else:
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        out = root / f"scenario-{suite.name}{method.suffix()}-{stamp}"
        out.mkdir(parents=True, exist_ok=True)
        (out / RUN_MANIFEST).write_text(json.dumps(manifest, indent=2), encoding="utf-8")
    jobs = suite_jobs(suite, robots, seeds, out, method, record)
    results: list[dict[str, Any]] = []

    def on_row(result: dict[str, Any]) -> None:
        results.append(result)
        if on_scene is not None:
            on_scene(result, len(results), len(jobs))

    todo = []
    for job in jobs:
        if resume is not None and finished(job):
            on_row(scene_row(job))  # a scene the stopped run finished: scored as it stands
        else:
            todo.append(job)
    resumed = len(results)
    started = time.perf_counter()

    engine = engine or LocalEngine(workers)
    engine.run(todo, on_row)
    report: dict[str, Any] = {
        "suite": suite.name,
        "suite_file": str(suite.path),
        "description": suite.description,
        "paper": suite.paper.model_dump() if suite.paper else None,
        "seeds": list(seeds),
        "scorer": method.scorer or "config",
        "detector": method.detector or "config",
        "workers": workers,
        "engine": engine.name,
        "resumed_scenes": resumed,
        "wall_s": round(time.perf_counter() - started, 1),
        "folder": str(out),
        "robots": _by_robot(results, robots),
    }
    if suite.faults:
        report["faults"] = fault_rows(results)
    (out / "report.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
    return report


def suite_jobs(
    suite: Suite, robots: Sequence[str], seeds: Sequence[int], out: Path, method: GraspMethod, record: bool
) -> list[SceneJob]:
    """Every scene of the run, in the report's order (a fault suite: each seed once per fault)."""
    if suite.faults:
        return [
            SceneJob(
                str(suite.path),
                robot,
                seed,
                str(out / robot / f"fault{i:02d}" / f"seed{seed:05d}"),
                method,
                i,
                record,
            )
            for robot in robots
            for i in range(len(suite.faults))
            for seed in seeds
        ]
    return [
        SceneJob(str(suite.path), robot, seed, str(out / robot / f"seed{seed:05d}"), method, None, record)
        for robot in robots
        for seed in seeds
    ]


def check_manifest(folder: Path, asked: dict[str, Any]) -> None:
    """Raises:
    ConfigError: ``folder`` is not a scenario run, or it was run for something else."""
    path = folder / RUN_MANIFEST
    if not path.is_file():
        raise ConfigError(folder, "", f"no {RUN_MANIFEST} here: not a scenario run that can be resumed")
    ran = json.loads(path.read_text(encoding="utf-8"))
    for key, value in asked.items():
        if ran.get(key) != value:
            raise ConfigError(path, key, f"the run was for {ran.get(key)!r}, this asks for {value!r}")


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
