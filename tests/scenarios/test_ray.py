"""The Ray engine: a cluster on loopback runs the same scenes to the same report as the local
engine, and a worker killed mid-run costs a retry, not a scene.

Ray 2.61 binds its GCS and raylet to every interface and its runtime-env agent to the address it
detects, whatever ``--node-ip-address`` says; so each cluster here runs in a network namespace of
its own that has nothing but loopback (:mod:`cell.lab.ray_loopback`): this machine's own address
is never used, and nothing of the cluster is reachable from outside it.
"""

from __future__ import annotations

import json
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

from cell.lab.ray_loopback import RAY_PORT, in_loopback_namespace
from tests.conftest import REPO
from tests.scenarios.rates import last_json, rates

BIN = Path(sys.executable).parent


def scenario(suite: str, scenes: int, out: Path, *extra: str) -> str:
    args = [
        str(BIN / "cell"),
        "scenario",
        str(REPO / "configs" / "scenarios" / suite),
        "--scenes",
        str(scenes),
    ]
    return shlex.join([*args, "--out", str(out), "--json", *extra])


def test_ray_and_the_local_engine_give_the_same_report(tmp_path: Path) -> None:
    """Without ``--address`` the run holds its own cluster in a loopback-only namespace."""
    ray = subprocess.run(
        shlex.split(scenario("clutter8.yaml", 6, tmp_path / "ray", "--engine", "ray", "--workers", "2")),
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    assert "RAY_HEAD_START_S" in ray.stderr  # the run's own head, started inside the namespace
    local = subprocess.run(
        shlex.split(scenario("clutter8.yaml", 6, tmp_path / "local", "--workers", "2")),
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    on_ray, on_local = last_json(ray.stdout), last_json(local.stdout)
    assert on_ray["engine"] == "ray" and on_local["engine"] == "local"
    ray_report = json.loads((Path(on_ray["folder"]) / "report.json").read_text(encoding="utf-8"))
    local_report = json.loads((Path(on_local["folder"]) / "report.json").read_text(encoding="utf-8"))
    assert rates(ray_report) == rates(local_report)
    assert ray_report["robots"]["ur5"]["scenes"] == 6


def test_a_ray_worker_killed_mid_run_is_retried_and_the_report_is_whole(tmp_path: Path) -> None:
    command = in_loopback_namespace(
        scenario("single.yaml", 4, tmp_path, "--engine", "ray", "--address", f"127.0.0.1:{RAY_PORT}")
    )
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    killed = None
    deadline = time.monotonic() + 120.0
    while killed is None and time.monotonic() < deadline and proc.poll() is None:
        found = subprocess.run(["pgrep", "-f", "ray::run_scene_batch"], capture_output=True, text=True)
        pids = [int(p) for p in found.stdout.split()]
        if pids:
            time.sleep(2.0)  # let it get into its scene
            subprocess.run(["kill", f"-{signal.SIGKILL.value}", str(pids[0])], check=False)
            killed = pids[0]
        else:
            time.sleep(0.2)
    out, _ = proc.communicate(timeout=600)
    assert killed is not None and proc.returncode == 0
    report = json.loads((Path(last_json(out)["folder"]) / "report.json").read_text(encoding="utf-8"))
    row = report["robots"]["ur5"]
    assert row["scenes"] == 4 and row["faults"] == 0
    assert sorted(s["seed"] for s in row["scenes_detail"]) == list(load_seeds("single.yaml", 4))
    assert all(s["session"] and Path(s["session"]).is_dir() for s in row["scenes_detail"])


def load_seeds(suite: str, scenes: int) -> list[int]:
    from cell.lab.scenario_suite import load_suite

    return list(load_suite(REPO / "configs" / "scenarios" / suite).seeds[:scenes])
