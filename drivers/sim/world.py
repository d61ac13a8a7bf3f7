"""The one owner of the PyBullet client: cell geometry, physics stepping and the sim clock.

Other sim drivers (camera, later arm and gripper) attach to a :class:`SimWorld` and never connect
to PyBullet themselves. Time in simulation is ``SimWorld.now``: the physics step count times the
fixed step, plus the compute time the controller charged (:meth:`SimWorld.charge`). Whatever the
drivers time by physics (a trajectory's samples, a gripper's stall and timeout, settling) they
count in steps (:meth:`SimWorld.physics_since`): the charged times are measured, so a comparison
on the clock would fall either side of a boundary with their last bits, and a run would not
repeat from its seed.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import pybullet_data
from pydantic import Field, model_validator

from core.errors import ConfigError, DriverError
from core.gripper import GripperSpec
from core.layout import BinParams, CellLayout
from core.params import StrictParams
from drivers.base import World
from drivers.registry import DriverContext
from drivers.sim.bullet import p
from drivers.sim.ground_truth import GroundTruth
from drivers.sim.object_set import ObjectEntry
from drivers.sim.objects import OBJECT_CLASSES, ObjectClass, ObjectSpec, holdable_widths, mesh_scale

log = logging.getLogger(__name__)

Vec2 = tuple[float, float]


class SceneParams(StrictParams):
    """Default scene; ``cell`` commands may override kind, count and seed."""

    kind: Literal["single", "pile", "packed"] = "pile"
    objects: int = Field(8, ge=1, le=200)
    classes: tuple[ObjectClass, ...] = OBJECT_CLASSES
    grasp_width_m: Vec2 | None = Field(
        None,
        description="range of every drawn object's graspable width (box short side, cylinder and "
        "sphere diameter, a mesh's middle extent) [m]; null: what the arm's gripper holds "
        "(drivers/sim/objects.py holdable_widths), filled in when the config is loaded",
    )
    size_range: Vec2 = Field((0.035, 0.10), description="range of an object's longest side [m]")
    drop_height: float = Field(0.12, ge=0.0, le=1.0, description="above the bin floor [m]")
    settle_timeout_s: float = Field(6.0, gt=0.0, description="sim time allowed to come to rest [s]")
    box_size: tuple[float, float, float] = Field(
        (0.055, 0.04, 0.03), description="packed scenes: the similar boxes' extents [m]"
    )
    packed_gap_m: Vec2 = Field(
        (0.006, 0.006), description="packed scenes: range of the gap between neighbouring boxes [m]"
    )
    packed_layers: int = Field(
        0, ge=0, le=4, description="packed scenes: layers to spread the boxes over; 0 = as few as fit"
    )
    object_set: tuple[ObjectEntry, ...] = Field(
        (), description="objects to draw from (drivers/sim/object_set.py); empty: the built-in classes"
    )

    @model_validator(mode="after")
    def _check_widths(self) -> SceneParams:
        if self.grasp_width_m is not None and not 0.0 < self.grasp_width_m[0] < self.grasp_width_m[1]:
            raise ValueError(f"grasp_width_m must be 0 < narrowest < widest, got {list(self.grasp_width_m)}")
        return self


class SimWorldParams(StrictParams):
    time_step: float = Field(1.0 / 240.0, gt=0.0, le=0.02, description="physics step [s]")
    solver_iterations: int = Field(50, ge=1, le=1000)
    gui: bool = False
    realtime: bool = Field(False, description="pace physics to the wall clock (for watching in the GUI)")
    scene: SceneParams = SceneParams()

    def for_gripper(self, gripper: GripperSpec) -> SimWorldParams:
        """These parameters with the scene's object widths from ``gripper`` where they are left
        out (:func:`holdable_widths`).

        Raises:
            ValueError: ``scene.grasp_width_m`` asks for objects the gripper cannot hold.
        """
        lo, hi = holdable_widths(gripper)
        widths = self.scene.grasp_width_m
        if widths is None:
            widths = (lo, hi)
        elif widths[0] < lo - 1e-9 or widths[1] > hi + 1e-9:
            raise ValueError(
                f"scene.grasp_width_m {[round(w, 4) for w in widths]} m: the arm's gripper holds "
                f"objects {1000 * lo:.1f}-{1000 * hi:.1f} mm across"
            )
        return self.model_copy(update={"scene": self.scene.model_copy(update={"grasp_width_m": widths})})


@dataclass(frozen=True)
class BinGeometry:
    """Where a bin is, for ground truth and scene generation."""

    center: Vec2
    inner_size: Vec2
    wall_height: float
    floor_z: float  # top of the bin's floor [m]


@dataclass
class SpawnedObject:
    body_id: int
    spec: ObjectSpec


@dataclass
class _Mesh:
    extents: np.ndarray  # unscaled AABB extents (3,) [m]
    centre_offset: np.ndarray


CONTACT_CHECK_EVERY = 4  # physics steps between robot-contact checks (60 Hz at 240 Hz physics)


class ContactWatch:
    """Counts the robot's new contacts with static parts, per part, between two ``take`` calls."""

    def __init__(self, resting: set[tuple[int, str]]) -> None:
        self.resting = resting
        self.counts: dict[str, int] = {}

    def record(self, contacts: set[tuple[int, str]]) -> None:
        for _, part in contacts - self.resting:
            self.counts[part] = self.counts.get(part, 0) + 1

    def take(self) -> dict[str, int]:
        out, self.counts = self.counts, {}
        return out


