"""RealSense and Azure Kinect drivers against fakes of pyrealsense2's and pyk4a's objects."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest

from core import RGBDFrame
from core.errors import DriverError
from drivers.base import Camera
from drivers.real.azure_kinect import AzureKinectCamera, AzureKinectParams
from drivers.real.realsense import RealSenseCamera, RealSenseParams
from drivers.real.replay import ReplayCamera, ReplayParams
from tests.drivers.real.fake_cameras import ScriptedScene, install_pyk4a, install_realsense

POSE = {
    "hand_eye": {"xyz": [0.45, -0.25, 0.8], "rpy": [3.14159, 0.0, 0.0]},
    "robot_base": {"xyz": [0.1, 0.0, 0.0]},
}


def grab(camera: Camera, n: int = 1) -> list[RGBDFrame]:
    async def run() -> list[RGBDFrame]:
        await camera.setup()
        try:
            return [await camera.capture() for _ in range(n)]
        finally:
            await camera.shutdown()

    return asyncio.run(run())


@pytest.mark.parametrize("make", ["realsense", "azure_kinect"])
def test_depth_in_metres_nan_where_missing_colour_as_rgb_pose_from_hand_eye(
    make: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = ScriptedScene()
    if make == "realsense":
        install_realsense(monkeypatch, scene)
        camera: Camera = RealSenseCamera("rs", RealSenseParams.model_validate(POSE))
    else:
        install_pyk4a(monkeypatch, scene)
        camera = AzureKinectCamera("k4a", AzureKinectParams.model_validate(POSE))
    (frame,) = grab(camera)
    assert np.isnan(frame.depth[:5, :5]).all()
    assert frame.depth[40, 60] == pytest.approx(0.8) and frame.depth[25, 30] == pytest.approx(0.7)
    assert tuple(frame.rgb[40, 60]) == (200, 90, 30)  # RGB order whatever the device sends
    assert frame.T_world_camera[:3, 3] == pytest.approx([0.55, -0.25, 0.8])  # base + hand-eye
    assert not scene.started  # shut down


def test_realsense_intrinsics_come_from_the_colour_profile(monkeypatch: pytest.MonkeyPatch) -> None:
    install_realsense(monkeypatch, ScriptedScene())
    (frame,) = grab(RealSenseCamera("rs", RealSenseParams.model_validate(POSE)))
    k = frame.intrinsics
    assert (k.fx, k.fy, k.cx, k.cy) == (60.0, 60.5, 31.5, 23.5)
    assert k.distortion == (0.01, -0.002, 0.0, 0.0, 0.0)


def test_a_camera_that_stops_sending_is_a_driver_error(monkeypatch: pytest.MonkeyPatch) -> None:
    install_realsense(monkeypatch, ScriptedScene(fail_after=1))
    with pytest.raises(DriverError, match="no frame within"):
        grab(RealSenseCamera("rs", RealSenseParams.model_validate(POSE)), n=2)


def test_a_bag_plays_through_the_realsense_pipeline(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    scene = ScriptedScene()
    install_realsense(monkeypatch, scene)
    bag = tmp_path / "bin.bag"
    bag.write_bytes(b"recorded")
    params = ReplayParams.model_validate({"path": str(bag), **POSE})
    frames = grab(ReplayCamera("replay", params, bag), n=2)
    assert scene.bag == str(bag) and [f.seq for f in frames] == [0, 1]
    assert frames[0].depth[40, 60] == pytest.approx(0.8)
