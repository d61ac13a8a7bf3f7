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


def test_pushes_are_scored_by_what_moved_and_kept_out_of_the_grasp_rate() -> None:
    """A push succeeds when an object in the bin moved and none left it; grasp success counts
    grasps only, action efficiency every action (VPG's), and the journal's own metrics agree."""
    from cell.metrics import compute_metrics

    records: list[dict] = [{"kind": "scene_spawned", "objects": 2}]
    rows: list[
        tuple[str, bool, str | None, list[str], list[str]]
    ] = [  # action, the controller's success, its failure, truth: moved, left
        ("push", True, None, ["a"], []),
        ("push", False, "push_no_effect", [], []),
        ("push", True, None, [], []),  # the controller saw a change, nothing truly moved
        ("grasp", True, None, [], ["a"]),
        ("grasp", False, "empty_grasp", [], []),
    ]
    for i, (action, success, failure, moved, left) in enumerate(rows, start=1):
        records.append(
            {
                "kind": "attempt",
                "index": i,
                "action": action,
                "success": success,
                "failure": failure,
                "wait_s": 0.0,
            }
        )
        records.append(
            {"kind": "attempt_truth", "index": i, "left_pick_bin": left, "moved": moved, "contacts": {}}
        )
    records += [
        {"kind": "scene_end", "cleared": False, "duration_s": 36.0},
        {
            "kind": "scene_truth",
            "scene": 0,
            "objects_present": 2,
            "objects_removed": 1,
            "locations": {"a": "place_bin", "b": "pick_bin"},
        },
    ]
    scene = score_scene(records, seed=1)
    assert [a.kind for a in scene.attempts] == [None, "push_missed", "push_missed", None, "empty_grasp"]
    summary = summarise([scene])
    assert (summary["success_rate"]["successes"], summary["success_rate"]["trials"]) == (1, 2)
    assert summary["action_efficiency"]["value"] == pytest.approx(1 / 5)
    assert summary["pushes"] == 3 and summary["pushes_per_scene"] == 3.0
    assert summary["push_effectiveness"]["successes"] == 1
    assert summary["controller_agreement"]["successes"] == 4  # the third push was called wrongly
    metrics = compute_metrics(records)
    assert (metrics.grasp_attempts, metrics.successes, metrics.pushes) == (2, 1, 3)
    assert metrics.success_rate == pytest.approx(0.5) and metrics.action_efficiency == pytest.approx(0.2)
    assert metrics.push_effectiveness == pytest.approx(2 / 3)  # the controller's own verdicts
