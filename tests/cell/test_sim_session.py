"""Whole sessions on the PyBullet cells: `cell run` end to end, concurrency, and crash safety."""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cell.cli import main
from cell.journal import read_journal
from tests.conftest import REPO

# Seed 3's 3-object scene is one every robot clears (seeds 0-3 measured: ur5 clears 3 fully and 1
# as far as its camera can tell; yumi and baxter clear 3 only). These are end-to-end smoke tests;
# rates over many scenes are the scenario suites' job (issue 7).
CLEARING_SEED = {"ur5": 3, "baxter": 3, "yumi": 3}


def run_session(tmp_path: Path, robot: str, *extra: str) -> list[dict]:
    os.chdir(tmp_path)
    code = main(["run", str(REPO / "configs" / f"{robot}_sim.yaml"), "--objects", "3", *extra])
    assert code == 0
    (folder,) = list((tmp_path / "runs").iterdir())
    assert (folder / "summary.json").is_file() and (folder / "config.yaml").is_file()
    assert list((folder / "detections").glob("*.jpg"))
    return read_journal(folder / "journal.jsonl")


@pytest.mark.parametrize("robot", ["ur5", "baxter", "yumi"])
def test_a_short_session_clears_its_bin(tmp_path: Path, robot: str) -> None:
    records = run_session(tmp_path, robot, "--seed", str(CLEARING_SEED[robot]))
    (end,) = [r for r in records if r["kind"] == "scene_end"]
    (truth,) = [r for r in records if r["kind"] == "scene_truth"]
    assert end["cleared"]
    assert truth["objects_removed"] == truth["objects_present"] == 3
    # The arm never goes all the way back to observe for the next frame: the retreat is skipped
    # (the frame was taken during the transfer) or ends where the arm leaves the camera's view.
    attempts = [r for r in records if r["kind"] == "attempt"]
    assert not any("retreat_out" in a["phases"] for a in attempts)


def test_perception_overlaps_the_transfer_and_the_arm_stops_waiting(tmp_path: Path) -> None:
    seq_dir, con_dir = tmp_path / "sequential", tmp_path / "concurrent"
    seq_dir.mkdir()
    con_dir.mkdir()
    config = REPO / "configs" / "ur5_sim.yaml"
    text = config.read_text().replace(
        "cell_id: ur5-sim", "cell_id: ur5-sim\ncontroller:\n  concurrency: false"
    )
    sequential = seq_dir / "ur5_sequential.yaml"
    sequential.write_text(text)
    os.chdir(seq_dir)
    assert main(["run", str(sequential), "--objects", "3", "--seed", "3"]) == 0
    os.chdir(con_dir)
    assert main(["run", str(config), "--objects", "3", "--seed", "3"]) == 0

    def attempts(root: Path) -> list[dict]:
        (folder,) = list((root / "runs").iterdir())
        return [r for r in read_journal(folder / "journal.jsonl") if r["kind"] == "attempt"]

    seq, con = attempts(seq_dir), attempts(con_dir)
    # With the next frame perceived during the transfer the arm goes from the release straight to
    # the next pre-grasp (no retreat to observe); perceiving at observe, it always retreats.
    assert any(a["phases"].get("retreat") == 0.0 for a in con[:-1])
    assert all(a["phases"].get("retreat", 1.0) > 0.0 for a in seq if a["success"])
    for a in con:
        if a["success"]:
            w = a["windows"]
            # The next frame was being perceived while the arm was still transferring.
            assert w["next_perception_wall"][0] < w["transfer_wall"][1]

    # After a successful pick the sequential cell's arm waits for the whole perception; the
    # concurrent cell's arm finds the next grasp ready (after failures both perceive in sequence).
    def waits_after_success(attempts: list[dict]) -> list[float]:
        return [b["wait_s"] for a, b in itertools.pairwise(attempts) if a["success"]]

    seq_waits, con_waits = waits_after_success(seq), waits_after_success(con)
    assert seq_waits and con_waits
    assert min(seq_waits) > 0.001
    assert max(con_waits) < 0.3 * min(seq_waits)


def test_sigkill_mid_session_leaves_a_journal_that_reports(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-m",
        "cell.cli",
        "run",
        str(REPO / "configs" / "ur5_sim.yaml"),
        "--objects",
        "8",
        "--scenes",
        "3",
    ]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        journal = None
        while time.time() < deadline:
            found = list(tmp_path.glob("runs/*/journal.jsonl"))
            if found and sum(1 for r in read_journal(found[0]) if r["kind"] == "attempt") >= 2:
                journal = found[0]
                break
            time.sleep(0.2)
        assert journal is not None, "the session never journaled two attempts"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    journaled = [r for r in read_journal(journal) if r["kind"] == "attempt"]
    result = subprocess.run(
        [sys.executable, "-m", "cell.cli", "report", str(journal.parent), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    metrics = json.loads(result.stdout)
    assert metrics["attempts"] == len(journaled) >= 2
    assert metrics["successes"] == sum(1 for r in journaled if r["success"])


def test_a_blind_sim_camera_never_says_cleared(tmp_path: Path) -> None:
    # Every depth pixel dropped: calibration finds no usable frame and the cell faults at once.
    text = (REPO / "configs" / "ur5_sim.yaml").read_text().replace("dropout_rate: 0.002", "dropout_rate: 1.0")
    config = tmp_path / "blind.yaml"
    config.write_text(text)
    os.chdir(tmp_path)
    assert main(["run", str(config), "--objects", "3"]) == 1
    (folder,) = list((tmp_path / "runs").iterdir())
    records = read_journal(folder / "journal.jsonl")
    assert not [r for r in records if r["kind"] == "scene_end" and r["cleared"]]
    (fault,) = [r for r in records if r["kind"] == "fault"]
    assert "blind" in fault["error"]
    assert json.loads((folder / "summary.json").read_text())["ended"] == "fault"
