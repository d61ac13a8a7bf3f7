"""One scene, one function: ``(suite, robot, seed, grasp method) -> metric row``, with the scene's
artefacts (its session folder: journal, config snapshot, detection images, page, recording) in
the run folder. Every engine (the local process pool, Ray) calls the same :func:`run_scene_job`;
a resumed run scores a finished scene's folder with :func:`scene_row` instead of running it again.

The row depends only on the job: the scene is generated from its seed, the controller decides from
its sensors, and the scorer reads the journal after the fact.
"""

from __future__ import annotations

import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.executive.controller import CellFault
from cell.journal import read_journal, read_journal_checked
from cell.lab.fault_score import fault_row
from cell.lab.scenario_score import score_scene
from cell.lab.scenario_suite import GRASP_METHOD, GraspMethod, load_suite
from cell.session import JOURNAL
from cell.session_page import write_session_page
from core.errors import CellError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SceneJob:
    """One scene to run: which suite, robot and seed, and the folder its session goes in."""

    suite_path: str
    robot: str
    seed: int
    folder: str
    method: GraspMethod = GRASP_METHOD  # the scorer and detector, where a run replaces the configs'
    fault: int | None = None  # a fault suite: which of its faults this scene injects
    record: bool = False  # write the scene's session.rrd (cell.recording)


def quiet_worker() -> None:
    """One compute thread per worker process: the scenes themselves fill the cores. A spawned
    worker does not run ``cell``'s startup, so it keeps freed memory here (cell/allocator.py)."""
    from cell.allocator import keep_freed_memory

    os.environ["OMP_NUM_THREADS"] = "1"
    keep_freed_memory()
    import cv2

    cv2.setNumThreads(1)
    logging.getLogger().setLevel(logging.WARNING)


def scene_session(job: SceneJob) -> Path | None:
    """The session folder the scene's run made (None before it started)."""
    root = Path(job.folder)
    sessions = sorted(d for d in root.iterdir() if (d / JOURNAL).is_file()) if root.is_dir() else []
    return sessions[0] if sessions else None


def finished(job: SceneJob) -> bool:
    """Did the scene run to its session's end (its journal complete, no line torn)?"""
    session = scene_session(job)
    if session is None:
        return False
    journal = read_journal_checked(session / JOURNAL)
    return not journal.damaged and any(r.get("kind") == "session_end" for r in journal.records)


def run_scene_job(job: SceneJob) -> dict[str, Any]:
    """Run and score one scene (in a worker process); returns the scene's row as JSON data.

    A scene folder left by an earlier, torn run of the same job is removed first.
    """
    from cell.lab.scenario import sim_stage
    from cell.run import run_session

    suite = load_suite(job.suite_path)
    fault = suite.faults[job.fault] if job.fault is not None else None
    config = suite.config_for(job.robot, job.method, fault)
    shutil.rmtree(job.folder, ignore_errors=True)
    error = ""
    try:
        run_session(config, 1, job.seed, None, Path(job.folder), stage=sim_stage, record=job.record)
    except CellFault:
        pass  # journaled as a fault; the scene is scored as it stands
    except CellError as exc:  # failed outside a scene (calibration, spawning): say so, run on
        error = f"{type(exc).__name__}: {exc}"
    session = scene_session(job)
    if session is not None:
        try:
            write_session_page(session)
        except Exception:  # a page is a view of the journal: never the reason a run stops
            log.exception("%s: the session page could not be written", session)
    return scene_row(job, error)


def scene_row(job: SceneJob, error: str = "") -> dict[str, Any]:
    """The row of a scene that ran: scored from its session folder's journal alone."""
    session = scene_session(job)
    records = read_journal(session / JOURNAL) if session is not None else []
    result = {"robot": job.robot, "session": str(session or ""), **score_scene(records, job.seed).as_json()}
    if error and not result["fault"]:
        result["fault"] = error
    if job.fault is not None:
        suite = load_suite(job.suite_path)
        fault = suite.faults[job.fault]
        result["injected"] = {
            "fault_index": job.fault,
            "name": fault.label,
            "kind": fault.kind,
            **fault_row(session),
        }
    return result
