"""What a person reads of a scenario run: a table beside the papers' figures, and a plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

RATES: tuple[tuple[str, str], ...] = (
    ("success_rate", "grasp success"),
    ("completion_rate", "completion"),
    ("declutter_rate", "declutter"),
    ("action_efficiency", "action efficiency"),
)


def rate_text(rate: dict[str, Any]) -> str:
    """A rate with its 95 % interval: ``93.1 % [85-97]``, or ``-`` when it has no trials."""
    if rate["value"] is None:
        return "-"
    lo, hi = rate["ci95"]
    return f"{100 * rate['value']:.1f} % [{100 * lo:.0f}-{100 * hi:.0f}]"


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def print_report(report: dict[str, Any], console: Console) -> None:
    """One row per robot, the paper's figures in the last columns."""
    paper = report.get("paper") or {}
    scorer = report.get("scorer", "config")
    if report.get("detector", "config") != "config":
        scorer = f"{scorer}, detector: {report['detector']}"
    scenes = len(report["seeds"])
    table = Table(
        title=f"{report['suite']} (scorer: {scorer}): {scenes} scenes per robot ({report['wall_s']} s)"
    )
    for name in (
        "robot",
        "grasp success [95 % CI]",
        "completion",
        "declutter",
        "action efficiency",
        "pushes/scene (moved)",
        "picks/h",
        "slips / drops",
        "perception p50 ms",
    ):
        table.add_column(name, justify="left" if name == "robot" else "right")
    table.add_column("top failures")
    table.add_column("paper success / completion", justify="right")
    paper_cell = " / ".join(
        "-" if paper.get(k) is None else f"{100 * paper[k]:.1f} %"
        for k in ("success_rate", "completion_rate")
    )
    for robot, row in report["robots"].items():
        kinds = ", ".join(f"{k} {v}" for k, v in list(row["failure_kinds"].items())[:3]) or "none"
        pph = row["picks_per_hour"]
        moved = row.get("push_effectiveness") or {"value": None}
        pushes = "-" if row.get("pushes_per_scene") is None else f"{row['pushes_per_scene']:.2f}"
        table.add_row(
            robot,
            *(rate_text(row[key]) if key in row else "-" for key, _ in RATES),
            pushes if moved["value"] is None else f"{pushes} ({100 * moved['value']:.0f} %)",
            "-" if pph is None else f"{pph:.0f}",
            # Beside the speed: objects lost from the grip (slips) and those that fell outside
            # both bins (drops, ground truth) — what moving faster may cost.
            f"{row['failure_kinds'].get('slip', 0)} / {row.get('dropped', 0)}",
            _ms(row["perception_ms_p50"]),
            kinds,
            paper_cell,
        )
    console.print(table)
    if paper:
        console.print(f"paper: {paper.get('source', '')} {paper.get('note', '')}".rstrip())
    if report.get("faults"):
        print_faults(report["faults"], console)
    console.print(f"report: {report['folder']}/report.json, report.png and report.html")


def _yes(value: bool) -> str:
    return "[green]yes[/]" if value else "[red]no[/]"


def print_faults(rows: list[dict[str, Any]], console: Console) -> None:
    """A fault suite's table: how each injected fault ended (docs/reliability.md)."""
    safe = sum(r["safe"] for r in rows)
    table = Table(title=f"faults: {safe} of {len(rows)} ended safe")
    for name in ("fault", "robot", "seed", "fired", "ends in", "session", "arm stopped after (wall / sim)"):
        table.add_column(
            name, justify="left" if name in ("fault", "robot", "ends in", "session") else "right"
        )
    for name in ("journal complete", "report recomputes", "safe"):
        table.add_column(name, justify="center")
    for r in rows:
        after, wall = r["arm_stopped_after_s"], r.get("arm_stopped_after_wall_s")
        stopped = "-" if after is None else f"{1000 * (wall or 0.0):.1f} ms / {after:.3f} s"
        table.add_row(
            r["name"],
            r["robot"],
            str(r["seed"]),
            _yes(r["fired"]),
            str(r["state"]),
            r["ended"],
            stopped,
            _yes(r["journal_complete"]),
            _yes(r["report_recomputes"]),
            _yes(r["safe"]),
        )
    console.print(table)


