"""A session folder: ``runs/<session>/`` with the config snapshot, the journal, detection
images and ``summary.json``, and the report recomputed from the journal alone."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import yaml

from cell.config import CellConfig
from cell.journal import Journal, read_journal
from cell.metrics import SessionMetrics, compute_metrics
from core.errors import ConfigError

JOURNAL = "journal.jsonl"
SUMMARY = "summary.json"


def new_session(config: CellConfig, root: Path = Path("runs")) -> tuple[Path, Journal]:
    """Create ``root/<cell_id>-<UTC time>``; write the resolved config; open the journal."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    folder = root / f"{config.cell_id}-{stamp}"
    n = 1
    while folder.exists():
        n += 1
        folder = root / f"{config.cell_id}-{stamp}-{n}"
    (folder / "detections").mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(config.resolved(), sort_keys=False), encoding="utf-8")
    journal = Journal(folder / JOURNAL)
    journal.write("session_start", cell_id=config.cell_id, config=str(config.path), folder=str(folder))
    return folder, journal


def report(folder: Path) -> SessionMetrics:
    """Metrics of a session from its journal; rewrites its ``summary.json``.

    Raises:
        ConfigError: The folder has no journal.
    """
    path = folder / JOURNAL
    if not path.is_file():
        raise ConfigError(folder, "", f"no {JOURNAL} in this folder (not a session?)")
    metrics = compute_metrics(read_journal(path))
    summary: dict[str, Any] = {"session": folder.name, **metrics.as_json()}
    (folder / SUMMARY).write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return metrics
