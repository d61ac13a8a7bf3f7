"""``cell monitor`` and ``cell cmd``: watch and command cells over Zenoh.

The monitor subscribes to every cell's keys (or one cell's) and to their liveliness tokens, so a
cell shows up when its session appears and is marked gone when it closes or is lost (after the
Zenoh lease). Callbacks only put samples on a queue; the main thread renders.
"""

from __future__ import annotations

import json
import queue
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import zenoh
from rich.console import Console
from rich.live import Live
from rich.table import Table

from cell.bus import with_endpoints
from core.errors import DriverError


def client_config(connect: list[str], zenoh_config: str | None = None) -> zenoh.Config:
    """A connecting session; ``zenoh_config`` (JSON5) carries credentials and TLS settings."""
    config = zenoh.Config.from_file(zenoh_config) if zenoh_config else zenoh.Config()
    with_endpoints(config, "peer", (), connect)
    # Retry often while the cell is not up yet, so a monitor started first catches its first state.
    retry = {"period_init_ms": 100, "period_max_ms": 400, "period_increase_factor": 1.5}
    config.insert_json5("connect/retry", json.dumps(retry))
    return config


def open_session(connect: list[str], zenoh_config: str | None = None) -> Any:
    try:
        return zenoh.open(client_config(connect, zenoh_config))
    except Exception as exc:
        raise DriverError("monitor", f"cannot open a Zenoh session to {connect}: {exc}") from None


@dataclass
class CellRow:
    cell: str
    state: str = "?"
    alive: bool = True
    attempts: int = 0
    objects_left: int | None = None  # object regions in the cell's last frame
    success_rate: float | None = None
    completion_rate: float | None = None
    picks_per_hour: float | None = None
    last_failure: str = ""
    updated: float = field(default_factory=time.time)


def cell_of(key: str) -> str:
    """The cell id in one of its keys (``pickcell/<cell_id>/...``)."""
    parts = key.split("/")
    return parts[1] if len(parts) > 1 else key


def apply(rows: dict[str, CellRow], key: str, body: dict[str, Any] | None, alive: bool | None = None) -> None:
    """Fold one message (or a liveliness change) into the table's rows."""
    cell = cell_of(key)
    row = rows.setdefault(cell, CellRow(cell))
    row.updated = time.time()
    if alive is not None:
        row.alive = alive
        return
    if body is None:
        return
    kind = body.get("kind")
    if kind == "state":
        row.state = body.get("state", row.state)
    elif kind == "metrics":
        row.attempts = body.get("attempts", row.attempts)
        row.success_rate = body.get("success_rate")
        row.completion_rate = body.get("completion_rate")
        row.picks_per_hour = body.get("picks_per_hour_clock")
    elif kind == "detections":
        row.objects_left = len(body.get("regions", []))
    elif kind == "attempt":
        attempt = body.get("attempt", {})
        if attempt.get("failure"):
            row.last_failure = f"#{attempt.get('index')} {attempt['failure']}"


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.0f} %"


def render(rows: dict[str, CellRow]) -> Table:
    table = Table(title="pickcell cells")
    columns = (
        "cell",
        "alive",
        "state",
        "attempts",
        "objects left",
        "success",
        "completion",
        "picks/h",
        "last failure",
    )
    for column in columns:
        table.add_column(column)
    for row in sorted(rows.values(), key=lambda r: r.cell):
        table.add_row(
            row.cell,
            "[green]alive[/]" if row.alive else "[red]gone[/]",
            row.state,
            str(row.attempts),
            "-" if row.objects_left is None else str(row.objects_left),
            _pct(row.success_rate),
            _pct(row.completion_rate),
            "-" if row.picks_per_hour is None else f"{row.picks_per_hour:.0f}",
            row.last_failure,
        )
    return table


def monitor(
    connect: list[str],
    cell: str | None,
    as_json: bool,
    duration: float | None,
    zenoh_config: str | None = None,
) -> int:
    """Run until interrupted (or ``duration`` [s]); one JSON line per message with ``as_json``."""
    inbox: queue.Queue[tuple[str, bytes | None, bool | None]] = queue.Queue()
    session = open_session(connect, zenoh_config)
    pattern = f"pickcell/{cell or '*'}"
    subs = [
        session.declare_subscriber(
            f"{pattern}/**", lambda s: inbox.put((str(s.key_expr), s.payload.to_bytes(), None))
        ),
        session.liveliness().declare_subscriber(
            f"{pattern}/alive",
            lambda s: inbox.put((str(s.key_expr), None, s.kind == zenoh.SampleKind.PUT)),
            history=True,
        ),
    ]
    rows: dict[str, CellRow] = {}
    end = None if duration is None else time.time() + duration
    try:
        with (
            Live(render(rows), refresh_per_second=4, console=Console(), transient=False)
            if not as_json
            else _Null() as live
        ):
            while end is None or time.time() < end:
                try:
                    key, payload, alive = inbox.get(timeout=0.2)
                except queue.Empty:
                    continue
                body = None
                if payload is not None:
                    try:
                        body = json.loads(payload)
                    except (UnicodeDecodeError, json.JSONDecodeError):
                        continue
                if as_json:
                    out = {"key": key, "alive": alive} if alive is not None else {"key": key, **(body or {})}
                    print(json.dumps(out), flush=True)
                else:
                    apply(rows, key, body, alive)
                    live.update(render(rows))
    except KeyboardInterrupt:
        pass
    finally:
        for sub in subs:
            sub.undeclare()
        session.close()
    return 0


class _Null:
    def __enter__(self) -> _Null:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, _: object) -> None:
        return None


def send_command(
    connect: list[str], cell: str, name: str, timeout_s: float = 5.0, zenoh_config: str | None = None
) -> dict[str, Any] | None:
    """Query ``pickcell/<cell>/cmd/<name>``; the reply, or None when no cell answered (or the
    access control dropped the query: a denied command gets no reply at all)."""
    session = open_session(connect, zenoh_config)
    try:
        key = f"pickcell/{cell}/cmd/{name}"
        querier = session.declare_querier(key)
        # A fresh session learns where the cell's queryables are a moment after it opens (through a
        # router, one hop later): a query sent before would reach no one.
        deadline = time.monotonic() + timeout_s
        while not querier.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.01)
        querier.undeclare()
        for reply in session.get(key, payload="{}", timeout=max(0.1, deadline - time.monotonic())):
            if reply.ok is not None:
                return dict(json.loads(reply.ok.payload.to_bytes()))
        return None
    finally:
        session.close()


def print_command_reply(reply: dict[str, Any] | None, cell: str, name: str) -> int:
    if reply is None:
        print(
            f"error: no cell {cell!r} answered {name} (is it running, and is --connect right?)",
            file=sys.stderr,
        )
        return 1
    print(json.dumps(reply))
    return 0 if reply.get("accepted") else 1
