"""Attach a controller to its Zenoh bus: its event stream out, commands in.

States, attempts, faults, detections (with an optional JPEG of the frame) and rolling metrics go
out as the event stream brings them; commands and status queries come in through the bus's own
task and reach the controller's command handler.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import cv2

from cell.bus import CellBus, message
from cell.config import CellConfig
from cell.events import (
    AttemptEnded,
    CellEvent,
    Detected,
    EventStream,
    FaultRaised,
    MetricsUpdated,
    StateChanged,
)
from cell.executive.controller import Controller
from cell.journal import Journal
from cell.metrics import compute_metrics
from perception.report import detection_json

log = logging.getLogger(__name__)


class BusLink:
    """Feeds one controller's events to a :class:`CellBus` and its commands back."""

    def __init__(self, bus: CellBus, events: EventStream, journal: Journal) -> None:
        self.bus, self.events, self.journal = bus, events, journal
        self._metrics_task: asyncio.Task[None] | None = None
        self._unsubscribe: Callable[[], None] | None = None
        self._last_image = -1e9
        self._latest: dict[str, Any] | None = None  # the last MetricsUpdated: no recomputing each second

    def metrics(self) -> dict[str, Any]:
        """The session's metrics so far (as of the last attempt or scene)."""
        if self._latest is None:
            self._latest = compute_metrics(self.journal.records).as_json()
        return self._latest

    def connect(self, controller: Controller) -> None:
        self.bus.on_command = controller.command
        self.bus.state_of = lambda: controller.state
        self.bus.metrics_of = self.metrics
        self._unsubscribe = self.events.subscribe(self.on_event)
        self._metrics_task = asyncio.create_task(self._publish_metrics(controller))

    def on_event(self, event: CellEvent) -> None:
        try:
            self._publish(event)
        except Exception:  # the bus must never stop the cell
            log.exception("%s: publishing %s failed", self.bus.cell_id, type(event).__name__)

    def _publish(self, event: CellEvent) -> None:
        cell = self.bus.cell_id
        match event:
            case StateChanged():
                payload = message(
                    "state", cell=cell, event=event.trigger, source=event.source, state=event.state
                )
                self.bus.publish("state", payload)
            case AttemptEnded():
                self.bus.publish("event", message("attempt", cell=cell, attempt=event.record.as_json()))
            case FaultRaised():
                self.bus.publish("event", message("fault", cell=cell, error=event.error, type=event.type))
            case MetricsUpdated():
                self._latest = event.metrics
                self.bus.publish("metrics", message("metrics", cell=cell, **event.metrics))
            case Detected():
                self._publish_detection(event)

    def _publish_detection(self, event: Detected) -> None:
        payload = message(
            "detections", cell=self.bus.cell_id, frame_seq=event.frame.seq, **detection_json(event.detection)
        )
        self.bus.publish("detections", payload)
        rate = self.bus.params.camera_rate_hz
        now = time.monotonic()
        if rate > 0 and now - self._last_image >= 1.0 / rate:
            self._last_image = now
            ok, jpeg = cv2.imencode(".jpg", event.frame.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 80])
            if ok:
                self.bus.publish_bytes("camera/rgb", jpeg.tobytes())

    async def _publish_metrics(self, controller: Controller) -> None:
        """At least once a period, whether or not an attempt ended (a monitor's heartbeat)."""
        while True:
            self.bus.publish(
                "metrics", message("metrics", cell=self.bus.cell_id, state=controller.state, **self.metrics())
            )
            await asyncio.sleep(self.bus.params.metrics_period_s)

    async def close(self) -> None:
        if self._metrics_task is not None:
            self._metrics_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._metrics_task
        if self._unsubscribe is not None:
            self._unsubscribe()
        # The final metrics, from every record (the lab's truth after the last scene included).
        final = compute_metrics(self.journal.records).as_json()
        self.bus.publish("metrics", message("metrics", cell=self.bus.cell_id, final=True, **final))


@contextlib.asynccontextmanager
async def attached_bus(
    config: CellConfig, events: EventStream, journal: Journal
) -> AsyncIterator[BusLink | None]:
    """The cell's bus for the duration of a session (None when the config disables it)."""
    if not config.bus.enabled:
        yield None
        return
    bus = CellBus(config.cell_id, config.bus, config.path.parent)
    await bus.open()
    link = BusLink(bus, events, journal)
    try:
        yield link
    finally:
        try:
            await link.close()
            journal.write("bus_closed")
        finally:
            await bus.close()
