"""What two scenario reports must agree on when only the engine or the run's history differs: the
UR5's rates with their intervals, failure kinds, scene count and every scene's outcome (not its
session folder, not times)."""

from __future__ import annotations

import json
from typing import Any

RATE_KEYS = (
    "success_rate",
    "completion_rate",
    "declutter_rate",
    "action_efficiency",
    "failure_kinds",
    "scenes",
)


def rates(report: dict[str, Any], robot: str = "ur5") -> dict[str, Any]:
    row = report["robots"][robot]
    outcomes = [{k: v for k, v in s.items() if k != "session"} for s in row["scenes_detail"]]
    return {**{k: row[k] for k in RATE_KEYS}, "scenes_detail": outcomes}


def last_json(stdout: str) -> dict[str, Any]:
    """The report line: `--json` prints it last (Ray's raylet may print its own lines before it,
    e.g. that a worker died)."""
    return dict(json.loads(stdout.strip().splitlines()[-1]))
