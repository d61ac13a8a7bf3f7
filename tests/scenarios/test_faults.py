"""CI guard: every fault of configs/scenarios/faults.yaml, injected in a UR5 scene, ends safe.

The first seed's twelve scenes (about 30 s on 2 cores); the whole suite runs by command
(``cell scenario configs/scenarios/faults.yaml``, docs/reliability.md).
"""

from __future__ import annotations

from pathlib import Path

from cell.lab.scenario_runner import rescore, run_suite
from cell.lab.scenario_suite import load_suite
from tests.conftest import REPO

CONTROL_PERIOD_S = 1 / 120
REACTION_WALL_S = 0.25  # from the device failing to the controller's stop command, host clock [s]
# Faults a cell cannot work through: it must come to rest in ``fault`` with the arm stopped.
FAULTING = {"camera_nan", "camera_frozen", "camera_delay", "camera_error", "arm_protective_stop", "arm_error"}
FAULTING |= {"gripper_error"}


def test_every_injected_fault_ends_safe(tmp_path: Path) -> None:
    suite = load_suite(REPO / "configs" / "scenarios" / "faults.yaml")
    report = run_suite(suite, ["ur5"], 1, workers=2, root=tmp_path)
    rows = report["faults"]
    assert len(rows) == len(suite.faults) == 12
    for row in rows:
        where = row["name"]
        assert row["fired"] and row["safe"], where
        assert row["journal_complete"] and row["report_recomputes"], where
        if row["kind"] in FAULTING:
            assert (row["state"], row["ended"]) == ("fault", "fault"), where
        else:  # the cell works through it (failed attempts at worst) and ends the scene
            assert row["state"] in ("done", "failed") and row["ended"] in ("cleared", "gave_up"), where
        if row["kind"].startswith(("arm_", "gripper_error", "camera_error")):  # the arm stopped at once:
            assert row["arm_stopped_after_s"] <= CONTROL_PERIOD_S, where  # on the sim clock, and
            assert row["arm_stopped_after_wall_s"] <= REACTION_WALL_S, where  # the controller's reaction
    # The report is recomputed from the scenes' journals alone, identically.
    assert rescore(Path(report["folder"]))["faults"] == rows
