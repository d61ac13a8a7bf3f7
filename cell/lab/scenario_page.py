"""A scenario run's page (``runs/<run>/report.html``): per robot the rates with their intervals
beside the paper's figures, failure kinds, the run's plot, and a link to each scene's page."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from cell.html_page import cell, esc, img, num, page, png_uri, table
from cell.lab.scenario_report import RATES, rate_text
from cell.session_page import SESSION_PAGE, write_session_page

RUN_PAGE = "report.html"


def _rate(rate: dict[str, Any] | None) -> str:
    return cell(rate_text(rate) if rate else "-", "num")


def _scene_link(folder: Path, session: str) -> str:
    if not session:
        return cell("no session")
    target = Path(session) / SESSION_PAGE
    href = os.path.relpath(target.resolve(), folder.resolve())
    if not target.is_file():
        return cell("no page")
    return f'<td><a href="{esc(href)}">{esc(Path(session).name)}</a></td>'


def scenario_html(report: dict[str, Any], folder: Path) -> str:
    """The page of the scenario run ``report`` (its ``report.json``) in ``folder``."""
    paper = report.get("paper") or {}
    headers = ["robot", *(label for _, label in RATES), "picks/h", "slips / drops", "perception p50 ms"]
    rows = []
    for robot, row in report["robots"].items():
        rows.append(
            [
                cell(robot),
                *(_rate(row.get(key)) for key, _ in RATES),
                num(row.get("picks_per_hour"), 0),
                cell(f"{row['failure_kinds'].get('slip', 0)} / {row.get('dropped', 0)}", "num"),
                num(row.get("perception_ms_p50"), 1),
            ]
        )
    if paper:
        rows.append(
            [
                cell(f"paper: {paper.get('source', '')}"),
                *(num(paper.get(key), 1, 100.0, " %") for key, _ in RATES),
                cell("-"),
                cell("-"),
                cell("-"),
            ]
        )
    parts = [
        f"<p>{esc(report.get('description', ''))}</p>",
        f"<p>{len(report['seeds'])} scenes per robot, scorer {esc(report.get('scorer', 'config'))}, "
        f"detector {esc(report.get('detector', 'config'))}, "
        f"{esc(report.get('wall_s', '?'))} s wall, {esc(report.get('workers', '?'))} workers; "
        "rates with 95 % Wilson intervals, scored with ground truth after each scene.</p>",
        "<h2>Rates</h2>",
        table(headers, rows),
    ]
    if paper.get("note"):
        parts.append(f'<p class="muted">{esc(paper["note"])}</p>')
    parts.append(img(png_uri(folder / "report.png"), "rates and failure kinds"))
    for robot, row in report["robots"].items():
        kinds = row.get("failure_kinds") or {}
        parts += [f"<h2>{esc(robot)}: failure kinds</h2>"]
        parts.append(
            table(["kind", "attempts"], [[cell(k), num(v, 0)] for k, v in kinds.items()])
            if kinds
            else "<p>none</p>"
        )
        parts.append(f"<h2>{esc(robot)}: scenes</h2>")
        scene_rows, classes = [], []
        for s in row.get("scenes_detail", []):
            scene_rows.append(
                [
                    cell(s["seed"]),
                    num(s["objects"], 0),
                    num(s["placed"], 0),
                    num(s["dropped"], 0),
                    num(s["left"], 0),
                    cell("yes" if s["cleared"] else "no", "outcome"),
                    _scene_link(folder, s.get("session", "")),
                ]
            )
            classes.append("ok" if s["cleared"] else "failed")
        parts.append(
            table(
                ["seed", "objects", "placed", "dropped", "left", "cleared", "scene page"], scene_rows, classes
            )
        )
    return page(f"Scenario run {folder.name}: {report['suite']}", parts)


def write_scenario_page(report: dict[str, Any], folder: Path) -> Path:
    """Write ``<folder>/report.html``; returns its path."""
    out = folder / RUN_PAGE
    out.write_text(scenario_html(report, folder), encoding="utf-8")
    return out


def write_scene_pages(report: dict[str, Any]) -> None:
    """(Re)write every scene's ``session.html`` from its journal."""
    for row in report["robots"].values():
        for scene in row.get("scenes_detail", []):
            if scene.get("session") and Path(scene["session"]).is_dir():
                write_session_page(Path(scene["session"]))
