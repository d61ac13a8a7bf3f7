"""One session of a cell: drivers up, bus attached, calibrate, clear scenes, report.

Everything the session shows or keeps comes from the controller's event stream: the journal
(subscribed first, so an event is durable before anyone else sees it), the detection images, the
bus, a progress view, the rolling metrics. Where someone other than the controller fills the bin
(the simulator, :mod:`cell.lab.scenario`), a *scene stage* does it between scenes; on a real cell
there is none and the controller clears what is there.

Stop paths stand apart from the scenes: the bus answers commands in its own tasks, and SIGINT /
SIGTERM stop the arm through the controller (as an e-stop does), journal ``interrupted`` and end
the session. Whatever ends a session — the bin, the stop rule, a command, a signal, a fault, a
bug — its journal gets a ``session_end`` record and the folder a ``summary.json``.
"""

from __future__ import annotations

import asyncio
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from cell import recorder_pool
from cell.bus_link import BusLink, attached_bus
from cell.config import CellConfig
from cell.detection_images import DetectionImages
from cell.events import CellEvent, Ending, EventStream, FaultRaised, SessionEnded
from cell.executive.controller import STOP_TIMEOUT_S, Controller
from cell.hardware import CellDrivers, build_drivers, connected
from cell.journal import Journal, journal_subscriber
from cell.metrics import MetricsFeed, SessionMetrics
from cell.recording import RecordingCost, SessionRecorder, check_recordable, recording_spec, require_rerun
from cell.session import DETECTIONS, SessionReport, new_session, report
from cell.signals import SignalLatch


class SceneStage(Protocol):
    """Fills the pick bin for each scene and watches it (the simulator's side of a session).

    ``drivers`` are the ones the controller drives: the sim's, or wrappers that inject faults.
    """

    drivers: CellDrivers

    def prepare(self, bus: BusLink | None) -> None:
        """The empty cell, before calibration takes the background."""

    def begin(self, scene: int, seed: int) -> None:
        """Fill the bin for ``scene`` (the controller is not told what is in it)."""

    def end(self, scene: int) -> None:
        """The scene is over: record what is where."""

    def finish(self) -> None:
        """The session is over (however it ended)."""


StageFactory = Callable[[CellConfig, CellDrivers, Journal, EventStream], SceneStage | None]


class SessionView(Protocol):
    """What ``cell run`` shows a person: events as they come, the metrics at the end."""

    def on_event(self, event: CellEvent) -> None: ...

    def final(self, metrics: SessionMetrics) -> None: ...


EXIT_CODES = {Ending.CLEARED: 0, Ending.GAVE_UP: 0, Ending.STOPPED: 0, Ending.ESTOPPED: 3, Ending.FAULT: 1}


@dataclass(frozen=True)
class SessionResult:
    """How a session went: its folder, its report (from the journal), how it ended."""

    folder: Path
    report: SessionReport
    how: Ending
    signal: str | None = None
    recording_cost: RecordingCost | None = None  # --record: what the recording cost

    @property
    def metrics(self) -> SessionMetrics:
        return self.report.metrics

    @property
    def exit_code(self) -> int:
        """0 when it ran to its end or was stopped, 1 fault, 3 e-stop, 128 + N for signal N."""
        if self.how is Ending.INTERRUPTED and self.signal is not None:
            return 128 + int(signal.Signals[self.signal])
        return EXIT_CODES.get(self.how, 1)


