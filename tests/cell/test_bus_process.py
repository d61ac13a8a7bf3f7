"""Whole processes on the bus: a sim session seen by a monitor, and a killed cell seen to go."""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import time
from pathlib import Path

import zenoh

from cell.cli import main
from cell.journal import read_journal
from cell.monitor import open_session
from tests.conftest import REPO

CELL_SCRIPT = """
import asyncio, sys
from cell.bus import BusParams, CellBus
async def main():
    bus = CellBus("killable", BusParams(listen=(sys.argv[1],), lease_ms=1000, subscriber_wait_s=0))
    await bus.open()
    print("open", flush=True)
    await asyncio.sleep(3600)
asyncio.run(main())
"""


def with_bus(tmp_path: Path, port: int) -> Path:
    text = (REPO / "configs" / "ur5_sim.yaml").read_text()
    text += f"\nbus:\n  listen: [tcp/127.0.0.1:{port}]\n  subscriber_wait_s: 5.0\n"
    path = tmp_path / "ur5_bus.yaml"
    path.write_text(text)
    return path


def test_a_monitor_subscribed_first_sees_every_state_of_a_sim_session(tmp_path: Path) -> None:
    port = 17831
    monitor = open_session([f"tcp/127.0.0.1:{port}"])
    inbox: queue.Queue[dict] = queue.Queue()
    sub = monitor.declare_subscriber(
        "pickcell/ur5-sim/**", lambda s: inbox.put(json.loads(s.payload.to_bytes()))
    )
    os.chdir(tmp_path)
    try:
        assert main(["run", str(with_bus(tmp_path, port)), "--objects", "2", "--seed", "3"]) == 0
        time.sleep(0.5)
    finally:
        sub.undeclare()
        monitor.close()
    messages = [inbox.get() for _ in range(inbox.qsize())]
    (folder,) = list((tmp_path / "runs").iterdir())
    journaled = [r["state"] for r in read_journal(folder / "journal.jsonl") if r["kind"] == "state"]
    assert [m["state"] for m in messages if m["kind"] == "state"] == journaled
    final = [m for m in messages if m["kind"] == "metrics" and m.get("final")]
    assert final and final[-1]["attempts"] >= 2


def test_a_killed_cell_goes_within_its_lease_and_comes_back_when_restarted(tmp_path: Path) -> None:
    endpoint = "tcp/127.0.0.1:17832"
    env = {**os.environ, "PYTHONPATH": str(REPO)}

    def start() -> subprocess.Popen[str]:
        proc = subprocess.Popen(
            [sys.executable, "-c", CELL_SCRIPT, endpoint], env=env, stdout=subprocess.PIPE, text=True
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "open"
        return proc

    events: queue.Queue[tuple[bool, float]] = queue.Queue()
    proc = start()
    monitor = open_session([endpoint])
    sub = monitor.liveliness().declare_subscriber(
        "pickcell/*/alive",
        lambda s: events.put((s.kind == zenoh.SampleKind.PUT, time.monotonic())),
        history=True,
    )
    try:
        alive, _ = events.get(timeout=5)
        assert alive
        killed_at = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=5)
        alive, at = events.get(timeout=10)
        assert not alive
        assert at - killed_at < 1.0 + 2.0  # the 1 s lease, plus detection slack
        proc = start()
        alive, _ = events.get(timeout=10)
        assert alive
    finally:
        proc.kill()
        sub.undeclare()
        monitor.close()
