"""The Zenoh bus on loopback, real sessions: states in order, commands, liveliness."""

from __future__ import annotations

import asyncio
import itertools
import json
import queue
import time
from pathlib import Path

import zenoh

from cell.bus import BusParams, CellBus
from cell.bus_link import BusLink
from cell.events import AttemptEnded
from cell.monitor import open_session, send_command
from tests.cell.fakes import THREE_BOXES, FakeCell, make_cell

PORTS = itertools.count(17600)


def connect(cell: FakeCell, bus: CellBus) -> BusLink:
    link = BusLink(bus, cell.events, cell.journal)
    link.connect(cell.controller)
    return link


def bus_for(tmp_path: Path, **params: object) -> tuple[CellBus, str]:
    port = next(PORTS)
    endpoint = f"tcp/127.0.0.1:{port}"
    return CellBus("bus-test", BusParams(listen=(endpoint,), **params), tmp_path), endpoint  # type: ignore[arg-type]


def test_a_monitor_gets_every_state_in_order_and_the_final_metrics(tmp_path: Path) -> None:
    bus, endpoint = bus_for(tmp_path, subscriber_wait_s=5.0)
    cell = make_cell(tmp_path)
    inbox: queue.Queue[dict] = queue.Queue()

    async def run() -> None:
        opening = asyncio.create_task(bus.open())  # waits for the monitor to subscribe
        await asyncio.sleep(0.2)
        monitor = await asyncio.to_thread(open_session, [endpoint])
        sub = monitor.declare_subscriber(
            "pickcell/bus-test/**", lambda s: inbox.put(json.loads(s.payload.to_bytes()))
        )
        await opening
        link = connect(cell, bus)
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        await cell.controller.run_scene(0)
        await link.close()
        await asyncio.sleep(0.5)
        sub.undeclare()
        monitor.close()
        await bus.close()

    asyncio.run(run())
    messages = []
    while not inbox.empty():
        messages.append(inbox.get())
    received = [m["state"] for m in messages if m["kind"] == "state"]
    assert received == cell.states()
    assert all(m["schema"] == 1 and "wall_time" in m for m in messages)
    final = [m for m in messages if m["kind"] == "metrics" and m.get("final")]
    assert final and final[-1]["attempts"] == 3 and final[-1]["successes"] == 3
    assert sum(1 for m in messages if m["kind"] == "attempt") == 3
    assert any(m["kind"] == "detections" and m["grasps"] for m in messages)


def test_commands_take_effect_and_invalid_ones_change_nothing(tmp_path: Path) -> None:
    bus, endpoint = bus_for(tmp_path)
    cell = make_cell(tmp_path)
    replies: dict[str, dict | None] = {}

    async def run() -> None:
        await bus.open()
        link = connect(cell, bus)
        await cell.start()
        await cell.controller.calibrate()
        replies["resume_in_ready"] = await asyncio.to_thread(send_command, [endpoint], "bus-test", "resume")
        replies["status_state"] = {"state": cell.controller.state}
        cell.bin.boxes = list(THREE_BOXES)
        first = asyncio.Event()
        moving_after_resume = asyncio.Event()
        resumed = False
        cell.on(AttemptEnded, lambda e: first.set() if e.record.index == 1 else None)

        async def slow_motion(n: int) -> None:
            if resumed:  # the estop arrives while the arm is busy
                moving_after_resume.set()
                await asyncio.sleep(0.5)
            else:  # slow enough that the pause arrives before the scene's last attempt ends
                await asyncio.sleep(0.1)

        async def paused() -> None:
            while cell.controller.state != "paused":
                await asyncio.sleep(0.01)

        async def operator() -> None:  # an outside client: pause, resume, then estop
            nonlocal resumed
            await first.wait()
            replies["pause"] = await asyncio.to_thread(send_command, [endpoint], "bus-test", "pause")
            await asyncio.wait_for(paused(), 30.0)
            resumed = True
            replies["resume"] = await asyncio.to_thread(send_command, [endpoint], "bus-test", "resume")
            await moving_after_resume.wait()
            replies["estop"] = await asyncio.to_thread(send_command, [endpoint], "bus-test", "estop")

        cell.arm.before_execute = slow_motion
        client = asyncio.create_task(operator())
        await cell.controller.run_scene(0)
        await client
        await link.close()
        await bus.close()

    asyncio.run(run())
    assert replies["resume_in_ready"] == {
        "schema": 1,
        "accepted": False,
        "reason": "resume is not valid in state ready",
        "state": "ready",
    }
    assert replies["status_state"] == {"state": "ready"}
    assert replies["pause"] is not None and replies["pause"]["accepted"]
    assert replies["resume"] is not None and replies["resume"]["accepted"]
    assert replies["estop"] is not None and replies["estop"]["accepted"]
    assert replies["estop"]["state"] == "stopped"
    states = cell.states()
    assert "paused" in states and states[-1] == "stopped"
    assert cell.controller.state == "stopped"


def test_liveliness_shows_the_cell_appear_and_go(tmp_path: Path) -> None:
    bus, endpoint = bus_for(tmp_path)
    seen: queue.Queue[tuple[str, bool]] = queue.Queue()

    async def run() -> None:
        await bus.open()
        monitor = await asyncio.to_thread(open_session, [endpoint])
        sub = monitor.liveliness().declare_subscriber(
            "pickcell/*/alive",
            lambda s: seen.put((str(s.key_expr), s.kind == zenoh.SampleKind.PUT)),
            history=True,
        )
        await asyncio.sleep(0.5)
        await bus.close()
        deadline = time.time() + 5
        while time.time() < deadline and seen.qsize() < 2:
            await asyncio.sleep(0.05)
        sub.undeclare()
        monitor.close()

    asyncio.run(run())
    events = [seen.get() for _ in range(seen.qsize())]
    assert events[:2] == [("pickcell/bus-test/alive", True), ("pickcell/bus-test/alive", False)]


def test_the_controller_keeps_running_when_its_monitor_vanishes(tmp_path: Path) -> None:
    bus, endpoint = bus_for(tmp_path)
    cell = make_cell(tmp_path)

    async def run() -> str:
        await bus.open()
        monitor = await asyncio.to_thread(open_session, [endpoint])
        monitor.declare_subscriber("pickcell/**", lambda s: None)
        link = connect(cell, bus)
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        cell.on(AttemptEnded, lambda e: monitor.close() if e.record.index == 1 else None)
        ending = await cell.controller.run_scene(0)
        await link.close()
        await bus.close()
        return ending

    assert asyncio.run(run()) == "cleared"


def test_camera_images_are_published_as_jpeg_when_asked(tmp_path: Path) -> None:
    bus, endpoint = bus_for(tmp_path, subscriber_wait_s=5.0, camera_rate_hz=30.0)
    cell = make_cell(tmp_path)
    images: queue.Queue[bytes] = queue.Queue()

    async def run() -> None:
        opening = asyncio.create_task(bus.open())
        await asyncio.sleep(0.2)
        monitor = await asyncio.to_thread(open_session, [endpoint])
        sub = monitor.declare_subscriber(
            "pickcell/bus-test/camera/rgb", lambda s: images.put(s.payload.to_bytes())
        )
        await opening
        link = connect(cell, bus)
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES[:1])
        await cell.controller.run_scene(0)
        await asyncio.sleep(0.3)
        await link.close()
        sub.undeclare()
        monitor.close()
        await bus.close()

    asyncio.run(run())
    assert not images.empty()
    assert images.get()[:2] == b"\xff\xd8"  # a JPEG