class SimWorld(World):
    """PyBullet cell: table top at z = 0, a pick bin and a place bin on it."""

    kind: ClassVar[str] = "world"
    Params: ClassVar[type[StrictParams]] = SimWorldParams

    def __init__(self, name: str, params: SimWorldParams, layout: CellLayout | None = None) -> None:
        super().__init__(name)
        self.params = params
        self.layout = layout or CellLayout()
        self.client = -1
        self.steps = 0
        self.stepping = 0  # device motions stepping physics now (an arm's execute): others wait on them
        self.scene_objects: list[SpawnedObject] = []
        self.table_id = -1
        self.robot_body = -1  # set by the sim arm; the sim gripper drives its fingers
        self.bin_ids: list[list[int]] = []
        self._reset_hooks: list[Callable[[], None]] = []
        self._mesh_cache: dict[str, _Mesh] = {}
        self._static_names: dict[int, str] = {}  # body id -> table | pick_bin | place_bin | obstacle
        self._contact_watch: ContactWatch | None = None

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> SimWorld:
        return cls(name, params, context.layout)

    # --- lifecycle -------------------------------------------------------------------------

    async def _connect(self) -> None:
        self.connect()

    async def _disconnect(self) -> None:
        if self.client >= 0:
            p.disconnect(physicsClientId=self.client)
            self.client = -1

    def connect(self) -> None:
        """Start PyBullet (DIRECT, or GUI when asked and a display exists) and build the cell."""
        if self.client >= 0:
            return
        if self.params.gui and not os.environ.get("DISPLAY"):
            # PyBullet's GUI exits the whole process when it finds no X server; refuse first.
            raise DriverError(self.name, "gui needs a display, and DISPLAY is not set")
        mode = p.GUI if self.params.gui else p.DIRECT
        self.client = p.connect(mode)
        if self.client < 0:
            raise DriverError(self.name, "PyBullet could not connect (no display for --gui?)")
        self._ready = True
        self._build()

    def _build(self) -> None:
        c = self.client
        p.resetSimulation(physicsClientId=c)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.params.time_step,
            numSolverIterations=self.params.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        self.steps = 0
        self._charged = 0.0
        self._wall_start: float | None = None
        self.scene_objects = []
        sx, sy, sz = self.layout.table_size
        tx, ty = self.layout.table_center
        self.table_id = self._static_box((tx, ty, -sz / 2), (sx / 2, sy / 2, sz / 2), (0.75, 0.68, 0.55, 1))
        self.bin_ids = [self._bin(self.layout.pick_bin), self._bin(self.layout.place_bin)]
        self._static_names = {self.table_id: "table"}
        for name, parts in zip(("pick_bin", "place_bin"), self.bin_ids, strict=True):
            self._static_names.update(dict.fromkeys(parts, name))
        for box in self.layout.obstacles:
            body = self._static_box(box.center, tuple(s / 2 for s in box.size), (0.3, 0.3, 0.3, 1))  # type: ignore[arg-type]
            self._static_names[body] = "obstacle"
        self._contact_watch = None
        for hook in self._reset_hooks:
            hook()

    def _static_box(
        self,
        centre: tuple[float, float, float],
        half: tuple[float, float, float],
        rgba: tuple[float, ...],
    ) -> int:
        c = self.client
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=c)
        body = int(p.createMultiBody(0.0, col, vis, centre, physicsClientId=c))
        p.changeDynamics(body, -1, lateralFriction=0.6, physicsClientId=c)
        return body

    def _bin(self, b: BinParams) -> list[int]:
        (cx, cy), (lx, ly), t, h, f = (
            b.center,
            b.inner_size,
            b.wall_thickness,
            b.wall_height,
            b.floor_thickness,
        )
        parts = [self._static_box((cx, cy, f / 2), (lx / 2 + t, ly / 2 + t, f / 2), b.rgba)]
        for sign in (-1, 1):
            parts.append(
                self._static_box(
                    (cx + sign * (lx / 2 + t / 2), cy, f + h / 2),
                    (t / 2, ly / 2 + t, h / 2),
                    b.rgba,
                )
            )
            parts.append(
                self._static_box(
                    (cx, cy + sign * (ly / 2 + t / 2), f + h / 2), (lx / 2, t / 2, h / 2), b.rgba
                )
            )
        return parts

    def on_reset(self, hook: Callable[[], None]) -> None:
        """Call ``hook`` after every rebuild (drivers re-create their bodies there)."""
        self._reset_hooks.append(hook)

    # --- geometry --------------------------------------------------------------------------

    @property
    def table_top_z(self) -> float:
        return 0.0

    def _geometry(self, b: BinParams) -> BinGeometry:
        return BinGeometry(b.center, b.inner_size, b.wall_height, b.floor_thickness)

    @property
    def pick_bin(self) -> BinGeometry:
        return self._geometry(self.layout.pick_bin)

    @property
    def place_bin(self) -> BinGeometry:
        return self._geometry(self.layout.place_bin)

    # --- time ------------------------------------------------------------------------------

    @property
    def now(self) -> float:
        """Sim time since the last rebuild [s]."""
        return self.steps * self.params.time_step + self._charged

    def physics_since(self, steps: int) -> float:
        """Physics time [s] stepped since the world's step count was ``steps``: a function of the
        step counts alone (no charged compute time), so the same steps give the same seconds."""
        return (self.steps - steps) * self.params.time_step

    def step(self, n: int = 1) -> None:
        """Advance physics by ``n`` fixed steps."""
        self._require_ready("step")
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
            self.steps += 1
            if self._contact_watch is not None and self.steps % CONTACT_CHECK_EVERY == 0:
                self._contact_watch.record(self._robot_static_contacts())
            if self.params.realtime:
                if self._wall_start is None:
                    self._wall_start = time.perf_counter() - self.now
                ahead = self.now - (time.perf_counter() - self._wall_start)
                if ahead > 0:
                    time.sleep(ahead)

    # --- ground truth: robot contacts --------------------------------------------------------

    def _robot_static_contacts(self) -> set[tuple[int, str]]:
        """(robot link, static part) pairs in contact after the last step."""
        if self.robot_body < 0:
            return set()
        points = p.getContactPoints(bodyA=self.robot_body, physicsClientId=self.client)
        return {(pt[3], self._static_names[pt[2]]) for pt in points if pt[2] in self._static_names}

    def watch_robot_contacts(self) -> None:
        """Start recording the robot's contacts with the table, bins and obstacles (ground truth,
        for the scenario scorer). Contacts present now (a base resting on the table) are ignored."""
        p.performCollisionDetection(physicsClientId=self.client)  # contacts now, without a step
        self._contact_watch = ContactWatch(self._robot_static_contacts())

    def take_robot_contacts(self) -> dict[str, int]:
        """Static part -> physics checks in contact since the last call; {} when not watching."""
        return self._contact_watch.take() if self._contact_watch is not None else {}

    def charge(self, seconds: float) -> None:
        """Let ``seconds`` [s] of compute pass on the sim clock while everything stands still.

        The clock moves but physics is not stepped: the arm holds its pose and objects rest, so
        stepping would change nothing but floating-point history, and skipping it keeps a run
        reproducible from its seed although the charged times are measured.
        """
        self._charged += max(0.0, seconds)

    def advance(self, seconds: float) -> None:
        """Advance physics by ``seconds`` [s], rounded up to whole steps."""
        self.step(max(0, int(np.ceil(seconds / self.params.time_step - 1e-9))))

    # --- objects ---------------------------------------------------------------------------

    def spawn(self, spec: ObjectSpec, xyz: np.ndarray, quat_xyzw: np.ndarray) -> int:
        """Create ``spec`` at a pose; returns the body id."""
        c = self.client
        if spec.shape in ("urdf", "mesh"):
            # With its middle extent within the gripper's widths, every resting pose shows the
            # gripper at least one horizontal width it can span.
            scale = mesh_scale(self.mesh_extents(spec.shape, spec.asset), spec.size)
            if spec.shape == "urdf":
                body = int(p.loadURDF(spec.asset, xyz, quat_xyzw, globalScaling=scale, physicsClientId=c))
                p.changeVisualShape(body, -1, rgbaColor=spec.rgba, physicsClientId=c)
            else:
                body = self._mesh_body(spec, scale, xyz, quat_xyzw, spec.mass)
        else:
            kwargs: dict[str, Any]
            if spec.shape == "box":
                kwargs = {"halfExtents": [s / 2 for s in spec.size]}
                shape = p.GEOM_BOX
            elif spec.shape == "cylinder":
                kwargs = {"radius": spec.size[0], "height": spec.size[1]}
                shape = p.GEOM_CYLINDER
            else:
                kwargs = {"radius": spec.size[0]}
                shape = p.GEOM_SPHERE
            col = p.createCollisionShape(shape, physicsClientId=c, **kwargs)
            vis_kwargs = dict(kwargs)
            if "height" in vis_kwargs:
                vis_kwargs["length"] = vis_kwargs.pop("height")
            vis = p.createVisualShape(shape, rgbaColor=spec.rgba, physicsClientId=c, **vis_kwargs)
            body = int(p.createMultiBody(spec.mass, col, vis, xyz, quat_xyzw, physicsClientId=c))
        p.changeDynamics(
            body,
            -1,
            mass=spec.mass,
            lateralFriction=0.8,
            spinningFriction=0.001,
            rollingFriction=0.0005,
            restitution=0.05,
            physicsClientId=c,
        )
        self.scene_objects.append(SpawnedObject(body, spec))
        return body

    def remove(self, body_id: int) -> None:
        p.removeBody(body_id, physicsClientId=self.client)
        self.scene_objects = [o for o in self.scene_objects if o.body_id != body_id]

    def _mesh_body(self, spec: ObjectSpec, scale: float, xyz: Any, quat_xyzw: Any, mass: float) -> int:
        """A rigid body from a mesh file (collision: its convex hull, as PyBullet does for
        dynamic meshes)."""
        c = self.client
        scales = [scale] * 3
        col = p.createCollisionShape(p.GEOM_MESH, fileName=spec.asset, meshScale=scales, physicsClientId=c)
        vis = p.createVisualShape(
            p.GEOM_MESH, fileName=spec.asset, meshScale=scales, rgbaColor=spec.rgba, physicsClientId=c
        )
        if col < 0 or vis < 0:
            raise DriverError(self.name, f"PyBullet could not load the mesh {spec.asset}")
        return int(p.createMultiBody(mass, col, vis, xyz, quat_xyzw, physicsClientId=c))

    def mesh_extents(self, shape: str, asset: str) -> np.ndarray:
        """(3,) AABB extents of a ``urdf`` or ``mesh`` asset at scale 1 [m].

        Raises:
            DriverError: PyBullet cannot load it.
        """
        return self._mesh(shape, asset).extents

    def _mesh(self, shape: str, asset: str) -> _Mesh:
        """Extents of an asset at scale 1, measured once by loading it out of the way."""
        if asset not in self._mesh_cache:
            c = self.client
            away = [0.0, 0.0, 5.0]
            try:
                if shape == "urdf":
                    body = p.loadURDF(asset, away, physicsClientId=c)
                else:
                    probe = ObjectSpec("probe", "complex", "mesh", (1.0, 1.0, 0.0), asset, (1, 1, 1, 1))
                    body = self._mesh_body(probe, 1.0, away, [0, 0, 0, 1], 0.0)
            except p.error as exc:
                raise DriverError(self.name, f"PyBullet could not load {asset}: {exc}") from None
            lo, hi = (np.asarray(v) for v in p.getAABB(body, physicsClientId=c))
            p.removeBody(body, physicsClientId=c)
            self._mesh_cache[asset] = _Mesh(hi - lo, (hi + lo) / 2 - np.asarray(away))
        return self._mesh_cache[asset]

    def object_speeds(self) -> np.ndarray:
        """(N,) linear and (N,) angular speeds of the scene's objects, stacked as (2, N)."""
        c = self.client
        v = [p.getBaseVelocity(o.body_id, physicsClientId=c) for o in self.scene_objects]
        lin = np.array([np.linalg.norm(a) for a, _ in v]) if v else np.zeros(0)
        ang = np.array([np.linalg.norm(b) for _, b in v]) if v else np.zeros(0)
        return np.vstack([lin, ang])

    def settle(self, timeout_s: float, lin_tol: float = 0.005, ang_tol: float = 0.2) -> float:
        """Step until every object rests for 0.1 s, or ``timeout_s`` passes; returns sim seconds."""
        start = self.steps
        calm_steps = 0
        need = max(1, int(0.1 / self.params.time_step))
        check_every = 8
        while self.physics_since(start) < timeout_s:
            self.step(check_every)
            speeds = self.object_speeds()
            if speeds.size == 0 or (speeds[0].max() < lin_tol and speeds[1].max() < ang_tol):
                calm_steps += check_every
                if calm_steps >= need:
                    break
            else:
                calm_steps = 0
        return self.physics_since(start)

    def ground_truth_location(self, body_id: int) -> str:
        """Where one object is (pick_bin, place_bin, dropped, elsewhere): ground truth."""
        for truth in GroundTruth(self).objects():
            if truth.body_id == body_id:
                return truth.location
        raise DriverError(self.name, f"no object with body id {body_id} in the scene")

    def ground_truth(self) -> GroundTruth:
        """Ground truth of the current scene: for scorers and tests, never for the controller."""
        return GroundTruth(self)

    def rebuild(self) -> None:
        """Reset physics to the empty cell (objects gone, clock at zero)."""
        self._require_ready("rebuild")
        self._build()


def sim_world_of(context: DriverContext, kind: str, name: str) -> SimWorld:
    """The sim world a sim ``kind`` driver attaches to.

    Raises:
        ConfigError: The config has no ``world: {driver: sim_world}`` section.
    """
    if not isinstance(context.world, SimWorld):
        raise ConfigError(
            context.config_file, f"{kind}.driver", f"{name} needs a 'world: {{driver: sim_world}}' section"
        )
    return context.world
