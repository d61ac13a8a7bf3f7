"""A session folder: ``runs/<session>/`` with the config snapshot, the journal, detection
images and ``summary.json``, and the report recomputed from the journal alone: its metrics, how
the session ended, and any journal line that is not a record."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from cell.config import CellConfig
from cell.journal import DamagedLine, Journal, JournalRead, read_journal_checked
from cell.metrics import SessionMetrics, compute_metrics
from core.errors import ConfigError

JOURNAL = "journal.jsonl"
SUMMARY = "summary.json"
DETECTIONS = "detections"  # the annotated frame of every attempt (cell.detection_images)


def new_session(config: CellConfig, root: Path = Path("runs")) -> tuple[Path, Journal]:
    """Create ``root/<cell_id>-<UTC time>``; write the resolved config; open the journal."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    folder = root / f"{config.cell_id}-{stamp}"
    n = 1
    while folder.exists():
        n += 1
        folder = root / f"{config.cell_id}-{stamp}-{n}"
    (folder / DETECTIONS).mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(config.resolved(), sort_keys=False), encoding="utf-8")
    journal = Journal(folder / JOURNAL)
    journal.write("session_start", cell_id=config.cell_id, config=str(config.path), folder=str(folder))
    return folder, journal


@dataclass(frozen=True)
class SessionReport:
    """A session as its journal tells it.

    Attributes:
        ended: How it ended (``session_end``): cleared, gave_up, stopped, estopped, interrupted,
            fault; ``killed`` when the journal has no end record (the process died).
        damaged: Journal lines that are not records, with why.
    """

    metrics: SessionMetrics
    ended: str
    damaged: list[DamagedLine]

    def as_json(self) -> dict[str, Any]:
        return {
            "ended": self.ended,
            "damaged_lines": [{"line": d.number, "reason": d.reason} for d in self.damaged],
            **self.metrics.as_json(),
        }


KILLED = "killed"


def session_ending(records: list[dict[str, Any]]) -> str:
    """How a session ended, from its journal records (``killed`` without an end record)."""
    ends = [r for r in records if r.get("kind") == "session_end"]
    return str(ends[-1].get("how", KILLED)) if ends else KILLED


def read_session_journal(folder: Path) -> JournalRead:
    """The journal of the session in ``folder``, damaged lines named.

    Raises:
        ConfigError: The folder has no journal.
    """
    path = folder / JOURNAL
    if not path.is_file():
        raise ConfigError(folder, "", f"no {JOURNAL} in this folder (not a session?)")
    return read_journal_checked(path)


def report(folder: Path) -> SessionReport:
    """A session's report from its journal alone; rewrites its ``summary.json``.

    Raises:
        ConfigError: The folder has no journal.
    """
    journal = read_session_journal(folder)
    result = SessionReport(compute_metrics(journal.records), session_ending(journal.records), journal.damaged)
    summary: dict[str, Any] = {"session": folder.name, **result.as_json()}
    (folder / SUMMARY).write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return result
