"""Intel RealSense D400-series camera through ``pyrealsense2`` (``pickcell[realsense]``).

Depth is aligned to colour by the SDK (``rs.align``), converted to metres with the device's depth
scale, and pixels without a reading (0) become NaN. Intrinsics come from the colour stream's
profile; the SDK's Brown-Conrady coefficients are OpenCV's (k1, k2, p1, p2, k3) order. With
``bag`` set, the same driver plays a recorded ``.bag`` file instead of a device (used by the
``replay`` driver), as fast as frames are asked for.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from core import CameraIntrinsics, RGBDFrame
from core.errors import DriverError
from core.params import StrictParams
from drivers.base import Camera
from drivers.real.arm_guard import SerialWorker
from drivers.real.clock import arrival_stamp, from_wall_clock
from drivers.real.hand_eye import HandEyeParams, depth_to_metres
from drivers.registry import DriverContext
from drivers.vendor import VendorModule

log = logging.getLogger(__name__)
PYREALSENSE2 = VendorModule("pyrealsense2", "realsense")


class RealSenseParams(HandEyeParams):
    serial: str | None = Field(None, description="device serial; default: the first one found")
    width: int = Field(640, ge=16, le=1920)
    height: int = Field(480, ge=16, le=1080)
    fps: int = Field(30, ge=1, le=90)
    frame_timeout_s: float = Field(2.0, gt=0.0)
    bag: str | None = Field(None, description="play this .bag recording instead of a device")


def intrinsics_from_rs(intr: Any) -> CameraIntrinsics:
    """``rs.intrinsics`` -> :class:`CameraIntrinsics` (coefficients are OpenCV-ordered)."""
    c = [float(v) for v in list(intr.coeffs)[:5]] + [0.0] * 5
    return CameraIntrinsics(
        int(intr.width),
        int(intr.height),
        float(intr.fx),
        float(intr.fy),
        float(intr.ppx),
        float(intr.ppy),
        (c[0], c[1], c[2], c[3], c[4]),
    )


class RealSenseCamera(Camera):
    Params: ClassVar[type[StrictParams]] = RealSenseParams
    vendor_modules: ClassVar[tuple[VendorModule, ...]] = (PYREALSENSE2,)

    def __init__(self, name: str, params: RealSenseParams, base_dir: Path | None = None) -> None:
        super().__init__(name)
        self.params = params
        self.bag = None if params.bag is None else (base_dir or Path.cwd()) / params.bag
        self.T_world_camera = params.T_world_camera()
        self._rs: Any = None
        self._pipeline: Any = None
        self._align: Any = None
        self._depth_scale = 0.001
        self._serial = ""
        self._firmware = ""
        self._worker: SerialWorker | None = None
        self.seq = 0

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> RealSenseCamera:
        base = context.config_file.parent if context.config_file is not None else None
        return cls(name, params, base)

    async def _connect(self) -> None:
        rs = self._rs = PYREALSENSE2.load(self.name)
        self._worker = SerialWorker(self.name)
        p = self.params

        def start() -> None:
            config = rs.config()
            if self.bag is not None:
                if not self.bag.is_file():
                    raise DriverError(self.name, f"no such recording: {self.bag}")
                config.enable_device_from_file(str(self.bag), repeat_playback=False)
            else:
                if p.serial:
                    config.enable_device(p.serial)
                config.enable_stream(rs.stream.depth, p.width, p.height, rs.format.z16, p.fps)
                config.enable_stream(rs.stream.color, p.width, p.height, rs.format.rgb8, p.fps)
            self._pipeline = rs.pipeline()
            profile = self._pipeline.start(config)
            device = profile.get_device()
            if self.bag is not None:
                device.as_playback().set_real_time(False)  # every frame, as fast as asked
            self._depth_scale = float(device.first_depth_sensor().get_depth_scale())
            self._serial = str(device.get_info(rs.camera_info.serial_number))
            self._firmware = str(device.get_info(rs.camera_info.firmware_version))
            self._align = rs.align(rs.stream.color)

        try:
            await self._worker.call(start)
        except RuntimeError as exc:  # pyrealsense2 raises RuntimeError for absent devices and bad bags
            raise DriverError(self.name, f"cannot start the RealSense: {exc}") from None

    async def _disconnect(self) -> None:
        if self._worker is not None:
            await self._worker.finish(self._pipeline.stop if self._pipeline is not None else None)
        self._pipeline = self._worker = None

    async def describe(self) -> dict[str, str]:
        source = f"recording {self.bag}" if self.bag is not None else "device"
        return {
            "source": source,
            "serial": self._serial,
            "firmware": self._firmware,
            "depth_scale_m": f"{self._depth_scale:g}",
        }

    def _grab(self) -> tuple[np.ndarray, np.ndarray, CameraIntrinsics, float]:
        try:
            frames = self._pipeline.wait_for_frames(int(1000 * self.params.frame_timeout_s))
        except RuntimeError as exc:
            raise DriverError(self.name, f"no frame within {self.params.frame_timeout_s} s: {exc}") from None
        aligned = self._align.process(frames)
        depth, color = aligned.get_depth_frame(), aligned.get_color_frame()
        if not depth or not color:
            raise DriverError(self.name, "a frame set without depth or colour")
        intrinsics = intrinsics_from_rs(color.profile.as_video_stream_profile().get_intrinsics())
        rgb = np.asanyarray(color.get_data())
        fmt = color.profile.format()
        if fmt in (self._rs.format.bgr8, self._rs.format.bgra8):  # recordings may hold BGR
            rgb = rgb[:, :, 2::-1]
        elif rgb.ndim == 3 and rgb.shape[2] == 4:
            rgb = rgb[:, :, :3]
        raw = np.asanyarray(depth.get_data())
        domain = str(frames.get_frame_timestamp_domain())
        wall = "system_time" in domain or "global_time" in domain  # the host's wall clock [ms]
        stamp = from_wall_clock(float(frames.get_timestamp()) / 1000.0) if wall else arrival_stamp()
        return (
            np.ascontiguousarray(rgb, dtype=np.uint8),
            depth_to_metres(raw, self._depth_scale),
            intrinsics,
            stamp,
        )

    async def _capture(self) -> RGBDFrame:
        assert self._worker is not None
        rgb, depth, intrinsics, stamp = await self._worker.call(self._grab)
        frame = RGBDFrame(rgb, depth, intrinsics, self.T_world_camera, stamp, self.seq)
        self.seq += 1
        return frame
