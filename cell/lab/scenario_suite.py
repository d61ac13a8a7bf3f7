"""Scenario suites: a YAML file that declares scenes, objects, camera perturbations and seeds.

A suite is applied on top of a robot's sim config (``robots:``), so one suite runs unchanged on
every robot: its ``scene`` keys override the config's ``world.scene`` (the robot's own object
widths, from its gripper, stay), its ``object_set`` replaces the built-in object classes, and its
``camera`` keys override the camera's ``noise`` and ``calibration_error``. Relative paths (robot configs, the
user's own URDF and mesh files) are taken from the suite file's folder.

Every mistake is a :class:`ConfigError` naming the suite file, the key and the reason.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, model_validator

from cell.config import CellConfig, DriverSection, load_config, read_yaml
from cell.faults import FaultSpec
from core.errors import ConfigError
from core.params import StrictParams, validate_params
from drivers.sim.camera import CalibrationErrorParams, SimKinectParams
from drivers.sim.noise import KinectNoiseParams
from drivers.sim.object_set import ObjectEntry
from drivers.sim.world import SceneParams, SimWorldParams
from perception.pipeline import PerceptionParams

ROBOTS: tuple[str, ...] = ("ur5", "baxter", "yumi")
CAMERA_SECTIONS: dict[str, type[BaseModel]] = {
    "noise": KinectNoiseParams,
    "calibration_error": CalibrationErrorParams,
}


class PaperFigures(StrictParams):
    """The published figures this suite reproduces, for the report's comparison column."""

    source: str
    success_rate: float | None = Field(None, ge=0.0, le=1.0)
    completion_rate: float | None = Field(None, ge=0.0, le=1.0)
    note: str = ""


class SeedRange(StrictParams):
    start: int = 0
    count: int = Field(20, ge=1, le=100_000)


class CameraPerturbation(StrictParams):
    """Overrides of the sim camera's ``noise`` and ``calibration_error`` sections."""

    noise: dict[str, Any] = Field(default_factory=dict)
    calibration_error: dict[str, Any] = Field(default_factory=dict)


class SuiteFile(StrictParams):
    name: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    description: str = ""
    paper: PaperFigures | None = None
    scene: dict[str, Any] = Field(default_factory=dict, description="overrides of world.scene")
    object_set: list[dict[str, Any]] = Field(default_factory=list)
    camera: CameraPerturbation = CameraPerturbation()
    seeds: list[int] | SeedRange = SeedRange()
    robots: dict[str, str] = Field(
        default_factory=lambda: {r: f"../{r}_sim.yaml" for r in ROBOTS},
        description="robot name -> sim cell config (relative to the suite file)",
    )
    robot_scene: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="robot name -> further world.scene overrides for that robot only"
    )
    faults: list[FaultSpec] = Field(
        default_factory=list,
        description="a fault suite: each seed's scene once per fault (docs/reliability.md)",
    )

    @model_validator(mode="after")
    def _no_object_set_in_scene(self) -> SuiteFile:
        if "object_set" in self.scene:
            raise ValueError("declare objects under the top-level 'object_set', not scene.object_set")
        return self


@dataclass(frozen=True)
class GraspMethod:
    """What a comparison run puts in every robot's perception in place of its config's: the
    grasp scorer and the candidate detector (None keeps the config's)."""

    scorer: str | None = None
    detector: str | None = None

    def overrides(self) -> dict[str, str]:
        """The perception keys this method sets."""
        return {k: v for k, v in (("scorer", self.scorer), ("detector", self.detector)) if v is not None}

    def suffix(self) -> str:
        """``-<detector>-<scorer>`` for a run's folder name, of what is set."""
        return "".join(f"-{v}" for v in (self.detector, self.scorer) if v is not None)


GRASP_METHOD = GraspMethod()  # the configs' own


