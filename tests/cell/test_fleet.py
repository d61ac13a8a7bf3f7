"""A fleet on loopback: ``cell router`` and three sim cells as its Zenoh clients, one monitor that
sees all three, and a pause that reaches exactly the cell addressed.

Whole processes, as an integrator runs them: the router, the cells (``cell run --wait-start``,
two joined by ``--cell-id/--connect``, one by its config's ``bus.mode: client``), the monitor
(``cell monitor --json --connect ROUTER``) and the commands (``cell cmd``).
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from cell.journal import read_journal
from cell.monitor import send_command
from tests.conftest import UR5_SIM, free_port

CELL = str(Path(sys.executable).parent / "cell")
CELLS = ("fleet-a", "fleet-b", "fleet-c")
PAUSED = "fleet-b"
TCP_LISTEN = "0A"  # the LISTEN state in /proc/net/tcp


def base_config(tmp: Path, router: str) -> tuple[Path, Path]:
    """The UR5 cell with the heuristic scorer, and a copy that joins ``router`` by its config."""
    text = UR5_SIM.read_text() + "\nperception:\n  scorer: heuristic\n"
    base, member = tmp / "cell.yaml", tmp / "member.yaml"
    base.write_text(text)
    member.write_text(
        text.replace("cell_id: ur5-sim", f"cell_id: {PAUSED}")
        + f"\nbus:\n  mode: client\n  connect: [{router}]\n"
    )
    return base, member


def listening_ports(pid: int) -> list[str]:
    """The TCP sockets process ``pid`` listens on (its socket inodes in /proc/net/tcp{,6})."""
    fd_dir = Path(f"/proc/{pid}/fd")
    inodes = set()
    for fd in fd_dir.iterdir():
        with contextlib.suppress(FileNotFoundError):  # closed since the listing
            target = os.readlink(fd)
            if target.startswith("socket:["):
                inodes.add(target[len("socket:[") : -1])
    listening = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == TCP_LISTEN and fields[9] in inodes:
                listening.append(fields[1])
    return listening


class Lines:
    """A process's stdout lines, read on a thread of their own."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.proc, self.lines = proc, queue.Queue[str]()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line)

    def next(self, timeout_s: float) -> str:
        return self.lines.get(timeout=timeout_s)


@pytest.fixture
def processes() -> Iterator[list[subprocess.Popen[str]]]:
    started: list[subprocess.Popen[str]] = []
    yield started
    for proc in reversed(started):
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def cmd(name: str, cell: str, router: str) -> dict:
    done = subprocess.run(
        [CELL, "cmd", name, "--cell", cell, "--connect", router, "--timeout", "10"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    return dict(json.loads(done.stdout))


def pause_while_running(cell: str, router: str, timeout_s: float = 30.0) -> dict:
    """Pause ``cell`` as soon as it runs (a pause is refused in ``ready``, and a short scene may
    end before a slower command could reach it)."""
    deadline = time.monotonic() + timeout_s
    while True:
        reply = send_command([router], cell, "pause", 10.0)
        assert reply is not None
        if reply["accepted"] or time.monotonic() > deadline or "ready" not in reply["reason"]:
            return reply
        time.sleep(0.02)


def test_a_router_three_cells_one_monitor_and_a_pause_for_one(
    tmp_path: Path, processes: list[subprocess.Popen[str]]
) -> None:
    router = f"tcp/127.0.0.1:{free_port()}"

    def start(*args: str) -> subprocess.Popen[str]:
        proc = subprocess.Popen(
            [CELL, *args], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        processes.append(proc)
        return proc

    routed = Lines(start("router", "--listen", router))
    assert "router on" in routed.next(30.0)
    monitor = Lines(start("monitor", "--json", "--connect", router))
    base, member = base_config(tmp_path, router)
    common = ("--objects", "3", "--wait-start")
    cells = {
        "fleet-a": start(
            "run", str(base), "--cell-id", "fleet-a", "--connect", router, *common, "--seed", "1"
        ),
        PAUSED: start("run", str(member), *common, "--seed", "2"),
        "fleet-c": start(
            "run", str(base), "--cell-id", "fleet-c", "--connect", router, *common, "--seed", "3"
        ),
    }

    seen: dict[str, list[dict]] = {cell: [] for cell in CELLS}

    def watch_until(done: object, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not done() and time.monotonic() < deadline:  # type: ignore[operator]
            try:
                body = json.loads(monitor.next(1.0))
            except queue.Empty:
                continue
            cell = body["key"].split("/")[1]
            if cell in seen:
                seen[cell].append(body)

    def ready(cell: str) -> bool:
        return any(m.get("kind") == "state" and m.get("state") == "ready" for m in seen[cell])

    watch_until(lambda: all(ready(c) for c in CELLS), 180.0)
    assert all(ready(c) for c in CELLS), {c: len(m) for c, m in seen.items()}
    assert all(any(m.get("alive") is True for m in seen[c]) for c in CELLS)  # liveliness, per cell
    joined = set()
    while joined != set(CELLS):  # the router announces each cell it routes for
        line = routed.next(30.0)
        if line.startswith("joined: "):
            joined.add(line.split()[1])
    for cell, proc in cells.items():  # a client listens on nothing: no port to collide on
        assert listening_ports(proc.pid) == [], cell

    duplicate = subprocess.run(
        [CELL, "run", str(base), "--cell-id", "fleet-a", "--connect", router, "--objects", "1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert duplicate.returncode == 2 and "already holds pickcell/fleet-a" in duplicate.stderr

    assert cmd("start", PAUSED, router)["accepted"]
    assert pause_while_running(PAUSED, router)["accepted"]
    for cell in ("fleet-a", "fleet-c"):
        assert cmd("start", cell, router)["accepted"]
    for cell in ("fleet-a", "fleet-c"):
        assert cells[cell].wait(timeout=300) == 0, cell
    assert cells[PAUSED].poll() is None  # still paused while the others finished
    watch_until(lambda: False, 2.0)
    states = [m["state"] for m in seen[PAUSED] if m.get("kind") == "state"]
    assert states[-1] == "paused"
    assert cmd("resume", PAUSED, router)["accepted"]
    assert cells[PAUSED].wait(timeout=300) == 0

    sessions: dict[str, list[list[dict]]] = {}
    for folder in sorted((tmp_path / "runs").iterdir()):
        records = read_journal(folder / "journal.jsonl")
        sessions.setdefault(records[0]["cell_id"], []).append(records)
    assert sorted(sessions) == sorted(CELLS)
    refused = [s for s in sessions["fleet-a"] if s[-1]["how"] == "fault"]  # the duplicate, journaled
    assert len(refused) == 1 and "already holds" in refused[0][1]["error"]
    for cell in CELLS:
        (records,) = [s for s in sessions[cell] if s[-1]["how"] != "fault"]
        paused = [r for r in records if r["kind"] == "state" and r["state"] == "paused"]
        assert bool(paused) == (cell == PAUSED), cell
        assert records[-1]["how"] in ("cleared", "gave_up")
