"""``cell bench sweep``: every leg runs the same seeds to the same rates, and Ray's tasks are sized
for the run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from cell.lab.scene_engines import MAX_BATCH_SCENES, batch_size
from tests.conftest import REPO
from tests.scenarios.rates import last_json


def test_a_ray_task_holds_one_scene_in_a_short_run_and_a_batch_in_a_long_one() -> None:
    assert batch_size(8, 2) == 1  # a few tasks per CPU: the run's tail stays short
    assert batch_size(40, 2) == 5
    assert batch_size(100_000, 2) == MAX_BATCH_SCENES
    assert batch_size(0, 0) == 1


def test_the_sweep_reports_each_engine_and_the_same_rates(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            str(Path(sys.executable).parent / "cell"),
            "bench",
            "sweep",
            str(REPO / "configs" / "scenarios" / "single.yaml"),
            "--scenes",
            "2",
            "--workers",
            "1",
            "--json",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    result = last_json(done.stdout)
    assert [(leg["engine"], leg["workers"]) for leg in result["legs"]] == [("local", 1), ("ray", 1)]
    assert all(leg["wall_s"] > 0 and leg["scenes_per_hour"] > 0 for leg in result["legs"])
    assert result["legs"][1]["cluster_start_s"] > 0  # the loopback cluster the Ray leg held
    assert result["same_rates"] is True and result["rates"]["success_rate"]["trials"] >= 2
    assert set(result["ray_overhead"]) == {"1"} and result["speedup"]["local"] == {"1": 1.0}