@dataclass(frozen=True)
class Suite:
    """A validated suite.

    Attributes:
        path: The suite file.
        name: Its name (folder names and report rows).
        scene: Validated overrides of ``world.scene`` (object set included, paths absolute).
        camera: Validated overrides of the camera's noise and calibration error.
        seeds: One scene per seed, in order.
        robots: Robot name -> sim config path.
        robot_scene: Robot name -> scene overrides for that robot only (a smaller bin).
        faults: A fault suite's faults, injected one per scene (empty: a plain suite).
    """

    path: Path
    name: str
    description: str
    paper: PaperFigures | None
    scene: dict[str, Any]
    camera: dict[str, Any]
    seeds: tuple[int, ...]
    robots: dict[str, Path]
    robot_scene: dict[str, dict[str, Any]]
    faults: tuple[FaultSpec, ...] = ()

    def config_for(
        self, robot: str, method: GraspMethod = GRASP_METHOD, fault: FaultSpec | None = None
    ) -> CellConfig:
        """The robot's sim config with this suite's scene, objects and camera applied (and
        ``method`` replacing the config's grasp scorer or detector, for comparisons).

        Raises:
            ConfigError: Unknown robot, or the robot's config is not a sim cell.
        """
        if robot not in self.robots:
            raise ConfigError(self.path, "robots", f"no robot {robot!r} (have: {', '.join(self.robots)})")
        base = load_config(self.robots[robot])
        world, camera = base.drivers.get("world"), base.drivers.get("camera")
        if world is None or not isinstance(world.params, SimWorldParams):
            raise ConfigError(base.path, "world.driver", "a scenario needs a sim_world cell")
        if camera is None or not isinstance(camera.params, SimKinectParams):
            raise ConfigError(base.path, "camera.driver", "a scenario needs the sim_kinect camera")
        update = {**self.scene, **self.robot_scene.get(robot, {})}
        scene = _merged(SceneParams, world.params.scene, update, self.path, ("robot_scene", robot))
        cam_update = {
            key: _merged(CAMERA_SECTIONS[key], getattr(camera.params, key), value, self.path, ("camera", key))
            for key, value in self.camera.items()
        }
        drivers = dict(base.drivers)
        drivers["world"] = DriverSection(world.driver, world.params.model_copy(update={"scene": scene}))
        drivers["camera"] = DriverSection(camera.driver, camera.params.model_copy(update=cam_update))
        # Scenes run in parallel processes: no bus, but where the fault is losing it (then on a
        # port of its own, chosen by the system).
        bus_loss = fault is not None and fault.kind == "bus_loss"
        bus = base.bus.model_copy(
            update={"enabled": bus_loss, "listen": ("tcp/127.0.0.1:0",), "subscriber_wait_s": 0.0}
        )
        perception = base.perception
        if method.overrides():
            perception = validate_params(
                PerceptionParams,
                {**perception.model_dump(), **method.overrides()},
                base.path,
                ("perception",),
            )
        faults = (fault,) if fault is not None else ()
        return dataclasses.replace(base, drivers=drivers, bus=bus, perception=perception, faults=faults)


def _merged(
    model: type[BaseModel], base: BaseModel, update: dict[str, Any], file: Path, key: tuple[str, ...]
) -> Any:
    """``base`` with ``update`` applied, validated again (so a bad value names the suite's key)."""
    return validate_params(model, {**base.model_dump(), **update}, file, key)


def _absolute_paths(entries: list[dict[str, Any]], folder: Path) -> list[dict[str, Any]]:
    out = []
    for entry in entries:
        if isinstance(entry, dict) and isinstance(entry.get("path"), str) and entry["path"]:
            entry = {**entry, "path": str((folder / entry["path"]).resolve())}
        out.append(entry)
    return out


def load_suite(path: Path | str) -> Suite:
    """Read and validate a suite file.

    Raises:
        ConfigError: Naming the suite file, the key path and the reason.
    """
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(path, "", f"expected a mapping at the top level, got {type(data).__name__}")
    top = validate_params(SuiteFile, data, path)
    folder = path.resolve().parent
    # Validate now against the defaults, so a mistake shows before any scene runs.
    scene: dict[str, Any] = dict(top.scene)
    validate_params(SceneParams, scene, path, ("scene",))
    entries = tuple(
        validate_params(ObjectEntry, entry, path, ("object_set", i))
        for i, entry in enumerate(_absolute_paths(top.object_set, folder))
    )
    if entries:
        scene["object_set"] = entries
    camera = {k: v for k, v in top.camera.model_dump().items() if v}
    for key, value in camera.items():
        validate_params(CAMERA_SECTIONS[key], value, path, ("camera", key))
    for robot, overrides in top.robot_scene.items():
        if robot not in top.robots:
            raise ConfigError(path, f"robot_scene.{robot}", f"no robot {robot!r} in robots")
        validate_params(SceneParams, {**scene, **overrides}, path, ("robot_scene", robot))
    robots = {name: (folder / file).resolve() for name, file in top.robots.items()}
    for name, file in robots.items():
        if not file.is_file():
            raise ConfigError(path, f"robots.{name}", f"config not found: {file}")
    seeds = (
        tuple(top.seeds)
        if isinstance(top.seeds, list)
        else tuple(range(top.seeds.start, top.seeds.start + top.seeds.count))
    )
    if not seeds:
        raise ConfigError(path, "seeds", "no seeds listed")
    return Suite(
        path,
        top.name,
        top.description,
        top.paper,
        scene,
        camera,
        seeds,
        robots,
        dict(top.robot_scene),
        tuple(top.faults),
    )
