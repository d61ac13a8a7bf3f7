"""The monitor folds messages into one row per cell."""

from __future__ import annotations

from cell.monitor import CellRow, apply, render


def test_messages_and_liveliness_update_the_cells_row() -> None:
    rows: dict[str, CellRow] = {}
    apply(rows, "pickcell/a/state", {"kind": "state", "state": "running_capturing"})
    apply(rows, "pickcell/a/detections", {"kind": "detections", "regions": [{}, {}, {}]})
    apply(
        rows,
        "pickcell/a/metrics",
        {
            "kind": "metrics",
            "attempts": 4,
            "success_rate": 0.75,
            "completion_rate": None,
            "picks_per_hour_clock": 300.0,
        },
    )
    apply(rows, "pickcell/a/event", {"kind": "attempt", "attempt": {"index": 4, "failure": "slip"}})
    apply(rows, "pickcell/a/alive", None, alive=False)
    row = rows["a"]
    assert (row.state, row.objects_left, row.attempts, row.success_rate) == ("running_capturing", 3, 4, 0.75)
    assert row.last_failure == "#4 slip" and not row.alive
    assert render(rows).row_count == 1
