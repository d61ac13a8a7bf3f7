"""Build a cell's drivers from its config through the registry, and run their lifecycle."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import TypeVar

from cell.config import CellConfig
from core.errors import DriverError
from drivers.base import Arm, Camera, Driver, Gripper, World
from drivers.registry import DriverContext, create_driver

log = logging.getLogger(__name__)

D = TypeVar("D", bound=Driver)


@dataclass(frozen=True)
class CellDrivers:
    """The drivers of one cell; ``world`` is set only for simulated cells."""

    camera: Camera
    world: World | None = None
    arm: Arm | None = None
    gripper: Gripper | None = None

    def all(self) -> list[Driver]:
        """Every driver, in setup order (the world first: the others attach to it)."""
        return [d for d in (self.world, self.camera, self.arm, self.gripper) if d is not None]


def build_drivers(config: CellConfig) -> CellDrivers:
    """Create (without connecting) every driver the config names.

    Raises:
        ConfigError: A driver cannot be created from its section.
    """
    world = None
    if "world" in config.drivers:
        section = config.drivers["world"]
        context = DriverContext(config.path, None, config.cell_id, config.layout)
        world = _expect(create_driver(section.driver, "world", section.params, context), World)
    context = DriverContext(config.path, world, config.cell_id, config.layout)
    made: dict[str, Driver] = {}
    for kind in ("camera", "arm", "gripper"):
        if kind in config.drivers:
            section = config.drivers[kind]
            made[kind] = create_driver(section.driver, kind, section.params, context)
    arm, gripper = made.get("arm"), made.get("gripper")
    return CellDrivers(
        _expect(made["camera"], Camera),
        world,
        _expect(arm, Arm) if arm is not None else None,
        _expect(gripper, Gripper) if gripper is not None else None,
    )


def _expect(driver: Driver, cls: type[D]) -> D:
    if not isinstance(driver, cls):
        raise DriverError(driver.name, f"built a {type(driver).__name__}, expected a {cls.__name__}")
    return driver


@contextlib.asynccontextmanager
async def connected(drivers: CellDrivers, timeout_s: float = 10.0) -> AsyncIterator[CellDrivers]:
    """Set up every driver, yield them, and shut them down in reverse order on every exit path."""
    started: list[Driver] = []
    try:
        for driver in drivers.all():
            await driver.setup(timeout_s)
            started.append(driver)
        yield drivers
    finally:
        for driver in reversed(started):
            try:
                await driver.shutdown()
            except Exception:  # keep shutting the others down; the first error is already raised
                log.exception("%s: shutdown failed", driver.name)
