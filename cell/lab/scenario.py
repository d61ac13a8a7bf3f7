"""Sessions over generated sim scenes: spawn, clear with the real controller, score after.

With :mod:`cell.lab.scenario_runner`, this is where a session talks to the simulator beyond the
driver interfaces (DESIGN.md section 2): :class:`SimStage` fills the pick bin for each scene and
journals ground truth beside the controller's records (objects that left the bin in each attempt,
robot contacts with the cell, final locations) for scoring after the fact. The controller never
sees any of it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from cell.bus_link import BusLink
from cell.config import CellConfig
from cell.events import AttemptEnded, CellEvent, EventStream
from cell.hardware import CellDrivers
from cell.journal import Journal
from cell.lab.faults import FaultInjector, with_faults

if TYPE_CHECKING:  # the sim is imported only where a session has one
    from drivers.sim import SimWorld


MOVED_M = 0.005  # an object whose position changed more than this in an attempt moved [m]
MOVED_RAD = np.deg2rad(5.0)  # ... or that turned more than this [rad]


def object_locations(world: SimWorld) -> dict[str, str]:
    """Where every object of the sim world is (ground truth: for scoring, never for deciding)."""
    return {o.name: o.location for o in world.ground_truth().objects()}


def _moved(before: tuple[Any, Any], after: tuple[Any, Any]) -> bool:
    """Did an object's (position [m], quaternion xyzw) change by more than ``MOVED_M`` or ``MOVED_RAD``?"""
    turned = 2.0 * np.arccos(min(1.0, abs(float(np.dot(before[1], after[1])))))
    return float(np.linalg.norm(after[0] - before[0])) > MOVED_M or turned > MOVED_RAD


class TruthRecorder:
    """Journals ground truth beside the controller's own records, for scoring after the fact.

    Per attempt (``attempt_truth``): which objects left the pick bin during it, which of those
    still in it moved more than ``MOVED_M`` or turned more than ``MOVED_RAD`` (what a push is
    scored by), and which static parts
    (table, bins, camera mount) the robot touched. Per scene (``scene_truth``): every
    object's final location. The controller never reads any of it.
    """

    def __init__(self, world: Any, journal: Journal) -> None:
        self.world = world
        self.journal = journal
        self.scene = -1
        self._in_pick_bin: dict[str, Any] = {}  # name -> (position (3,) [m], quaternion xyzw)

    def _locations(self) -> dict[str, str]:
        return object_locations(self.world)

    def _pick_bin(self) -> dict[str, Any]:
        return {
            o.name: (o.position, o.orientation)
            for o in self.world.ground_truth().objects()
            if o.location == "pick_bin"
        }

    def scene_started(self, scene: int) -> None:
        self.scene = scene
        self._in_pick_bin = self._pick_bin()
        self.world.watch_robot_contacts()

    def on_event(self, event: CellEvent) -> None:
        if not isinstance(event, AttemptEnded):
            return
        now_in = self._pick_bin()
        left = sorted(set(self._in_pick_bin) - set(now_in))
        moved = sorted(
            n for n, pose in now_in.items() if n in self._in_pick_bin and _moved(self._in_pick_bin[n], pose)
        )
        self._in_pick_bin = now_in
        self.journal.write(
            "attempt_truth",
            scene=self.scene,
            index=event.record.index,
            left_pick_bin=left,
            moved=moved,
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


class SimStage:
    """A session's scenes in the simulator: seeded scenes in, ground truth journaled beside; with
    the config's ``faults``, the drivers the controller drives are wrapped to inject them."""

    def __init__(
        self, config: CellConfig, sim: CellDrivers, world: SimWorld, journal: Journal, events: EventStream
    ) -> None:
        self.world, self.camera, self.arm, self.journal = world, sim.camera, sim.arm, journal
        self.truth = TruthRecorder(self.world, journal)
        events.subscribe(self.truth.on_event)
        self.drivers = sim
        self.injector: FaultInjector | None = None
        if config.faults:
            self.drivers, self.injector = with_faults(sim, config.faults, journal, lambda: self.world.now)
            events.subscribe(self.injector.on_event)

    def prepare(self, bus: BusLink | None) -> None:
        if self.injector is not None:
            self.injector.bus = bus
        self.world.rebuild()  # the empty cell, for the background

    def begin(self, scene: int, seed: int) -> None:
        from drivers.sim import generate_scene

        if self.injector is not None:
            self.injector.begin_scene()
        record = generate_scene(self.world, seed)
        if hasattr(self.camera, "reseed"):
            self.camera.reseed(seed)
        self.journal.write(
            "scene_spawned", scene=scene, seed=seed, scene_kind=record.kind, objects=len(record.objects)
        )
        self.truth.scene_started(scene)

    def end(self, scene: int) -> None:
        self.truth.scene_ended()
        if self.injector is not None:
            self.journal.write("fault_truth", scene=scene, faults=self.injector.truth())

    def finish(self) -> None:
        # When the sim arm last got a moving target, and its last stop command (sim time [s]):
        # the stop paths' tests check that nothing moved after a stop.
        self.journal.write(
            "arm_truth",
            last_moving_command_t=getattr(self.arm, "last_moving_command_t", None),
            stop_command_t=getattr(self.arm, "stop_command_t", None),
        )


def sim_stage(
    config: CellConfig, drivers: CellDrivers, journal: Journal, events: EventStream
) -> SimStage | None:
    """The stage of a simulated cell; None for a cell without a sim world (a real one)."""
    if drivers.world is None:
        return None
    from drivers.sim import SimWorld

    if not isinstance(drivers.world, SimWorld):
        return None
    return SimStage(config, drivers, drivers.world, journal, events)
