"""Sessions over generated sim scenes: spawn, clear with the real controller, score after.

With :mod:`cell.scenario_runner`, this is where the controller's package talks to the simulator
beyond the driver interfaces (DESIGN.md section 2): it fills the pick bin for each scene and
journals ground truth beside the controller's records (objects that left the bin in each
attempt, robot contacts with the cell, final locations) for scoring after the fact. The
controller itself never sees any of it. On a real cell (no sim world) it clears what is there.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cell.bus_link import attached_bus
from cell.config import CellConfig
from cell.controller import Controller
from cell.hardware import CellDrivers, build_drivers, connected
from cell.journal import Journal
from cell.metrics import SessionMetrics
from cell.records import AttemptRecord
from cell.session import new_session, report


def _sim_world(drivers: CellDrivers) -> Any:
    from drivers.sim import SimWorld

    return drivers.world if isinstance(drivers.world, SimWorld) else None


def spawn_scene(world: Any, camera: Any, seed: int, journal: Journal, scene: int) -> None:
    """Fill the pick bin for this scene (the controller is not told what is in it)."""
    from drivers.sim import generate_scene

    record = generate_scene(world, seed)
    if hasattr(camera, "reseed"):
        camera.reseed(seed)
    journal.write(
        "scene_spawned", scene=scene, seed=seed, scene_kind=record.kind, objects=len(record.objects)
    )


class TruthRecorder:
    """Journals ground truth beside the controller's own records, for scoring after the fact.

    Per attempt (``attempt_truth``): which objects left the pick bin during it and which static
    parts (table, bins, camera mount) the robot touched. Per scene (``scene_truth``): every
    object's final location. The controller never reads any of it.
    """

    def __init__(self, world: Any, journal: Journal) -> None:
        self.world = world
        self.journal = journal
        self.scene = -1
        self._in_pick_bin: set[str] = set()

    def _locations(self) -> dict[str, str]:
        return {o.name: o.location for o in self.world.ground_truth().objects()}

    def scene_started(self, scene: int) -> None:
        self.scene = scene
        self._in_pick_bin = {n for n, loc in self._locations().items() if loc == "pick_bin"}
        self.world.watch_robot_contacts()

    async def on_attempt(self, record: AttemptRecord) -> None:
        now_in = {n for n, loc in self._locations().items() if loc == "pick_bin"}
        left = sorted(self._in_pick_bin - now_in)
        self._in_pick_bin = now_in
        self.journal.write(
            "attempt_truth",
            scene=self.scene,
            index=record.index,
            left_pick_bin=left,
            contacts=self.world.take_robot_contacts(),
        )

    def scene_ended(self) -> None:
        locations = self._locations()
        truth = self.world.ground_truth()
        self.journal.write(
            "scene_truth",
            scene=self.scene,
            objects_present=len(locations),
            objects_removed=sum(1 for loc in locations.values() if loc != "pick_bin"),
            placed=truth.count("place_bin"),
            dropped=truth.count("dropped"),
            locations=locations,
            trailing_contacts=self.world.take_robot_contacts(),
        )


def run_session(
    config: CellConfig,
    scenes: int,
    seed: int,
    view_factory: Callable[[str, Path], Any] | None,
    root: Path = Path("runs"),
    objects: int | None = None,
    wait_for_start: bool = False,
) -> SessionMetrics:
    """Calibrate once, then clear ``scenes`` scenes; returns the metrics recomputed from the journal."""
    config = config.with_world(objects=objects)
    drivers = build_drivers(config)
    folder, journal = new_session(config, root)
    view = view_factory(config.cell_id, folder) if view_factory is not None else None

    async def run() -> None:
        async with connected(drivers), attached_bus(config, journal) as bus:
            controller = Controller(
                config.cell_id,
                drivers,
                config.layout,
                config.perception,
                config.motion,
                config.controller,
                journal,
            )
            controller.image_dir = folder / "detections"
            if wait_for_start:
                controller.start_gate = asyncio.Event()
            if bus is not None:
                bus.connect(controller)
            if view is not None:
                controller.attempt_listeners.append(view.on_attempt)
            sim = _sim_world(drivers)
            truth = TruthRecorder(sim, journal) if sim is not None else None
            if truth is not None:
                controller.attempt_listeners.append(truth.on_attempt)
                sim.rebuild()  # the empty cell, for the background
            await controller.calibrate()
            for scene in range(scenes):
                if truth is not None:
                    spawn_scene(sim, drivers.camera, seed + scene, journal, scene)
                    truth.scene_started(scene)
                if view is not None:
                    view.scene_start(scene)
                cleared = await controller.run_scene(scene)
                if truth is not None:
                    truth.scene_ended()
                if view is not None:
                    view.scene_end(scene, cleared)

    try:
        asyncio.run(run())
    finally:
        journal.close()
    metrics = report(folder)
    if view is not None:
        view.final(metrics)
    return metrics
