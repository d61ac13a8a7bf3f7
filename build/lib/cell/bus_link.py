"""Attach a controller to its Zenoh bus: state, events, detections, rolling metrics, commands."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator
from typing import Any

import cv2

from cell.bus import CellBus, message
from cell.config import CellConfig
from cell.journal import Journal
from cell.metrics import compute_metrics
from cell.records import AttemptRecord
from drivers.base import RGBDFrame
from perception.report import detection_json
from perception.types import Detection


class BusLink:
    """Feeds one controller's life to a :class:`CellBus` and its commands back."""

    def __init__(self, bus: CellBus, journal: Journal) -> None:
        self.bus, self.journal = bus, journal
        self._metrics_task: asyncio.Task[None] | None = None
        self._last_image = -1e9

    def metrics(self) -> dict[str, Any]:
        return compute_metrics(self.journal.records).as_json()

    def connect(self, controller: Any) -> None:
        bus = self.bus
        bus.on_command = controller.command
        bus.state_of = lambda: controller.state
        bus.metrics_of = self.metrics
        controller.model.listeners.append(bus.on_state)
        controller.attempt_listeners.append(self.on_attempt)
        controller.detection_listeners.append(self.on_detection)
        self._metrics_task = asyncio.create_task(self._publish_metrics(controller))

    async def on_attempt(self, record: AttemptRecord) -> None:
        self.bus.publish("event", message("attempt", cell=self.bus.cell_id, attempt=record.as_json()))

    def on_detection(self, frame: RGBDFrame, detection: Detection) -> None:
        payload = message(
            "detections", cell=self.bus.cell_id, frame_seq=frame.seq, **detection_json(detection)
        )
        self.bus.publish("detections", payload)
        rate = self.bus.params.camera_rate_hz
        now = time.monotonic()
        if rate > 0 and now - self._last_image >= 1.0 / rate:
            self._last_image = now
            ok, jpeg = cv2.imencode(".jpg", frame.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 80])
            if ok:
                self.bus.publish_bytes("camera/rgb", jpeg.tobytes())

    async def _publish_metrics(self, controller: Any) -> None:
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
        # The final metrics, after the last attempt.
        self.bus.publish("metrics", message("metrics", cell=self.bus.cell_id, final=True, **self.metrics()))


@contextlib.asynccontextmanager
async def attached_bus(config: CellConfig, journal: Journal) -> AsyncIterator[BusLink | None]:
    """The cell's bus for the duration of a session (None when the config disables it)."""
    if not config.bus.enabled:
        yield None
        return
    bus = CellBus(config.cell_id, config.bus, config.path.parent)
    await bus.open()
    link = BusLink(bus, journal)
    try:
        yield link
    finally:
        try:
            await link.close()
            journal.write("bus_closed")
        finally:
            await bus.close()
