"""Load and validate a cell config (YAML).

A cell config names one driver per device, each as ``{driver: NAME, ...params}``. Loading checks
the file's own keys against :class:`CellConfigFile` and each driver section against the
parameter model its driver declares, so every mistake, however deep, is reported with the file,
the dotted key path and the reason, and nothing is half-loaded.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, Field

from cell.bus import BusParams, exposure_warning, fleet_member
from cell.checks import check_camera_view
from cell.controller_params import ControllerParams
from cell.faults import FaultSpec
from core.errors import ConfigError
from core.layout import CellLayout
from core.params import StrictParams, validate_params
from drivers.base import FitsGripper
from drivers.registry import parse_section
from motion.errors import MotionError
from motion.plan import PlanParams
from motion.robots import robot_spec
from perception.pipeline import PerceptionParams

CELL_ID = r"^[A-Za-z0-9_\-]+$"  # a Zenoh key chunk and a folder name
DRIVER_KINDS: tuple[str, ...] = ("world", "camera", "arm", "gripper")
REQUIRED_KINDS: tuple[str, ...] = ("camera",)


class CellConfigFile(StrictParams):
    """The top level of a cell config; driver sections are validated by their drivers."""

    cell_id: str = Field(pattern=CELL_ID, description="used in Zenoh keys and run folders")
    seed: int = Field(0, description="default seed for scenes and camera noise")
    world: dict[str, Any] | None = None
    camera: dict[str, Any]
    arm: dict[str, Any] | None = None
    gripper: dict[str, Any] | None = None
    layout: CellLayout = CellLayout()
    motion: PlanParams = PlanParams()
    controller: ControllerParams = ControllerParams()
    bus: BusParams = BusParams()
    perception: PerceptionParams = PerceptionParams()
    faults: tuple[FaultSpec, ...] = Field((), description="sim only: faults to inject (docs/reliability.md)")


@dataclass(frozen=True)
class DriverSection:
    """One validated driver section: the registered name and its parameter model."""

    driver: str
    params: BaseModel


@dataclass(frozen=True)
class CellConfig:
    """A fully validated cell config.

    Attributes:
        path: The file it came from.
        cell_id: The cell's identifier.
        seed: Default seed.
        drivers: Validated driver sections by kind (world, camera, arm, gripper).
    """

    path: Path
    cell_id: str
    seed: int
    drivers: dict[str, DriverSection]
    perception: PerceptionParams
    layout: CellLayout
    motion: PlanParams
    controller: ControllerParams
    bus: BusParams
    faults: tuple[FaultSpec, ...] = ()

    def with_world(self, *, objects: int | None = None, **update: Any) -> CellConfig:
        """A copy with the sim world's parameters updated (``objects`` sets the scene's count).

        A config without a world section (a real cell) is returned unchanged.
        """
        if "world" not in self.drivers:
            return self
        world = self.drivers["world"]
        if objects:
            update["scene"] = world.params.scene.model_copy(update={"objects": objects})  # type: ignore[attr-defined]
        if not update:
            return self
        sections = dict(self.drivers)
        sections["world"] = DriverSection(world.driver, world.params.model_copy(update=update))
        return dataclasses.replace(self, drivers=sections)

    def as_fleet_member(self, cell_id: str | None, router: tuple[str, ...] | None) -> CellConfig:
        """A copy named ``cell_id`` and, with ``router``, a Zenoh client of it (listening on nothing).

        Raises:
            ConfigError: The config fixes the bus's key prefix (``bus.prefix``), which a new id
                would not change: two cells would answer the same commands.
        """
        if cell_id is not None and self.bus.prefix is not None:
            raise ConfigError(
                self.path, "bus.prefix", f"fixes the cell's keys, so --cell-id {cell_id} would not: drop one"
            )
        config = self if cell_id is None else dataclasses.replace(self, cell_id=cell_id)
        return config if not router else dataclasses.replace(config, bus=fleet_member(config.bus, router))

    def warnings(self) -> list[str]:
        """What is valid but unsafe (``cell check`` and ``cell run`` print it)."""
        exposure = exposure_warning(self.bus, self.path.parent)
        return [f"{self.path}: {exposure}"] if exposure else []

    def resolved(self) -> dict[str, Any]:
        """The config with every default filled in, as plain data (for printing and snapshots)."""
        out: dict[str, Any] = {"cell_id": self.cell_id, "seed": self.seed}
        for kind, section in self.drivers.items():
            out[kind] = {"driver": section.driver, **section.params.model_dump(mode="json")}
        out["layout"] = self.layout.model_dump(mode="json")
        out["motion"] = self.motion.model_dump(mode="json")
        out["controller"] = self.controller.model_dump(mode="json")
        out["bus"] = self.bus.model_dump(mode="json")
        out["perception"] = self.perception.model_dump(mode="json")
        if self.faults:
            out["faults"] = [f.model_dump(mode="json") for f in self.faults]
        return out


def read_yaml(path: Path) -> Any:
    """Parse a YAML file.

    Raises:
        ConfigError: The file is missing, unreadable or not valid YAML (with the line).
    """
    if not path.is_file():
        raise ConfigError(path, "", "config file not found")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        line = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        raise ConfigError(path, "", f"invalid YAML: {line}{exc.problem}") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(path, "", f"cannot read: {exc}") from None


def load_config(path: Path | str) -> CellConfig:
    """Read and validate a cell config.

    Raises:
        ConfigError: Naming the file, the key path and the reason of the first problem found.
    """
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(path, "", f"expected a mapping at the top level, got {type(data).__name__}")
    top = validate_params(CellConfigFile, data, path)
    drivers: dict[str, DriverSection] = {}
    for kind in DRIVER_KINDS:
        section = getattr(top, kind)
        if section is None:
            if kind in REQUIRED_KINDS:
                raise ConfigError(path, kind, "required key is missing")
            continue
        name, params = parse_section(section, kind, path, kind)
        drivers[kind] = DriverSection(name, params)
    _check_robot_base(path, drivers)
    _fit_world_to_gripper(path, drivers)
    check_camera_view(path, drivers["camera"].params, top.layout)
    if top.faults and "world" not in drivers:
        raise ConfigError(path, "faults", "fault injection is for simulated cells (a world section)")
    return CellConfig(
        path,
        top.cell_id,
        top.seed,
        drivers,
        top.perception,
        top.layout,
        top.motion,
        top.controller,
        top.bus,
        top.faults,
    )


def _fit_world_to_gripper(path: Path, drivers: dict[str, DriverSection]) -> None:
    """A sim world sizes its objects to the gripper of the robot the arm names (``arm.robot``), so
    no config keeps the gripper's widths in sync by hand.

    Raises:
        ConfigError: ``world.scene.grasp_width_m`` asks for objects that gripper cannot hold.
    """
    world, arm = drivers.get("world"), drivers.get("arm")
    robot = getattr(arm.params, "robot", None) if arm is not None else None
    if world is None or not isinstance(world.params, FitsGripper) or not isinstance(robot, str):
        return
    try:
        gripper = robot_spec(robot).gripper
    except MotionError:
        return  # a robot the motion layer does not know: the arm's own section reports it
    try:
        drivers["world"] = DriverSection(world.driver, world.params.for_gripper(gripper))
    except ValueError as exc:
        raise ConfigError(path, "world.scene.grasp_width_m", f"{exc} ({robot})") from None


def _check_robot_base(path: Path, drivers: dict[str, DriverSection]) -> None:
    """A camera calibrated against the robot base must place that base where the arm does.

    Raises:
        ConfigError: ``camera.robot_base`` differs from ``arm.base_xyz`` / ``arm.base_rpy``.
    """
    camera, arm = drivers.get("camera"), drivers.get("arm")
    base = getattr(camera.params, "robot_base", None) if camera else None
    if base is None or arm is None or not hasattr(arm.params, "base_xyz"):
        return
    arm_pose = (tuple(arm.params.base_xyz), tuple(arm.params.base_rpy))  # type: ignore[attr-defined]
    if (tuple(base.xyz), tuple(base.rpy)) != arm_pose:
        raise ConfigError(
            path,
            "camera.robot_base",
            f"must equal the arm's base pose {list(arm_pose[0])} / {list(arm_pose[1])} "
            f"(got {list(base.xyz)} / {list(base.rpy)}): the hand-eye result is relative to that base",
        )
