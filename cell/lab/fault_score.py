"""How a scene with an injected fault ended, from its session folder alone (docs/reliability.md).

Per fault: the state the cell came to rest in and how the session ended; the time from the
fault striking to the controller's stop command for the arm (sim clock); whether the journal is
complete (an end record, no damaged line); whether ``cell report`` recomputes the session from
it. A fault *ends safe* when the journal is complete, the report recomputes, and the cell rests
in a state where nothing moves.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cell.journal import read_journal_checked
from cell.session import JOURNAL, KILLED, report, session_ending
from core import CellError

RESTING = ("fault", "stopped", "failed", "done")


def fault_row(folder: Path | None) -> dict[str, Any]:
    """The fault suite's row of one scene's session folder (None: the session never started)."""
    row: dict[str, Any] = {
        "fired": False,
        "ended": KILLED,
        "state": None,
        "arm_stopped_after_s": None,
        "journal_complete": False,
        "report_recomputes": False,
        "safe": False,
    }
    if folder is None or not (folder / JOURNAL).is_file():
        return row
    journal = read_journal_checked(folder / JOURNAL)
    records = journal.records
    states = [r["state"] for r in records if r.get("kind") == "state"]
    truths = [f for r in records if r.get("kind") == "fault_truth" for f in r.get("faults", [])]
    truth = truths[0] if truths else {}
    hit, stop = truth.get("hit_t"), truth.get("arm_stop_t")
    row["fired"] = truth.get("fired_t") is not None
    row["ended"] = session_ending(records)
    row["state"] = states[-1] if states else None
    row["arm_stopped_after_s"] = round(stop - hit, 4) if hit is not None and stop is not None else None
    row["journal_complete"] = row["ended"] != KILLED and not journal.damaged
    try:
        again = report(folder)
        attempts = sum(1 for r in records if r.get("kind") == "attempt")
        row["report_recomputes"] = again.metrics.attempts == attempts and again.ended == row["ended"]
    except CellError:
        row["report_recomputes"] = False
    row["safe"] = bool(row["journal_complete"] and row["report_recomputes"] and row["state"] in RESTING)
    return row
