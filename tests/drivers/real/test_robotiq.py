"""The Robotiq driver against a loopback server speaking the URCap socket protocol."""

from __future__ import annotations

import asyncio

import pytest

from core.errors import DriverError
from drivers.real.robotiq import RobotiqGripper, RobotiqParams
from tests.drivers.real.robotiq_server import Fake2F85, RobotiqServer


def gripper(port: int) -> RobotiqGripper:
    return RobotiqGripper("robotiq", RobotiqParams(host="127.0.0.1", port=port, poll_s=0.005))


def test_activates_then_closes_on_an_object_and_reports_it_held() -> None:
    fake = Fake2F85(object_counts=115)  # an object about half the stroke wide

    async def run() -> tuple[float, bool, float, float]:
        async with RobotiqServer(fake) as port:
            g = gripper(port)
            await g.setup()
            try:
                await g.open(0.085)
                opened = await g.width()
                grip = await g.close(60.0)
                return opened, grip.holding, grip.width, fake.force
            finally:
                await g.shutdown()

    opened, holding, width, force = asyncio.run(run())
    assert fake.sta == 3 and "ACT=1" in fake.log
    assert opened == pytest.approx(0.085)
    assert holding and width == pytest.approx(0.085 * (1 - 115 / 230), abs=0.001)
    assert force == round(255 * (60 - 20) / (235 - 20))


def test_closing_on_nothing_meets_the_fingers_and_is_not_holding() -> None:
    async def run() -> tuple[bool, float]:
        async with RobotiqServer(Fake2F85()) as port:
            g = gripper(port)
            await g.setup()
            try:
                grip = await g.close(40.0)
                return grip.holding, grip.width
            finally:
                await g.shutdown()

    holding, width = asyncio.run(run())
    assert not holding and width == pytest.approx(0.0, abs=1e-6)


def test_probe_mode_connects_without_activating() -> None:
    fake = Fake2F85()

    async def run() -> dict[str, str]:
        async with RobotiqServer(fake) as port:
            g = gripper(port)
            g.probe = True
            await g.setup()
            try:
                return await g.describe()
            finally:
                await g.shutdown()

    details = asyncio.run(run())
    assert fake.act == 0 and "STA 0" in details["status"]


def test_a_dropped_connection_is_a_driver_error() -> None:
    fake = Fake2F85(drop_after_requests=12)

    async def run() -> None:
        async with RobotiqServer(fake) as port:
            g = gripper(port)
            await g.setup()
            try:
                for _ in range(20):
                    await g.width()
            finally:
                await g.shutdown()

    with pytest.raises(DriverError, match=r"closed|lost"):
        asyncio.run(run())


def test_nothing_listening_is_a_clear_error() -> None:
    async def run() -> None:
        async with RobotiqServer(Fake2F85()) as port:
            pass
        await gripper(port).setup()

    with pytest.raises(DriverError, match=r"cannot reach the Robotiq URCap at 127\.0\.0\.1"):
        asyncio.run(run())
