"""Append-only session journal: one JSON object per line, flushed and synced as written.

Everything the session reports is recomputed from this file, so a crash (even SIGKILL) loses
nothing that was journaled: a partial last line is the only possible damage, and readers skip it.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, TextIO

from cell.events import (
    AttemptEnded,
    Calibrated,
    CellEvent,
    CommandTaken,
    FaultRaised,
    SceneEnded,
    SceneStarted,
    SessionEnded,
    StateChanged,
    Subscriber,
)

SCHEMA = 1


class Journal:
    """Writes ``journal.jsonl`` in a session folder."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file: TextIO = path.open("a", encoding="utf-8")
        self.records: list[dict[str, Any]] = []  # what this process wrote, for live metrics

    def write(self, kind: str, **fields: Any) -> dict[str, Any]:
        """Append one record (``kind`` plus fields, wall time added) and make it durable."""
        record = {"schema": SCHEMA, "kind": kind, "wall_time": time.time(), **fields}
        self._file.write(json.dumps(record, default=json_default) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.records.append(record)
        return record

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def json_default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "value"):
        return value.value
    return str(value)


def read_journal(path: Path) -> list[dict[str, Any]]:
    """Every complete record of a journal, in order (a torn last line is skipped)."""
    records = []
    with path.open(encoding="utf-8") as f:
        for line in f:
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # the line a crash cut short
    return records


def journal_record(event: CellEvent) -> tuple[str, dict[str, Any]] | None:
    """The journal line (kind, fields) of a controller event; None for events not journaled
    (detections are pictures and bus messages, not journal lines; metrics are recomputed)."""
    match event:
        case StateChanged():
            return "state", {
                "event": event.trigger,
                "source": event.source,
                "state": event.state,
                "t": event.t,
            }
        case Calibrated():
            return "calibrated", {"frames": event.frames, "t": event.t}
        case CommandTaken():
            return "command", {"command": event.command, "state": event.state, "t": event.t}
        case SceneStarted():
            return "scene_start", {"scene": event.scene, "t": event.t}
        case AttemptEnded():
            return "attempt", {"scene": event.scene, **event.record.as_json()}
        case SceneEnded():
            return "scene_end", asdict(event)
        case FaultRaised():
            return "fault", {"error": event.error, "type": event.type, "t": event.t}
        case SessionEnded():
            return "session_end", {"how": event.how, "scenes": event.scenes, "t": event.t}
    return None


def journal_subscriber(journal: Journal) -> Subscriber:
    """Writes every journaled event to ``journal`` as it happens."""

    def write(event: CellEvent) -> None:
        line = journal_record(event)
        if line is not None:
            journal.write(line[0], **line[1])

    return write