def plot_report(report: dict[str, Any], path: Path) -> None:
    """Rates with their intervals per robot (paper figures as black marks) and failure kinds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    robots = list(report["robots"])
    fig, (ax_rates, ax_fail) = plt.subplots(1, 2, figsize=(12, 4.5))
    x = np.arange(len(robots))
    rates = [(key, label) for key, label in RATES if all(key in report["robots"][r] for r in robots)]
    width = 0.8 / len(rates)

    def offset(i: int) -> float:
        return (i - (len(rates) - 1) / 2) * width

    for i, (key, label) in enumerate(rates):
        values = [report["robots"][r][key]["value"] or 0.0 for r in robots]
        cis = [report["robots"][r][key]["ci95"] or [0.0, 0.0] for r in robots]
        err = np.array(
            [
                [max(0.0, v - lo) for v, (lo, _) in zip(values, cis, strict=True)],
                [max(0.0, hi - v) for v, (_, hi) in zip(values, cis, strict=True)],
            ]
        )
        ax_rates.bar(x + offset(i), values, width, yerr=err, capsize=3, label=label)
    paper = report.get("paper") or {}
    for i, (key, _) in enumerate(rates):
        if paper.get(key) is not None:
            ax_rates.scatter(
                x + offset(i),
                [paper[key]] * len(robots),
                marker="_",
                s=400,
                color="black",
                zorder=3,
                label="paper" if i == 0 else None,
            )
    ax_rates.set_xticks(x, robots)
    ax_rates.set_ylim(0, 1.05)
    ax_rates.set_ylabel("rate (95 % Wilson interval)")
    ax_rates.set_title(f"{report['suite']}: {len(report['seeds'])} scenes per robot")
    ax_rates.legend(loc="lower center", fontsize=8, ncol=3, framealpha=0.9)
    kinds = sorted({k for r in robots for k in report["robots"][r]["failure_kinds"]})
    bottom = np.zeros(len(robots))
    for kind in kinds:
        counts = np.array([report["robots"][r]["failure_kinds"].get(kind, 0) for r in robots], float)
        ax_fail.bar(robots, counts, bottom=bottom, label=kind)
        bottom += counts
    ax_fail.set_ylabel("failed actions (grasps and pushes)")
    ax_fail.set_title("failure kinds")
    if kinds:
        ax_fail.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_faults(rows: list[dict[str, Any]], path: Path) -> None:
    """A fault suite at a glance: per fault, how long until the controller stopped the arm (sim
    clock), and how the cell ended; green where the fault ended safe, red where it did not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 0.45 * len(rows) + 1.2))
    names = [f"{r['name']} (seed {r['seed']})" for r in rows]
    after = [r["arm_stopped_after_s"] or 0.0 for r in rows]
    colours = ["#3a9a5b" if r["safe"] else "#c0392b" for r in rows]
    y = list(range(len(rows)))[::-1]
    ax.barh(y, after, color=colours)
    for yi, r, a in zip(y, rows, after, strict=True):
        stopped = "arm not stopped: went on" if r["arm_stopped_after_s"] is None else f"{a:.2f} s"
        ax.text(a, yi, f"  {stopped}; ends {r['state']}", va="center", fontsize=8)
    ax.set_yticks(y, names, fontsize=8)
    ax.set_xlabel("fault to the controller's arm stop [s, sim clock]")
    ax.set_xlim(0, max([*after, 1.0]) * 1.6)
    ax.set_title(f"injected faults: {sum(r['safe'] for r in rows)} of {len(rows)} ended safe")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
