"""Scoring from journals: Wilson intervals and the truth-based failure kinds."""

from __future__ import annotations

import pytest

from cell.lab.scenario_score import score_scene, summarise, wilson_interval


def test_wilson_interval_matches_published_values() -> None:
    # Reference: Wilson (1927) score interval; 8/10 -> [0.490, 0.943], 0/10 -> [0, 0.278].
    lo, hi = wilson_interval(8, 10)  # type: ignore[misc]
    assert lo == pytest.approx(0.4902, abs=1e-3) and hi == pytest.approx(0.9433, abs=1e-3)
    lo, hi = wilson_interval(0, 10)  # type: ignore[misc]
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-3)
    assert wilson_interval(0, 0) is None


def journal(attempts: list[tuple[bool, str | None, list[str], dict]], final: dict[str, str]) -> list[dict]:
    records: list[dict] = [{"kind": "scene_spawned", "objects": len(final)}]
    for i, (success, failure, left, contacts) in enumerate(attempts, start=1):
        records.append({"kind": "attempt", "index": i, "success": success, "failure": failure})
        records.append({"kind": "attempt_truth", "index": i, "left_pick_bin": left, "contacts": contacts})
    records.append({"kind": "scene_end", "cleared": True, "duration_s": 36.0})
    records.append({"kind": "scene_truth", "locations": final})
    return records


def test_truth_decides_success_and_names_what_the_sensors_missed() -> None:
    records = journal(
        [
            (True, None, ["a"], {}),  # placed: success
            (True, None, ["b", "c"], {}),  # two at once: multiple_objects
            (True, None, ["d"], {"pick_bin": 3}),  # placed, but the fingers hit the bin: collision
            (False, "slip", ["e"], {}),  # fell onto the table: dropped
            (True, None, [], {}),  # the controller was wrong: nothing left the bin
            (False, "no_feasible_grasp", [], {}),  # the controller's own kind stands
        ],
        {
            "a": "place_bin",
            "b": "place_bin",
            "c": "place_bin",
            "d": "place_bin",
            "e": "dropped",
            "f": "pick_bin",
        },
    )
    scene = score_scene(records, seed=5)
    kinds = [a.kind for a in scene.attempts]
    assert kinds == [None, "multiple_objects", "collision", "dropped", "false_success", "no_feasible_grasp"]
    assert not scene.cleared and scene.controller_cleared and scene.left == 1 and scene.removed == 5
    summary = summarise([scene])
    assert summary["success_rate"]["successes"] == 1 and summary["success_rate"]["trials"] == 6
    assert summary["controller_success_rate"]["successes"] == 4
    assert summary["completion_rate"]["value"] == 0.0
    assert summary["declutter_rate"]["value"] == pytest.approx(5 / 6)
    assert summary["picks_per_hour"] == pytest.approx(100.0)  # 1 success in 36 s
    assert summary["picks_per_hour_ci95"] is None  # one scene: no interval
    lo, hi = summarise([scene, scene])["picks_per_hour_ci95"]
    assert lo == pytest.approx(100.0) and hi == pytest.approx(100.0)  # identical scenes: no spread
