"""One session of a cell: drivers up, bus attached, calibrate, clear scenes, report.

Everything the session shows or keeps comes from the controller's event stream: the journal
(subscribed first, so an event is durable before anyone else sees it), the detection images, the
bus, a progress view, the rolling metrics. Where someone other than the controller fills the bin
(the simulator, :mod:`cell.lab.scenario`), a *scene stage* does it between scenes; on a real cell
there is none and the controller clears what is there.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

from cell.bus_link import attached_bus
from cell.config import CellConfig
from cell.detection_images import DetectionImages
from cell.events import CellEvent, Ending, EventStream, SessionEnded
from cell.executive.controller import Controller
from cell.hardware import CellDrivers, build_drivers, connected
from cell.journal import Journal, journal_subscriber
from cell.metrics import MetricsFeed, SessionMetrics
from cell.session import new_session, report


class SceneStage(Protocol):
    """Fills the pick bin for each scene and watches it (the simulator's side of a session)."""

    def prepare(self) -> None:
        """The empty cell, before calibration takes the background."""

    def begin(self, scene: int, seed: int) -> None:
        """Fill the bin for ``scene`` (the controller is not told what is in it)."""

    def end(self, scene: int) -> None:
        """The scene is over: record what is where."""


StageFactory = Callable[[CellDrivers, Journal, EventStream], SceneStage | None]


class SessionView(Protocol):
    """What ``cell run`` shows a person: events as they come, the metrics at the end."""

    def on_event(self, event: CellEvent) -> None: ...

    def final(self, metrics: SessionMetrics) -> None: ...


ENDS_SESSION = (Ending.STOPPED, Ending.ESTOPPED)


def run_session(
    config: CellConfig,
    scenes: int,
    seed: int,
    view_factory: Callable[[str, Path], SessionView] | None = None,
    root: Path = Path("runs"),
    objects: int | None = None,
    wait_for_start: bool = False,
    stage: StageFactory | None = None,
) -> SessionMetrics:
    """Calibrate once, then clear ``scenes`` scenes (seeds ``seed``, ``seed + 1``, ... for a
    stage that makes scenes); returns the metrics recomputed from the journal."""
    config = config.with_world(objects=objects)
    drivers = build_drivers(config)
    folder, journal = new_session(config, root)
    events = EventStream()
    events.subscribe(journal_subscriber(journal))
    events.subscribe(DetectionImages(folder / "detections").on_event)
    view = view_factory(config.cell_id, folder) if view_factory is not None else None
    if view is not None:
        events.subscribe(view.on_event)

    async def run() -> None:
        async with connected(drivers), attached_bus(config, events, journal) as bus:
            controller = Controller(
                config.cell_id,
                drivers,
                config.layout,
                config.perception,
                config.motion,
                config.controller,
                events,
            )
            if wait_for_start:
                controller.start_gate = asyncio.Event()
            if bus is not None:
                bus.connect(controller)
            scene_stage = stage(drivers, journal, events) if stage is not None else None
            events.subscribe(MetricsFeed(journal.records, events).on_event)
            if scene_stage is not None:
                scene_stage.prepare()
            await controller.calibrate()
            ran, how = 0, Ending.CLEARED
            for scene in range(scenes):
                if scene_stage is not None:
                    scene_stage.begin(scene, seed + scene)
                how = await controller.run_scene(scene)
                ran += 1
                if scene_stage is not None:
                    scene_stage.end(scene)
                if how in ENDS_SESSION:
                    break
            events.emit(SessionEnded(how, ran, controller.rig.now()))

    try:
        asyncio.run(run())
    finally:
        journal.close()
    metrics = report(folder)
    if view is not None:
        view.final(metrics)
    return metrics
