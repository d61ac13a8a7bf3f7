"""Session metrics, recomputed from the journal alone (definitions: docs/metrics.md, from the thesis).

- success-rate = successful grasp attempts / grasp attempts (a frame where nothing could be
  planned is a failed grasp attempt; multi-object picks and picks with collision are failures);
  pushes are not grasps;
- action efficiency = objects picked / attempts of every kind (grasps, pushes, frames where
  nothing could be done), as VPG reports it;
- pushes per scene, and push effectiveness = pushes that moved their object / pushes;
- completion-rate = scenes cleared / scenes (cleared: the background model sees no object region);
- declutter rate = objects removed / objects present, when a scene's true object count was
  journaled by the sim runner after the scene (``scene_truth``); the controller never knows it;
- picks per hour = successful picks / scene time, on the drivers' clock and on the wall clock;
- cycle time mean and p95, perception latency mean and p95, arm wait time mean and total;
- failure-kind counts.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from cell.events import AttemptEnded, CellEvent, EventStream, MetricsUpdated, SceneEnded


@dataclass(frozen=True)
class SessionMetrics:
    attempts: int
    successes: int
    success_rate: float | None
    grasp_attempts: int
    action_efficiency: float | None
    pushes: int
    pushes_per_scene: float | None
    push_effectiveness: float | None
    scenes: int
    scenes_cleared: int
    completion_rate: float | None
    declutter_rate: float | None
    picks_per_hour_clock: float | None
    picks_per_hour_wall: float | None
    cycle_s_mean: float | None
    cycle_s_p95: float | None
    perception_ms_mean: float | None
    perception_ms_p95: float | None
    arm_wait_s_mean: float | None
    arm_wait_s_total: float
    failures: dict[str, int] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        return asdict(self)


def _ratio(a: float, b: float) -> float | None:
    return a / b if b else None


def _mean(xs: list[float]) -> float | None:
    return float(np.mean(xs)) if xs else None


def _p95(xs: list[float]) -> float | None:
    return float(np.percentile(xs, 95)) if xs else None


def compute_metrics(records: list[dict[str, Any]]) -> SessionMetrics:
    """Metrics of every attempt and scene in ``records`` (journal lines)."""
    attempts = [r for r in records if r.get("kind") == "attempt"]
    grasps = [a for a in attempts if a.get("action", "grasp") != "push"]
    pushes = [a for a in attempts if a.get("action") == "push"]
    scenes = [r for r in records if r.get("kind") == "scene_end"]
    truths = {r["scene"]: r for r in records if r.get("kind") == "scene_truth"}
    successes = sum(1 for a in grasps if a["success"])
    cycles = [a["cycle_s"] for a in attempts if a.get("cycle_s", 0) > 0]
    perception = [a["perception_ms"] for a in attempts if a.get("perception_ms", 0) > 0]
    waits = [a["wait_s"] for a in attempts]
    clock_time = sum(s.get("duration_s", 0.0) for s in scenes)
    wall_time = sum(s.get("wall_s", 0.0) for s in scenes)
    removed = sum(t["objects_removed"] for t in truths.values())
    present = sum(t["objects_present"] for t in truths.values())
    return SessionMetrics(
        attempts=len(attempts),
        successes=successes,
        success_rate=_ratio(successes, len(grasps)),
        grasp_attempts=len(grasps),
        action_efficiency=_ratio(successes, len(attempts)),
        pushes=len(pushes),
        pushes_per_scene=_ratio(len(pushes), len(scenes)),
        push_effectiveness=_ratio(sum(1 for a in pushes if a["success"]), len(pushes)),
        scenes=len(scenes),
        scenes_cleared=sum(1 for s in scenes if s["cleared"]),
        completion_rate=_ratio(sum(1 for s in scenes if s["cleared"]), len(scenes)),
        declutter_rate=_ratio(removed, present) if truths else None,
        picks_per_hour_clock=_ratio(3600.0 * successes, clock_time),
        picks_per_hour_wall=_ratio(3600.0 * successes, wall_time),
        cycle_s_mean=_mean(cycles),
        cycle_s_p95=_p95(cycles),
        perception_ms_mean=_mean(perception),
        perception_ms_p95=_p95(perception),
        arm_wait_s_mean=_mean(waits),
        arm_wait_s_total=float(sum(waits)),
        failures=dict(Counter(a["failure"] for a in attempts if a.get("failure"))),
    )


class MetricsFeed:
    """Subscriber: after every attempt and scene, the session's metrics so far as an event.

    Recomputed from the journal's own records (``Journal.records``), so the rolling figures are
    the ones ``cell report`` will give. Subscribe it after the journal.
    """

    def __init__(self, records: list[dict[str, Any]], events: EventStream) -> None:
        self.records, self.events = records, events

    def on_event(self, event: CellEvent) -> None:
        if isinstance(event, AttemptEnded | SceneEnded):
            self.events.emit(MetricsUpdated(compute_metrics(self.records).as_json()))
