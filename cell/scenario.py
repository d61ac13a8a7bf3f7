"""Sessions over generated sim scenes: spawn, clear with the real controller, score after.

This is the one controller module that talks to the simulator beyond the driver interfaces
(DESIGN.md section 2): it fills the pick bin for each scene and, once the controller is done with
it, journals the ground truth (objects present and removed) for the declutter rate. The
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


def journal_truth(world: Any, journal: Journal, scene: int) -> None:
    """After the scene: where the objects really are (scene_truth), for the declutter rate."""
    truth = world.ground_truth()
    objects = truth.objects()
    journal.write(
        "scene_truth",
        scene=scene,
        objects_present=len(objects),
        objects_removed=sum(1 for o in objects if o.location != "pick_bin"),
        placed=truth.count("place_bin"),
        dropped=truth.count("dropped"),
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
            if sim is not None:
                sim.rebuild()  # the empty cell, for the background
            await controller.calibrate()
            for scene in range(scenes):
                if sim is not None:
                    spawn_scene(sim, drivers.camera, seed + scene, journal, scene)
                if view is not None:
                    view.scene_start(scene)
                cleared = await controller.run_scene(scene)
                if sim is not None:
                    journal_truth(sim, journal, scene)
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
