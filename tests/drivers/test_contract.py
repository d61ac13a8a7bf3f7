"""The driver contract, written once against the interfaces and run on every implementation:
the sim drivers (PyBullet) and every real driver at its narrowest boundary (fakes of the vendor
library's objects, or loopback servers speaking the device's protocol)."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cell.config import load_config
from cell.hardware import build_drivers
from core import ExecutionOutcome, RGBDFrame
from core.errors import DriverError
from drivers.base import Arm, Camera, Driver, Gripper
from drivers.real.azure_kinect import AzureKinectCamera, AzureKinectParams
from drivers.real.realsense import RealSenseCamera, RealSenseParams
from drivers.real.replay import ReplayCamera, ReplayParams, write_frame, write_manifest
from drivers.real.robotiq import RobotiqGripper, RobotiqParams
from drivers.real.ur import UrArm, UrArmParams
from drivers.real.yumi import YumiArm, YumiArmParams, YumiGripper, YumiGripperParams
from motion.robots import robot_spec
from motion.trajectory import joint_move
from tests.conftest import UR5_SIM
from tests.drivers.real.egm_robot import FakeYumi, degrees, free_udp_port, install_rws
from tests.drivers.real.fake_cameras import ScriptedScene, install_pyk4a, install_realsense
from tests.drivers.real.fake_rtde import FakeUrRobot, install
from tests.drivers.real.robotiq_server import Fake2F85, RobotiqServer

Factory = Callable[[pytest.MonkeyPatch, Path], contextlib.AbstractAsyncContextManager[Any]]
HAND_EYE = {"hand_eye": {"xyz": [0.45, -0.25, 0.8], "rpy": [np.pi, 0.0, -np.pi / 2]}}


SIM_NEEDS = {"camera": ("world",), "arm": ("world",), "gripper": ("world", "arm")}
IDENTITY = ("driver", "host", "serial", "source", "device_id")  # describe() says which device it is


async def check_description(driver: Driver) -> None:
    """``describe()`` names the device (what ``cell doctor`` prints): non-empty text values, an
    identity among them, the configured host where the driver talks to one."""
    details = await driver.describe()
    assert details and all(isinstance(v, str) and v.strip() for v in details.values()), details
    assert details.keys() & set(IDENTITY), details
    host = getattr(getattr(driver, "params", None), "host", None)
    if host is not None:
        assert details["host"] == host
    if "driver" in details:
        assert details["driver"] == type(driver).__name__


@contextlib.asynccontextmanager
async def sim_part(kind: str) -> AsyncIterator[Driver]:
    """The sim cell's ``kind`` driver, not set up; the drivers it attaches to are."""
    drivers = build_drivers(load_config(UR5_SIM))
    needs = [
        d
        for d in drivers.all()
        if d.kind in {"camera": ("world",), "arm": ("world",), "gripper": ("world", "arm")}[kind]
    ]
    for driver in needs:
        await driver.setup()
    try:
        async with unset(getattr(drivers, kind)) as part:
            yield part
    finally:
        for driver in reversed(needs):
            await driver.shutdown()


@contextlib.asynccontextmanager
async def unset(driver: Driver) -> AsyncIterator[Driver]:
    """Yield a driver that the test sets up itself; always shut it down."""
    try:
        yield driver
    finally:
        await driver.shutdown()


# --- cameras ---------------------------------------------------------------------------------


