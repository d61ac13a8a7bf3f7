"""A scenario run killed partway resumes (`cell scenario ... --resume runs/<run>`): finished scenes
are kept, the torn one runs again, and the report's rates are those of an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from cell.cli import main
from cell.lab.scenario_runner import run_suite
from cell.lab.scenario_suite import load_suite
from core.errors import ConfigError
from tests.conftest import REPO
from tests.scenarios.rates import rates

SUITE = REPO / "configs" / "scenarios" / "single.yaml"
SCENES = 5


def test_a_killed_run_resumes_to_the_report_of_an_uninterrupted_one(tmp_path: Path) -> None:
    whole = run_suite(load_suite(SUITE), ["ur5"], SCENES, workers=2, root=tmp_path / "whole")

    killed_root = tmp_path / "killed"
    cell = Path(sys.executable).parent / "cell"
    command = [
        str(cell),
        "scenario",
        str(SUITE),
        "--scenes",
        str(SCENES),
        "--workers",
        "1",
        "--out",
        str(killed_root),
    ]
    proc = subprocess.Popen(
        command, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, start_new_session=True
    )
    assert proc.stderr is not None
    done = 0
    for line in proc.stderr:
        done += line.lstrip().startswith("[")
        if done == 3:  # three scenes reported: kill the run and its scene process, mid-scene 4
            os.killpg(proc.pid, signal.SIGKILL)
            break
    proc.wait(timeout=30)
    assert done == 3
    (run,) = list(killed_root.iterdir())
    assert not (run / "report.json").exists()
    before = {p: p.stat().st_mtime for p in run.glob("ur5/seed*/*/journal.jsonl")}

    assert main(["scenario", str(SUITE), "--scenes", str(SCENES), "--resume", str(run), "--json"]) == 0
    resumed = json.loads((run / "report.json").read_text(encoding="utf-8"))
    assert resumed["resumed_scenes"] == 3
    kept = [p for p, t in before.items() if p.exists() and p.stat().st_mtime == t]
    assert len(kept) == 3  # the finished scenes were scored as they were, not run again
    assert rates(resumed) == rates(whole)


def test_resume_refuses_a_run_that_asked_for_something_else(tmp_path: Path) -> None:
    suite = load_suite(SUITE)
    (tmp_path / "run.json").write_text(
        json.dumps({"suite": suite.name, "robots": ["ur5"], "seeds": list(suite.seeds[:2]), "scorer": None})
    )
    with pytest.raises(ConfigError, match="seeds"):
        run_suite(suite, ["ur5"], 3, workers=1, resume=tmp_path)
    with pytest.raises(ConfigError, match=r"no run\.json"):
        run_suite(suite, ["ur5"], 2, workers=1, resume=tmp_path / "nothing")
