"""Scoring scenario scenes from their journals: the controller's records plus the sim's truth.

Definitions (the thesis's, section 4.2, measured with ground truth instead of an observer):

- an attempt **succeeds** when exactly one object left the pick bin during it, that object ends in
  the place bin, and the robot touched neither the table, a bin nor the camera mount;
- **success-rate** = successful attempts / attempts; a scene with no feasible grasp is a failed
  attempt (the controller journals it as one); multi-object grasps and grasps with collision are
  failures;
- **completion-rate** = scenes whose pick bin is truly empty at the end / scenes;
- **declutter rate** = objects out of the pick bin at the end / objects spawned;
- **picks per hour** = successful attempts / scene time on the sim clock (compute charged), with a
  95 % percentile-bootstrap interval over scenes (rates get Wilson intervals).

A failed attempt's kind is the truth where the truth knows more (``collision``,
``multiple_objects``, ``dropped``, ``not_placed``, ``false_success`` when the controller's
sensors said success and no object left the bin), else the controller's own failure kind.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

Z_95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float] | None:
    """Wilson score interval of a binomial proportion (95 % by default); None without trials."""
    if trials <= 0:
        return None
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return (lo, hi)


@dataclass(frozen=True)
class AttemptScore:
    """One attempt scored with ground truth. A push (``action``) succeeded when an object in the
    bin moved and none left it, without touching the cell; ``success`` of a pick is one object
    placed without touching it."""

    index: int
    success: bool
    controller_success: bool
    kind: str | None  # failure kind, None on success
    removed: int
    collision: bool
    perception_ms: float
    action: str = "grasp"


@dataclass(frozen=True)
class SceneScore:
    """One scene, scored.

    Attributes:
        seed: The scene's seed.
        objects: Objects spawned. removed / placed / dropped / left: at the end, by location.
        cleared: The pick bin is truly empty at the end. controller_cleared: what it said.
        duration_s: Scene time on the sim clock [s].
    """

    seed: int
    objects: int
    removed: int
    placed: int
    dropped: int
    left: int
    cleared: bool
    controller_cleared: bool
    duration_s: float
    attempts: list[AttemptScore] = field(default_factory=list)
    fault: str = ""

    def as_json(self) -> dict[str, Any]:
        return asdict(self)


def _push_verdict(left: list[str], collision: bool, moved: bool) -> tuple[bool, str | None]:
    success = moved and not left and not collision
    return success, None if success else "collision" if collision else "pushed_out" if left else "push_missed"


def _pick_verdict(
    attempt: dict[str, Any], left: list[str], collision: bool, final: dict[str, str]
) -> tuple[bool, str | None]:
    placed = len(left) == 1 and final.get(left[0]) == "place_bin"
    if placed and not collision:
        return True, None
    if collision:
        return False, "collision"
    if len(left) > 1:
        return False, "multiple_objects"
    if len(left) == 1:
        return False, "dropped" if final.get(left[0]) == "dropped" else "not_placed"
    if attempt.get("success"):
        return False, "false_success"
    return False, attempt.get("failure") or "unspecified"


def _attempt_kind(attempt: dict[str, Any], truth: dict[str, Any], final: dict[str, str]) -> AttemptScore:
    left = list(truth.get("left_pick_bin", []))
    collision = bool(truth.get("contacts"))
    action = str(attempt.get("action", "grasp"))
    if action == "push":
        success, kind = _push_verdict(left, collision, bool(truth.get("moved")))
    else:
        success, kind = _pick_verdict(attempt, left, collision, final)
    return AttemptScore(
        attempt["index"],
        success,
        bool(attempt.get("success")),
        kind,
        len(left),
        collision,
        float(attempt.get("perception_ms", 0.0)),
        action,
    )


def score_scene(records: list[dict[str, Any]], seed: int) -> SceneScore:
    """Score the one scene of a scenario session journal."""
    truth = next((r for r in records if r.get("kind") == "scene_truth"), None)
    end = next((r for r in records if r.get("kind") == "scene_end"), None)
    spawned = next((r for r in records if r.get("kind") == "scene_spawned"), None)
    fault = next((r for r in records if r.get("kind") == "fault"), None)
    final: dict[str, str] = dict(truth.get("locations", {})) if truth else {}
    attempt_truth = {r["index"]: r for r in records if r.get("kind") == "attempt_truth"}
    attempts = [
        _attempt_kind(a, attempt_truth.get(a["index"], {}), final)
        for a in records
        if a.get("kind") == "attempt"
    ]
    locations = Counter(final.values())
    objects = len(final) if final else int(spawned["objects"]) if spawned else 0
    return SceneScore(
        seed=seed,
        objects=objects,
        removed=objects - locations.get("pick_bin", 0) if final else 0,
        placed=locations.get("place_bin", 0),
        dropped=locations.get("dropped", 0),
        left=locations.get("pick_bin", 0) if final else objects,
        cleared=bool(final) and locations.get("pick_bin", 0) == 0,
        controller_cleared=bool(end and end.get("cleared")),
        duration_s=float(end.get("duration_s", 0.0)) if end else 0.0,
        attempts=attempts,
        fault=str(fault.get("error", "")) if fault else "",
    )


BOOTSTRAP_RESAMPLES = 2000


def picks_per_hour_interval(scenes: list[SceneScore], seed: int = 0) -> tuple[float, float] | None:
    """95 % percentile-bootstrap interval of picks per hour, resampling whole scenes (seeded)."""
    if len(scenes) < 2:
        return None
    picks = np.array([sum(a.success for a in s.attempts if a.action != "push") for s in scenes], dtype=float)
    time_s = np.array([s.duration_s for s in scenes], dtype=float)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(scenes), size=(BOOTSTRAP_RESAMPLES, len(scenes)))
    totals = time_s[idx].sum(axis=1)
    rates = 3600.0 * picks[idx].sum(axis=1) / np.where(totals > 0, totals, np.nan)
    lo, hi = np.nanpercentile(rates, [2.5, 97.5])
    return (float(lo), float(hi))


def _rate(successes: int, trials: int) -> dict[str, Any]:
    interval = wilson_interval(successes, trials)
    return {
        "value": successes / trials if trials else None,
        "ci95": list(interval) if interval else None,
        "successes": successes,
        "trials": trials,
    }


def summarise(scenes: list[SceneScore]) -> dict[str, Any]:
    """Rates with Wilson 95 % intervals, throughput, perception latency and failure kinds."""
    every = [a for s in scenes for a in s.attempts]
    attempts = [a for a in every if a.action != "push"]  # grasps: the thesis's success-rate
    pushes = [a for a in every if a.action == "push"]
    successes = sum(a.success for a in attempts)
    perception = [a.perception_ms for a in every if a.perception_ms > 0]
    clock = sum(s.duration_s for s in scenes)
    kinds = Counter(a.kind for a in every if a.kind)
    return {
        "scenes": len(scenes),
        "attempts": len(attempts),
        "actions": len(every),
        "success_rate": _rate(successes, len(attempts)),
        "action_efficiency": _rate(successes, len(every)),
        "pushes": len(pushes),
        "pushes_per_scene": len(pushes) / len(scenes) if scenes else None,
        "push_effectiveness": _rate(sum(a.success for a in pushes), len(pushes)),
        "completion_rate": _rate(sum(s.cleared for s in scenes), len(scenes)),
        "declutter_rate": _rate(sum(s.removed for s in scenes), sum(s.objects for s in scenes)),
        "controller_success_rate": _rate(sum(a.controller_success for a in attempts), len(attempts)),
        "controller_agreement": _rate(sum(a.controller_success == a.success for a in every), len(every)),
        "picks_per_hour": 3600.0 * successes / clock if clock > 0 else None,
        "picks_per_hour_ci95": picks_per_hour_interval(scenes),
        "perception_ms_p50": float(np.median(perception)) if perception else None,
        "perception_ms_p95": float(np.percentile(perception, 95)) if perception else None,
        "objects": sum(s.objects for s in scenes),
        "placed": sum(s.placed for s in scenes),
        "dropped": sum(s.dropped for s in scenes),
        "faults": sum(1 for s in scenes if s.fault),
        "failure_kinds": dict(kinds.most_common()),
    }
