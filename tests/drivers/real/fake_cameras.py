"""Fakes of pyrealsense2's and pyk4a's own objects, for the camera drivers without a device.

Each serves scripted frames through the vendor's object model: pyrealsense2's pipeline, config,
align, frameset and video frames (raw z16 depth in device units, the depth scale from the depth
sensor, intrinsics from the colour profile), and pyk4a's PyK4A, Config, capture and calibration.
"""

from __future__ import annotations

import sys
import types
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
import pytest

W, H = 64, 48


@dataclass
class ScriptedScene:
    """Raw device data: colour (H, W, 3) and depth in device units (0 = no reading)."""

    rgb: np.ndarray = field(default_factory=lambda: np.full((H, W, 3), (200, 90, 30), np.uint8))
    depth_units: np.ndarray = field(default_factory=lambda: np.full((H, W), 800, np.uint16))
    depth_scale: float = 0.001
    fail_after: int | None = None
    frames: int = 0
    started: bool = False
    bag: str | None = None

    def __post_init__(self) -> None:
        self.depth_units[:5, :5] = 0  # a corner with no reading
        self.depth_units[20:30, 20:40] = 700  # a box 10 cm high


def install_realsense(monkeypatch: pytest.MonkeyPatch, scene: ScriptedScene) -> None:
    rs = types.ModuleType("pyrealsense2")

    class stream(Enum):  # noqa: N801 - pyrealsense2's names
        depth = 1
        color = 2

    class format(Enum):  # noqa: N801
        z16 = 1
        rgb8 = 2
        bgr8 = 3
        bgra8 = 4

    class camera_info(Enum):  # noqa: N801
        serial_number = 1
        firmware_version = 2

    class intrinsics:  # noqa: N801
        width, height, fx, fy, ppx, ppy = W, H, 60.0, 60.5, 31.5, 23.5
        coeffs = (0.01, -0.002, 0.0, 0.0, 0.0)

    class _Profile:
        def as_video_stream_profile(self) -> _Profile:
            return self

        def get_intrinsics(self) -> intrinsics:
            return intrinsics()

        def format(self) -> format:
            return format.rgb8

    class _Frame:
        def __init__(self, data: np.ndarray) -> None:
            self.data, self.profile = data, _Profile()

        def get_data(self) -> np.ndarray:
            return self.data

        def __bool__(self) -> bool:
            return True

    class _FrameSet:
        def get_depth_frame(self) -> _Frame:
            return _Frame(scene.depth_units.copy())

        def get_color_frame(self) -> _Frame:
            return _Frame(scene.rgb.copy())

        def get_timestamp(self) -> float:
            return 1000.0 * scene.frames / 30.0  # [ms]

        def get_frame_timestamp_domain(self) -> str:
            return "timestamp_domain.hardware_clock"  # the camera's own clock, as by default

    class config:  # noqa: N801
        def __init__(self) -> None:
            self.streams: list[Any] = []

        def enable_device(self, serial: str) -> None: ...

        def enable_device_from_file(self, path: str, repeat_playback: bool = True) -> None:
            scene.bag = path

        def enable_stream(self, *args: Any) -> None:
            self.streams.append(args)

    class _Sensor:
        def get_depth_scale(self) -> float:
            return scene.depth_scale

    class _Playback:
        def set_real_time(self, real_time: bool) -> None: ...

    class _Device:
        def first_depth_sensor(self) -> _Sensor:
            return _Sensor()

        def get_info(self, info: camera_info) -> str:
            return {camera_info.serial_number: "f1230450", camera_info.firmware_version: "5.15.1"}[info]

        def as_playback(self) -> _Playback:
            return _Playback()

    class _PipelineProfile:
        def get_device(self) -> _Device:
            return _Device()

    class pipeline:  # noqa: N801
        def start(self, cfg: config) -> _PipelineProfile:
            scene.started = True
            return _PipelineProfile()

        def stop(self) -> None:
            scene.started = False

        def wait_for_frames(self, timeout_ms: int = 5000) -> _FrameSet:
            if scene.fail_after is not None and scene.frames >= scene.fail_after:
                raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
            scene.frames += 1
            return _FrameSet()

    class align:  # noqa: N801
        def __init__(self, to: stream) -> None: ...

        def process(self, frames: _FrameSet) -> _FrameSet:
            return frames

    for obj in (stream, format, camera_info, intrinsics, config, pipeline, align):
        setattr(rs, obj.__name__, obj)
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)


def install_pyk4a(monkeypatch: pytest.MonkeyPatch, scene: ScriptedScene) -> None:
    k4a = types.ModuleType("pyk4a")

    class ColorResolution(Enum):
        RES_720P = 1
        RES_1080P = 2
        RES_1440P = 3
        RES_1536P = 4

    class DepthMode(Enum):
        NFOV_UNBINNED = 1
        NFOV_2X2BINNED = 2
        WFOV_2X2BINNED = 3

    class FPS(Enum):
        FPS_5 = 5
        FPS_15 = 15
        FPS_30 = 30

    class CalibrationType(Enum):
        DEPTH = 0
        COLOR = 1

    class Config:
        def __init__(self, **kwargs: Any) -> None:
            self.kwargs = kwargs

    class _Calibration:
        def get_camera_matrix(self, which: CalibrationType) -> np.ndarray:
            return np.array([[60.0, 0.0, 31.5], [0.0, 60.0, 23.5], [0.0, 0.0, 1.0]])

        def get_distortion_coefficients(self, which: CalibrationType) -> np.ndarray:
            return np.zeros(8)  # rectification is then the identity: pixels stay where they are

    class _Capture:
        def __init__(self) -> None:
            bgra = np.zeros((H, W, 4), np.uint8)
            bgra[:, :, :3] = scene.rgb[:, :, ::-1]
            self.color = bgra
            self.transformed_depth = scene.depth_units.copy()  # millimetres
            self.color_timestamp_usec = 33_333 * scene.frames

    class PyK4A:
        def __init__(self, config: Config | None = None, device_id: int = 0) -> None:
            self.config, self.serial = config, "000123456712"
            self.calibration = _Calibration()

        def start(self) -> None:
            scene.started = True

        def stop(self) -> None:
            scene.started = False

        def get_capture(self, timeout: int = -1) -> _Capture:
            if scene.fail_after is not None and scene.frames >= scene.fail_after:
                raise RuntimeError("K4A_WAIT_RESULT_TIMEOUT")
            scene.frames += 1
            return _Capture()

    for obj in (ColorResolution, DepthMode, FPS, CalibrationType, Config, PyK4A):
        setattr(k4a, obj.__name__, obj)
    monkeypatch.setitem(sys.modules, "pyk4a", k4a)
