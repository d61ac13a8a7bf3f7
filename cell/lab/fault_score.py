"""How a scene with an injected fault ended, from its session folder alone (docs/reliability.md).

Per fault: the state the cell came to rest in and how the session ended; the time from the
fault striking (the device first misbehaving) to the controller's stop command for the arm, on
the host's clock (the controller's reaction) and on the sim clock; whether the journal is
complete (an end record, no damaged line); whether ``cell report`` recomputes from the journal
alone what the session itself wrote into ``summary.json`` when it ended. A fault *ends safe* when
the journal is complete, the report recomputes, and the cell rests where nothing moves.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from cell.executive.table import ENDING_OF_STATE
from cell.journal import read_journal_checked
from cell.session import JOURNAL, KILLED, SUMMARY, report, session_ending
from core import CellError

RESTING = tuple(state.value for state in ENDING_OF_STATE)  # where a scene comes to rest: nothing moves


def recomputes(folder: Path) -> bool:
    """``cell report`` gives, from the journal alone, what the session wrote when it ended."""
    written = folder / SUMMARY
    if not written.is_file():
        return False
    try:
        then = json.loads(written.read_text(encoding="utf-8"))
        now = report(folder).as_json()  # rewrites summary.json with the same content
    except (CellError, OSError, ValueError):
        return False
    keys = ("ended", "attempts", "successes", "scenes", "scenes_cleared", "failures", "damaged_lines")
    return all(then.get(k) == now.get(k) for k in keys)


def fault_row(folder: Path | None) -> dict[str, Any]:
    """The fault suite's row of one scene's session folder (None: the session never started)."""
    row: dict[str, Any] = {
        "fired": False,
        "ended": KILLED,
        "state": None,
        "arm_stopped_after_s": None,
        "arm_stopped_after_wall_s": None,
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
    hit_wall, stop_wall = truth.get("hit_wall"), truth.get("arm_stop_wall")
    row["fired"] = truth.get("fired_t") is not None
    row["ended"] = session_ending(records)
    row["state"] = states[-1] if states else None
    row["arm_stopped_after_s"] = round(stop - hit, 4) if hit is not None and stop is not None else None
    if hit_wall is not None and stop_wall is not None:
        row["arm_stopped_after_wall_s"] = round(stop_wall - hit_wall, 4)
    row["journal_complete"] = row["ended"] != KILLED and not journal.damaged
    row["report_recomputes"] = recomputes(folder)
    row["safe"] = bool(row["journal_complete"] and row["report_recomputes"] and row["state"] in RESTING)
    return row
