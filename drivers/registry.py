"""Create drivers by name from config sections ``{driver: NAME, ...params}``.

Drivers are found through the ``pickcell.drivers`` entry-point group, so a third-party package
adds a driver by declaring ``NAME = "package.module:DriverClass"`` in that group. A driver class
derives from one of the bases in :mod:`drivers.base`, declares its parameter model as ``Params``
and builds itself with ``from_params``.
"""

from __future__ import annotations

import importlib.metadata
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from core.errors import ConfigError
from core.layout import CellLayout
from core.params import join_key, validate_params
from drivers.base import Driver, World
from drivers.vendor import missing

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "pickcell.drivers"


@dataclass(frozen=True)
class DriverContext:
    """What a driver may need beyond its own parameters.

    Attributes:
        config_file: The config the driver came from (relative paths resolve against its folder).
        world: The cell's shared world driver (the simulator) when the config has one.
        cell_id: The cell's identifier, for log messages.
    """

    config_file: Path | None = None
    world: World | None = None
    cell_id: str = "cell"
    layout: CellLayout | None = None


DriverClass = type[Driver]


def available_drivers() -> dict[str, importlib.metadata.EntryPoint]:
    """All registered drivers by name (entry points are re-read on every call)."""
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def driver_class(name: str, kind: str, file: Path | str | None, key: str) -> DriverClass:
    """Load the class registered as ``name`` and check it is a ``kind`` driver.

    Raises:
        ConfigError: The name is unknown (the message lists the known ``kind`` drivers), its
            module fails to import (for example a vendor extra is not installed), or it is a
            driver of another kind.
    """
    entries = available_drivers()
    if name not in entries:
        known = sorted(n for n, ep in entries.items() if _kind_of(ep) in (kind, None))
        raise ConfigError(
            file,
            join_key(key, "driver"),
            f"unknown driver {name!r}; known {kind} drivers: {', '.join(known) or 'none'}",
        )
    try:
        cls = entries[name].load()
    except ImportError as exc:
        raise ConfigError(
            file,
            join_key(key, "driver"),
            f"driver {name!r} cannot be loaded ({exc}); install the extra it needs",
        ) from None
    if not (isinstance(cls, type) and issubclass(cls, Driver) and hasattr(cls, "Params")):
        raise ConfigError(
            file, join_key(key, "driver"), f"entry point {name!r} is not a pickcell driver class"
        )
    if cls.kind != kind:
        raise ConfigError(
            file, join_key(key, "driver"), f"driver {name!r} is a {cls.kind} driver, not a {kind}"
        )
    absent = missing(getattr(cls, "vendor_modules", ()))
    if absent:
        raise ConfigError(
            file,
            join_key(key, "driver"),
            f"driver {name!r} needs the Python module {absent[0].module!r}, which is not installed: "
            f"{absent[0].hint}",
        )
    return cls


def _kind_of(entry: importlib.metadata.EntryPoint) -> str | None:
    """The kind of an entry point's class, or None when it cannot be imported cheaply."""
    try:
        return str(entry.load().kind)
    except Exception:  # a broken third-party entry must not hide the others
        return None


def parse_section(
    section: Mapping[str, Any], kind: str, file: Path | str | None, key: str
) -> tuple[str, BaseModel]:
    """Split ``{driver: NAME, ...}`` into the name and its validated parameters.

    Raises:
        ConfigError: ``driver`` is missing or unknown, or a parameter is invalid.
    """
    if not isinstance(section, Mapping):
        raise ConfigError(file, key, f"expected a mapping with a 'driver' key, got {section!r}")
    if "driver" not in section:
        raise ConfigError(file, join_key(key, "driver"), "required key is missing")
    name = str(section["driver"])
    cls = driver_class(name, kind, file, key)
    raw = {k: v for k, v in section.items() if k != "driver"}
    return name, validate_params(cls.Params, raw, file, (key,))


def create_driver(name: str, kind: str, params: BaseModel, context: DriverContext) -> Driver:
    """Build the driver ``name`` from already validated ``params`` (no I/O happens here)."""
    cls = driver_class(name, kind, context.config_file, kind)
    log.debug("%s: creating %s driver %s", context.cell_id, kind, name)
    return cls.from_params(name, params, context)
