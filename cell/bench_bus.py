"""``cell bench bus``: state publish-to-receive latency on loopback, and the cycle with the bus on/off."""

from __future__ import annotations

import asyncio
import json
import queue
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from cell.bus import BusParams, CellBus, message
from cell.monitor import open_session


async def state_latency(samples: int, port: int) -> dict[str, float]:
    """Publish ``samples`` state messages; latency from put to the subscriber's callback [ms]."""
    endpoint = f"tcp/127.0.0.1:{port}"
    bus = CellBus("bench", BusParams(listen=(endpoint,), subscriber_wait_s=5.0))
    received: queue.Queue[float] = queue.Queue()
    opening = asyncio.create_task(bus.open())
    await asyncio.sleep(0.2)
    monitor = await asyncio.to_thread(open_session, [endpoint])

    def on_sample(sample: Any) -> None:
        sent = json.loads(sample.payload.to_bytes())["sent"]
        received.put(time.perf_counter() - sent)

    sub = monitor.declare_subscriber("pickcell/bench/state", on_sample)
    await opening
    await asyncio.sleep(0.2)
    for _ in range(samples):
        bus.publish("state", message("state", state="bench", sent=time.perf_counter()))
        await asyncio.sleep(0.002)
    deadline = time.time() + 5
    while received.qsize() < samples and time.time() < deadline:
        await asyncio.sleep(0.01)
    latencies = [1000 * received.get() for _ in range(received.qsize())]
    sub.undeclare()
    monitor.close()
    await bus.close()
    return {
        "sent": samples,
        "received": len(latencies),
        "p50_ms": round(statistics.median(latencies), 3) if latencies else float("nan"),
        "p99_ms": round(float(np.percentile(latencies, 99)), 3) if latencies else float("nan"),
    }


def cycle_with_and_without_bus(config_path: Path, scenes: int, objects: int) -> dict[str, Any]:
    """The same seeded session with the bus on and off (sim clock, so only compute can differ)."""
    import dataclasses
    import tempfile

    from cell.config import load_config
    from cell.lab.scenario import sim_stage
    from cell.run import run_session

    base = load_config(config_path)
    out = {}
    for enabled in (True, False):
        config = dataclasses.replace(base, bus=base.bus.model_copy(update={"enabled": enabled}))
        with tempfile.TemporaryDirectory() as root:
            t0 = time.perf_counter()
            m = run_session(
                config, scenes, base.seed, None, Path(root), objects=objects, stage=sim_stage
            ).metrics
            wall = time.perf_counter() - t0
        out["bus_on" if enabled else "bus_off"] = {
            "cycle_s_mean": m.cycle_s_mean,
            "picks_per_hour_clock": m.picks_per_hour_clock,
            "session_wall_s": round(wall, 2),
            "attempts": m.attempts,
        }
    return out
