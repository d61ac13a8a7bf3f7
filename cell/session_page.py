"""``cell report runs/<session> --html``: one self-contained page of a session, from its journal.

How the session ended, the metrics table, plots of cycle time, perception latency and the arm's
wait per attempt, and a row per journaled attempt with its annotated detection image, failure
kind and detail. Like ``cell report`` it needs only the folder (a crashed session's too).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cell.detection_images import attempt_image
from cell.html_page import cell, esc, figure_uri, image_uri, img, num, page, series_figure, table
from cell.metrics import compute_metrics
from cell.session import DETECTIONS, read_session_journal, session_ending

SESSION_PAGE = "session.html"
METRIC_ROWS: tuple[tuple[str, str, float, str, int], ...] = (
    # (field, label, scale, unit, digits)
    ("attempts", "attempts", 1.0, "", 0),
    ("successes", "successful picks", 1.0, "", 0),
    ("success_rate", "grasp success", 100.0, " %", 1),
    ("action_efficiency", "action efficiency", 100.0, " %", 1),
    ("pushes", "pushes", 1.0, "", 0),
    ("scenes", "scenes", 1.0, "", 0),
    ("scenes_cleared", "scenes cleared", 1.0, "", 0),
    ("completion_rate", "completion", 100.0, " %", 1),
    ("declutter_rate", "declutter (ground truth)", 100.0, " %", 1),
    ("picks_per_hour_clock", "picks per hour (drivers' clock)", 1.0, "", 0),
    ("picks_per_hour_wall", "picks per hour (wall clock)", 1.0, "", 0),
    ("cycle_s_mean", "cycle time mean [s]", 1.0, "", 2),
    ("cycle_s_p95", "cycle time p95 [s]", 1.0, "", 2),
    ("perception_ms_mean", "perception mean [ms]", 1.0, "", 1),
    ("perception_ms_p95", "perception p95 [ms]", 1.0, "", 1),
    ("arm_wait_s_mean", "arm wait mean [s]", 1.0, "", 3),
    ("arm_wait_s_total", "arm wait total [s]", 1.0, "", 2),
)


def _action(record: dict[str, Any]) -> str:
    """The action, and the ladder's rung that chose it where that says more."""
    action, rung = str(record.get("action", "grasp")), str(record.get("rung") or "")
    return f"{action} ({rung})" if rung and rung != action else action


def _outcome(record: dict[str, Any]) -> str:
    if record.get("success"):
        return "moved" if record.get("action") == "push" else "success"
    return str(record.get("failure") or "failed")


def session_html(folder: Path) -> str:
    """The page of the session in ``folder``.

    Raises:
        ConfigError: The folder has no journal.
    """
    journal = read_session_journal(folder)
    records = journal.records
    metrics = compute_metrics(records).as_json()
    attempts = [r for r in records if r.get("kind") == "attempt"]
    start = next((r for r in records if r.get("kind") == "session_start"), {})
    ended = session_ending(records)
    parts = [
        f"<p>cell <b>{esc(start.get('cell_id', '?'))}</b>, config {esc(start.get('config', '?'))}; "
        f"session ended <b>{esc(ended)}</b>; {len(attempts)} attempts journaled"
        + (f"; {len(journal.damaged)} damaged journal lines" if journal.damaged else "")
        + "</p>",
        "<h2>Metrics</h2>",
        _metrics_table(metrics),
    ]
    if attempts:
        parts += ["<h2>Per attempt</h2>", img(_plots(attempts), "cycle time, perception, arm wait")]
    parts += ["<h2>Attempts</h2>", _attempts_table(folder, attempts)]
    if journal.damaged:
        parts.append("<h2>Damaged journal lines</h2>")
        parts.append(table(["line", "reason"], [[cell(d.number), cell(d.reason)] for d in journal.damaged]))
    return page(f"Session {folder.name}", parts)


def _metrics_table(metrics: dict[str, Any]) -> str:
    rows = [
        [cell(label), num(metrics.get(key), digits, scale, unit)]
        for key, label, scale, unit, digits in METRIC_ROWS
    ]
    failures = ", ".join(f"{k} {v}" for k, v in (metrics.get("failures") or {}).items()) or "none"
    rows.append([cell("failure kinds"), cell(failures)])
    return table(["metric", "value"], rows)


def _plots(attempts: list[dict[str, Any]]) -> str:
    x = list(range(1, len(attempts) + 1))
    series = {
        "cycle time": (x, [float(a.get("cycle_s") or 0.0) for a in attempts]),
        "perception latency": (x, [float(a.get("perception_ms") or 0.0) for a in attempts]),
        "arm wait": (x, [float(a.get("wait_s") or 0.0) for a in attempts]),
    }
    units = {"cycle time": "s", "perception latency": "ms", "arm wait": "s"}
    return figure_uri(series_figure(series, units))


def _attempts_table(folder: Path, attempts: list[dict[str, Any]]) -> str:
    headers = [
        "scene",
        "attempt",
        "action",
        "outcome",
        "detail",
        "grasp",
        "cycle s",
        "perception ms",
        "wait s",
        "frame",
    ]
    rows, classes = [], []
    for a in attempts:
        grasp = a.get("grasp") or {}
        kind = f"{grasp.get('kind', '')} score {grasp.get('score', 0):.2f}" if grasp else "-"
        label = f"scene {a.get('scene', 0)} attempt {a.get('index', 0)}"
        frame = attempt_image(folder / DETECTIONS, a.get("scene", 0), a.get("index", 0))
        rows.append(
            [
                cell(a.get("scene", 0)),
                cell(a.get("index", 0)),
                cell(_action(a)),
                cell(_outcome(a), "outcome"),
                cell(a.get("detail", "")),
                cell(kind),
                num(a.get("cycle_s")),
                num(a.get("perception_ms"), 1),
                num(a.get("wait_s"), 3),
                f"<td>{img(image_uri(frame), label, 'frame')}</td>",
            ]
        )
        classes.append("ok" if a.get("success") else "failed")
    return table(headers, rows, classes)


def write_session_page(folder: Path) -> Path:
    """Write ``<folder>/session.html``; returns its path.

    Raises:
        ConfigError: The folder has no journal.
    """
    out = folder / SESSION_PAGE
    out.write_text(session_html(folder), encoding="utf-8")
    return out