def _realsense(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    install_realsense(mp, ScriptedScene())
    return unset(RealSenseCamera("rs", RealSenseParams.model_validate(HAND_EYE)))


def _azure(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    install_pyk4a(mp, ScriptedScene())
    return unset(AzureKinectCamera("k4a", AzureKinectParams.model_validate(HAND_EYE)))


def _replay(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    install_realsense(mp, ScriptedScene())

    @contextlib.asynccontextmanager
    async def made() -> AsyncIterator[Driver]:
        source = RealSenseCamera("rs", RealSenseParams.model_validate(HAND_EYE))
        await source.setup()
        for i in range(3):
            write_frame(tmp, i, await source.capture())
        await source.shutdown()
        write_manifest(tmp, 3, "realsense", "test")
        async with unset(ReplayCamera("replay", ReplayParams(path=str(tmp)), tmp)) as camera:
            yield camera

    return made()


CAMERAS: dict[str, Factory] = {
    "sim_kinect": lambda mp, tmp: sim_part("camera"),
    "realsense": _realsense,
    "azure_kinect": _azure,
    "replay": _replay,
}


@pytest.mark.parametrize("name", list(CAMERAS))
def test_camera_contract(name: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    async def run() -> None:
        async with CAMERAS[name](monkeypatch, tmp_path) as camera:
            assert isinstance(camera, Camera)
            with pytest.raises(DriverError):
                await camera.capture()  # before setup
            await camera.setup()
            first, second = await camera.capture(), await camera.capture()
            for frame in (first, second):
                check_frame(frame)
            assert second.seq == first.seq + 1 and second.timestamp >= first.timestamp
            await check_description(camera)
            await camera.shutdown()
            await camera.shutdown()  # idempotent
            assert not camera.ready

    asyncio.run(run())


def check_frame(frame: RGBDFrame) -> None:
    k = frame.intrinsics
    assert frame.rgb.shape == (k.height, k.width, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (k.height, k.width) and frame.depth.dtype == np.float32
    valid = frame.depth[np.isfinite(frame.depth)]
    assert valid.size > 0.5 * frame.depth.size and (valid > 0).all()  # invalid is NaN, never 0
    R = frame.T_world_camera[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert k.fx > 0 and 0 < k.cx < k.width and 0 < k.cy < k.height


# --- arms ------------------------------------------------------------------------------------


def _ur(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    install(mp, FakeUrRobot(q=list(robot_spec("ur5").observe)))
    return unset(UrArm("ur", UrArmParams(host="10.0.0.2", speed_scaling=1.0)))


def _yumi(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    axes, external = degrees(np.array(robot_spec("yumi").observe))
    robot = FakeYumi(port=free_udp_port(), robot_axes_deg=axes, external_deg=external).start()
    install_rws(mp, robot)

    @contextlib.asynccontextmanager
    async def made() -> AsyncIterator[Driver]:
        try:
            params = YumiArmParams(host="127.0.0.1", egm_port=robot.port, speed_scaling=1.0)
            async with unset(YumiArm("yumi", params)) as a:
                yield a
        finally:
            robot.close()

    return made()


ARMS: dict[str, Factory] = {
    "sim_arm": lambda mp, tmp: sim_part("arm"),
    "ur_rtde": _ur,
    "yumi_egm": _yumi,
}


@pytest.mark.parametrize("name", list(ARMS))
def test_arm_contract(name: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    async def run() -> None:
        async with ARMS[name](monkeypatch, tmp_path) as arm:
            assert isinstance(arm, Arm)
            await arm.setup()
            model = arm.model
            state = await arm.joint_state()
            assert state.names == model.joint_names and state.position.shape == (len(model.joint_names),)
            lim = model.limits
            assert (state.position >= lim.lower - 1e-6).all() and (state.position <= lim.upper + 1e-6).all()
            assert not arm.protective_stop
            goal = state.position + 0.05
            elsewhere = joint_move(state.position + 0.05, goal + 0.05, lim, model.joint_names, 0.004)
            with pytest.raises(DriverError):
                await arm.execute(elsewhere)  # does not start at the arm: refused
            np.testing.assert_allclose((await arm.joint_state()).position, state.position, atol=2e-3)
            move = joint_move(state.position, goal, lim, model.joint_names, 0.004)
            result = await arm.execute(move)
            assert result.outcome is ExecutionOutcome.COMPLETED
            np.testing.assert_allclose(result.final_state.position, goal, atol=0.01)
            await arm.stop()  # idle: harmless
            await check_description(arm)

    asyncio.run(run())


# --- grippers --------------------------------------------------------------------------------


def _robotiq(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    @contextlib.asynccontextmanager
    async def made() -> AsyncIterator[Driver]:
        async with (
            RobotiqServer(Fake2F85()) as port,
            unset(RobotiqGripper("robotiq", RobotiqParams(host="127.0.0.1", port=port, poll_s=0.005))) as g,
        ):
            yield g

    return made()


def _smartgripper(mp: pytest.MonkeyPatch, tmp: Path) -> contextlib.AbstractAsyncContextManager[Any]:
    robot = FakeYumi(port=free_udp_port())
    install_rws(mp, robot)
    return unset(YumiGripper("grip", YumiGripperParams(host="127.0.0.1", poll_s=0.001)))


GRIPPERS: dict[str, Factory] = {
    "sim_gripper": lambda mp, tmp: sim_part("gripper"),
    "robotiq_urcap": _robotiq,
    "yumi_smartgripper": _smartgripper,
}


@pytest.mark.parametrize("name", list(GRIPPERS))
def test_gripper_contract(name: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    async def run() -> None:
        async with GRIPPERS[name](monkeypatch, tmp_path) as gripper:
            assert isinstance(gripper, Gripper)
            await gripper.setup()
            await gripper.open(0.04)
            assert await gripper.width() == pytest.approx(0.04, abs=0.003)
            grip = await gripper.close(20.0)
            assert 0.0 <= grip.width <= 0.04 + 1e-6 and isinstance(grip.holding, bool)
            assert not grip.holding  # nothing between the fingers
            assert await gripper.width() == pytest.approx(grip.width, abs=0.002)
            await check_description(gripper)

    asyncio.run(run())


def test_every_registered_driver_is_covered_by_a_contract() -> None:
    from drivers.registry import available_drivers

    covered = {*CAMERAS, *ARMS, *GRIPPERS, "sim_world"}
    assert set(available_drivers()) <= covered
