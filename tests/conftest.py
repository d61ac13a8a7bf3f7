"""Shared fixtures: paths and a connected sim world built from the default config."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from cell.config import load_config
from cell.hardware import CellDrivers, build_drivers

REPO = Path(__file__).resolve().parents[1]
UR5_SIM = REPO / "configs" / "ur5_sim.yaml"


def free_port() -> int:
    """A TCP port free on 127.0.0.1 just now (the OS's pick)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture
def sim_cell() -> Iterator[CellDrivers]:
    """Drivers of configs/ur5_sim.yaml, set up (PyBullet DIRECT) and shut down after the test."""
    drivers = build_drivers(load_config(UR5_SIM))

    async def setup() -> None:
        for d in drivers.all():
            await d.setup()

    async def teardown() -> None:
        for d in reversed(drivers.all()):
            await d.shutdown()

    asyncio.run(setup())
    yield drivers
    asyncio.run(teardown())
