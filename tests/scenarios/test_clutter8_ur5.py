"""CI guard: a CI-sized subset of the clutter8 suite on the UR5, scored with ground truth.

The full suites run by command (``cell scenario``, docs/scenarios.md); this keeps their figures
from regressing. Scenes are deterministic from their seeds, so the measured figures below are
exact for this code; the floors sit just under them.
"""

from __future__ import annotations

from pathlib import Path

from cell.lab.scenario_runner import rescore, run_suite
from cell.lab.scenario_suite import load_suite
from tests.conftest import REPO

SCENES = 6  # seeds 1000-1005 of configs/scenarios/clutter8.yaml; ~40 s on 2 cores


def test_clutter8_on_the_ur5_holds_its_success_and_completion_rates(tmp_path: Path) -> None:
    suite = load_suite(REPO / "configs" / "scenarios" / "clutter8.yaml")
    report = run_suite(suite, ["ur5"], SCENES, workers=2, root=tmp_path)
    row = report["robots"]["ur5"]
    success, completion, declutter = row["success_rate"], row["completion_rate"], row["declutter_rate"]
    print(
        f"success {success['successes']}/{success['trials']}, completion {completion['successes']}/{SCENES}, "
        f"declutter {declutter['successes']}/{declutter['trials']}, kinds {row['failure_kinds']}"
    )
    assert row["scenes"] == SCENES and row["faults"] == 0
    # Measured with the default (CNN) scorer: grasp success 48/54 = 88.9 %, completion 6/6,
    # declutter 48/48, action efficiency 48/57 = 84.2 %, controller agreement 56/57 (December 24,
    # sixth session: the place bin's spots and the grip watched over the transfer; before them
    # 46/51, 5/6, 47/48, with the one-pass IK of December 24, whose joints differ from the IK
    # before by 1e-13 rad: the sim's contacts diverge from that alone; before it 47/51, 6/6,
    # 48/48, action efficiency 47/54 = 87.0 %; before the blended, full-speed motion
    # of issue #19: 48/52, 6/6, 48/48, 48/55; before the recovery of issue #18:
    # 45/59, 3/6, 45/48; before the one gripper model of issue #17: 35/53, 1/6, 35/48; before
    # the perception coverage work of issue #4: 33/53, 1/6, 33/48).
    assert success["value"] >= 0.88
    assert completion["successes"] >= 6
    assert declutter["value"] >= 0.97
    assert row["action_efficiency"]["value"] >= 0.82
    assert row["controller_agreement"]["value"] >= 0.96
    # The report is recomputed from the scenes' journals alone, identically (`cell report RUN`).
    again = rescore(Path(report["folder"]))["robots"]["ur5"]
    assert again["success_rate"] == success and again["completion_rate"] == completion
