"""What ``cell run`` shows a person: a line per attempt and a final table of the metrics."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.table import Table

from cell.events import AttemptEnded, CellEvent, SceneEnded, SceneStarted
from cell.metrics import SessionMetrics

console = Console(highlight=False)


class RunView:
    """Subscriber to the controller's events (``on_event``)."""

    def __init__(self, cell_id: str, folder: Path) -> None:
        self.cell_id, self.folder = cell_id, folder
        console.print(f"[bold]{cell_id}[/]: session in {folder}")

    def on_event(self, event: CellEvent) -> None:
        match event:
            case SceneStarted():
                console.print(f"scene {event.scene}")
            case AttemptEnded():
                r = event.record
                mark = "[green]ok[/]" if r.success else f"[red]{r.failure.value if r.failure else '?'}[/]"
                source = r.grasp["rect"]["source"] if r.grasp else "-"
                console.print(
                    f"  attempt {r.index:>2} {mark:<28} grasp {source:<12} "
                    f"perception {r.perception_ms:5.1f} ms  motion {r.motion_s:5.2f} s  "
                    f"wait {r.wait_s:5.3f} s  {r.detail}"
                )
            case SceneEnded():
                verdict = "[green]cleared[/]" if event.cleared else f"[red]not cleared[/] ({event.how})"
                console.print(f"scene {event.scene}: {verdict}")

    def final(self, metrics: SessionMetrics) -> None:
        print_metrics(self.folder.name, metrics)


def _fmt(value: float | None, unit: str = "", pct: bool = False) -> str:
    if value is None:
        return "-"
    return f"{100 * value:.1f} %" if pct else f"{value:.3g}{unit}"


def print_metrics(title: str, m: SessionMetrics) -> None:
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        ("attempts / successes", f"{m.attempts} / {m.successes}"),
        ("grasp success-rate", _fmt(m.success_rate, pct=True)),
        ("action efficiency", _fmt(m.action_efficiency, pct=True)),
        ("pushes (moved)", f"{m.pushes} ({_fmt(m.push_effectiveness, pct=True)})"),
        ("scenes cleared", f"{m.scenes_cleared} / {m.scenes}"),
        ("completion-rate", _fmt(m.completion_rate, pct=True)),
        ("declutter rate (sim truth)", _fmt(m.declutter_rate, pct=True)),
        ("picks per hour (clock / wall)", f"{_fmt(m.picks_per_hour_clock)} / {_fmt(m.picks_per_hour_wall)}"),
        ("cycle time mean / p95", f"{_fmt(m.cycle_s_mean, ' s')} / {_fmt(m.cycle_s_p95, ' s')}"),
        (
            "perception mean / p95",
            f"{_fmt(m.perception_ms_mean, ' ms')} / {_fmt(m.perception_ms_p95, ' ms')}",
        ),
        ("arm wait mean / total", f"{_fmt(m.arm_wait_s_mean, ' s')} / {m.arm_wait_s_total:.3f} s"),
        ("failures", ", ".join(f"{k} {v}" for k, v in sorted(m.failures.items())) or "none"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    console.print(table)
