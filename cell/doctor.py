"""``cell doctor``: connect to every device of a config, report what it is, move nothing."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

from rich.console import Console
from rich.table import Table

from cell.config import CellConfig
from cell.hardware import build_drivers
from core.errors import CellError
from drivers.base import Driver


@dataclass
class DeviceReport:
    kind: str
    driver: str
    ok: bool
    details: dict[str, str] = field(default_factory=dict)
    error: str = ""


async def probe(driver: Driver, kind: str, name: str, timeout_s: float) -> DeviceReport:
    """Set up ``driver`` in probe mode (no motion on connect), describe it, shut it down."""
    driver.probe = True
    try:
        await driver.setup(timeout_s)
        try:
            return DeviceReport(kind, name, True, await asyncio.wait_for(driver.describe(), timeout_s))
        finally:
            await driver.shutdown()
    except (CellError, OSError) as exc:
        return DeviceReport(kind, name, False, error=str(exc))


async def examine(config: CellConfig, timeout_s: float) -> list[DeviceReport]:
    """Every device of the config, in setup order (the sim world first: the others need it)."""
    drivers = build_drivers(config)
    reports = []
    kinds = [k for k in ("world", "camera", "arm", "gripper") if k in config.drivers]
    started: list[Driver] = []
    try:
        for kind in kinds:
            driver = getattr(drivers, kind)
            name = config.drivers[kind].driver
            if kind == "world":  # others attach to it: keep it up while they are examined
                driver.probe = True
                try:
                    await driver.setup(timeout_s)
                    started.append(driver)
                    reports.append(DeviceReport(kind, name, True, await driver.describe()))
                except (CellError, OSError) as exc:
                    reports.append(DeviceReport(kind, name, False, error=str(exc)))
                    break
            else:
                reports.append(await probe(driver, kind, name, timeout_s))
    finally:
        for driver in reversed(started):
            await driver.shutdown()
    return reports


def print_reports(config: CellConfig, reports: list[DeviceReport], console: Console) -> None:
    table = Table(title=f"{config.cell_id}: devices of {config.path}")
    for column in ("kind", "driver", "status", "details"):
        table.add_column(column)
    for r in reports:
        details = ", ".join(f"{k} {v}" for k, v in r.details.items()) if r.ok else r.error
        table.add_row(r.kind, r.driver, "[green]ok[/]" if r.ok else "[red]FAILED[/]", details)
    console.print(table)