@dataclass
class _Run:
    """One session's asyncio side: the controller's life between driver setup and shutdown."""

    config: CellConfig
    drivers: CellDrivers
    journal: Journal
    events: EventStream
    scenes: int
    seed: int
    wait_for_start: bool
    stage: StageFactory | None
    signals: SignalLatch
    controller: Controller | None = None
    how: Ending | None = None  # set when the scenes are over (None: they never ran to an end)
    ran: int = 0
    _tasks: set[asyncio.Future[Any]] = field(default_factory=set)

    async def main(self) -> None:
        with self.signals.in_loop(self._on_signal):
            stage = self.stage(self.config, self.drivers, self.journal, self.events) if self.stage else None
            drivers = stage.drivers if stage is not None else self.drivers
            async with connected(drivers), attached_bus(self.config, self.events, self.journal) as bus:
                controller = self.controller = self._controller(drivers)
                if bus is not None:
                    bus.connect(controller)
                self.events.subscribe(MetricsFeed(self.journal.records, self.events).on_event)
                if self.signals.first is not None:  # arrived before the controller: nothing moved yet
                    await controller.interrupt(self.signals.first)
                try:
                    await self._scenes(controller, stage, bus)
                finally:
                    if stage is not None:
                        stage.finish()

    async def _scenes(self, controller: Controller, stage: SceneStage | None, bus: BusLink | None) -> None:
        if stage is not None:
            stage.prepare(bus)
        await controller.calibrate()
        endings: list[Ending] = []
        for scene in range(self.scenes):
            if not controller.takes_scenes:
                break
            if stage is not None:
                stage.begin(scene, self.seed + scene)
            try:
                endings.append(await controller.run_scene(scene))
            finally:  # a faulted scene is scored as it stands
                self.ran += 1
                if stage is not None:
                    stage.end(scene)
        self.how = session_ending(controller, endings)

    def _controller(self, drivers: CellDrivers) -> Controller:
        c = self.config
        controller = Controller(
            c.cell_id, drivers, c.layout, c.perception, c.motion, c.controller, self.events
        )
        if self.wait_for_start:
            controller.start_gate = asyncio.Event()
        return controller

    def _on_signal(self, sig: signal.Signals) -> None:
        """The first signal stops the cell as an e-stop would; a later one sends the arm's stop
        again. Before the controller exists only the latch's record is kept (see ``main``)."""
        if self.controller is None:
            return
        controller = self.controller
        first = self.signals.count == 1
        stop = controller.interrupt(sig.name) if first else controller.rig.stop_arm(STOP_TIMEOUT_S)
        task = asyncio.ensure_future(stop)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)


def session_ending(controller: Controller, endings: list[Ending]) -> Ending:
    """A halt or a stop says how the session ended; else cleared if every scene was."""
    if controller.halt is not None:
        return controller.halt
    halted = [e for e in endings if e in (Ending.STOPPED, Ending.FAULT)]
    if halted:
        return halted[-1]
    if not controller.takes_scenes:
        return Ending.STOPPED
    return Ending.CLEARED if endings and all(e is Ending.CLEARED for e in endings) else Ending.GAVE_UP


def run_session(
    config: CellConfig,
    scenes: int,
    seed: int,
    view_factory: Callable[[str, Path], SessionView] | None = None,
    root: Path = Path("runs"),
    objects: int | None = None,
    wait_for_start: bool = False,
    stage: StageFactory | None = None,
    record: bool = False,
) -> SessionResult:
    """Calibrate once, then clear ``scenes`` scenes (seeds ``seed``, ``seed + 1``, ... for a
    stage that makes scenes); returns how it ended and the report recomputed from the journal.
    With ``record`` the session's events also go to ``session.rrd`` (:mod:`cell.recording`).

    Raises:
        CellFault: A driver failed (journaled; the summary is written first).
        CellError: The drivers could not be built, or ``record`` without Rerun installed (both
            before any session folder exists), or the drivers could not be set up.
    """
    if record:
        require_rerun()
        recorder_pool.prewarm()  # its imports overlap the drivers' start-up; kept between sessions
    config = config.with_world(objects=objects)
    drivers = build_drivers(config)
    if record:
        check_recordable(drivers)  # before the session's folder exists
    with SignalLatch() as signals:
        folder, journal = new_session(config, root)
        events = EventStream()
        events.subscribe(journal_subscriber(journal))
        events.subscribe(DetectionImages(folder / DETECTIONS).on_event)
        view = view_factory(config.cell_id, folder) if view_factory is not None else None
        if view is not None:
            events.subscribe(view.on_event)
        run = _Run(config, drivers, journal, events, scenes, seed, wait_for_start, stage, signals)
        # Last before the session's try: whatever raises before it leaves no recorder to close.
        recorder = SessionRecorder(recording_spec(folder, config, drivers)) if record else None
        if recorder is not None:
            events.subscribe(recorder.on_event)
        how = Ending.FAULT
        try:
            if signals.first is None:  # a signal before anything ran: nothing to run
                asyncio.run(run.main())
            how = run.how or Ending.INTERRUPTED
        except (KeyboardInterrupt, asyncio.CancelledError):  # a signal where asyncio's defaults held
            how = Ending.INTERRUPTED
        except BaseException as exc:  # a fault, a driver that would not connect, a bug
            if not any(r.get("kind") == "fault" for r in journal.records):
                events.emit(FaultRaised(str(exc) or type(exc).__name__, type(exc).__name__, 0.0))
            raise
        finally:
            t = run.controller.rig.now() if run.controller is not None else 0.0
            cost = None
            try:
                events.emit(SessionEnded(how, run.ran, t))
                journal.close()
            finally:
                if recorder is not None:
                    cost = recorder.close()
            result = SessionResult(folder, report(folder), how, signals.first, cost)
            if view is not None:
                view.final(result.metrics)
    return result
