"""Append-only session journal: one JSON object per line, flushed and synced as written.

Everything the session reports is recomputed from this file, so a crash (even SIGKILL) loses
nothing that was journaled: a partial last line is the only damage a crash can do. Readers skip
lines that are not records and name them (:func:`read_journal_checked`).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TextIO

from cell.events import (
    AttemptEnded,
    Calibrated,
    CellEvent,
    CommandTaken,
    FaultRaised,
    Interrupted,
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


@dataclass(frozen=True)
class DamagedLine:
    """A journal line that is not a record: its 1-based number and why."""

    number: int
    reason: str


@dataclass(frozen=True)
class JournalRead:
    """Every complete record of a journal, in order, and the lines that are not records."""

    records: list[dict[str, Any]]
    damaged: list[DamagedLine]


def read_journal_checked(path: Path) -> JournalRead:
    """Read a journal, naming each line that is not a record instead of dropping it silently:
    invalid UTF-8, not JSON, not a JSON object, or the last line cut short by a crash."""
    records: list[dict[str, Any]] = []
    damaged: list[DamagedLine] = []
    lines = path.read_bytes().split(b"\n")
    torn = lines[-1] != b""  # a complete journal ends with a newline
    for number, raw in enumerate(lines, start=1):
        if not raw:
            continue
        last = number == len(lines)
        try:
            record = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            damaged.append(DamagedLine(number, "invalid UTF-8"))
            continue
        except json.JSONDecodeError as exc:
            reason = (
                "cut short (the session was killed while writing it)"
                if last and torn
                else f"not JSON ({exc.msg})"
            )
            damaged.append(DamagedLine(number, reason))
            continue
        if not isinstance(record, dict):
            damaged.append(DamagedLine(number, "not a JSON object"))
            continue
        records.append(record)
    return JournalRead(records, damaged)


def read_journal(path: Path) -> list[dict[str, Any]]:
    """Every complete record of a journal, in order (:func:`read_journal_checked` names the rest)."""
    return read_journal_checked(path).records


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
        case Interrupted():
            return "interrupted", {"signal": event.signal, "state": event.state, "t": event.t}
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
