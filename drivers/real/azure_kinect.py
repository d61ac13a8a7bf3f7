"""Azure Kinect DK through ``pyk4a`` (``pickcell[kinect]``; needs Microsoft's Azure Kinect SDK).

The device's depth is transformed into the colour camera by the SDK (``transformed_depth``,
millimetres, 0 = no reading). The colour camera's factory calibration uses the 8-coefficient
rational model, which :class:`CameraIntrinsics` (5 coefficients) cannot carry, so both images are
rectified once per frame with OpenCV to the ideal pinhole camera ``K`` of the calibration: frames
carry ``K`` and zero distortion, and perception's deprojection is exact.
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar, Literal

import cv2
import numpy as np
from pydantic import Field

from core import CameraIntrinsics, RGBDFrame
from core.errors import DriverError
from core.params import StrictParams
from drivers.base import Camera
from drivers.real.arm_guard import SerialWorker
from drivers.real.clock import arrival_stamp
from drivers.real.hand_eye import HandEyeParams, depth_to_metres
from drivers.registry import DriverContext
from drivers.vendor import VendorModule

log = logging.getLogger(__name__)
PYK4A = VendorModule("pyk4a", "kinect")
RESOLUTIONS = {"720p": "RES_720P", "1080p": "RES_1080P", "1440p": "RES_1440P", "1536p": "RES_1536P"}
DEPTH_MODES = {"nfov_unbinned": "NFOV_UNBINNED", "nfov_2x2": "NFOV_2X2BINNED", "wfov_2x2": "WFOV_2X2BINNED"}


class AzureKinectParams(HandEyeParams):
    device_id: int = Field(0, ge=0)
    color_resolution: Literal["720p", "1080p", "1440p", "1536p"] = "720p"
    depth_mode: Literal["nfov_unbinned", "nfov_2x2", "wfov_2x2"] = "nfov_unbinned"
    fps: Literal[5, 15, 30] = 30
    frame_timeout_s: float = Field(2.0, gt=0.0)


class AzureKinectCamera(Camera):
    Params: ClassVar[type[StrictParams]] = AzureKinectParams
    vendor_modules: ClassVar[tuple[VendorModule, ...]] = (PYK4A,)

    def __init__(self, name: str, params: AzureKinectParams) -> None:
        super().__init__(name)
        self.params = params
        self.T_world_camera = params.T_world_camera()
        self._k4a: Any = None
        self._maps: tuple[np.ndarray, np.ndarray] | None = None
        self._intrinsics: CameraIntrinsics | None = None
        self._worker: SerialWorker | None = None
        self.seq = 0

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> AzureKinectCamera:
        return cls(name, params)

    async def _connect(self) -> None:
        k4a_mod = PYK4A.load(self.name)
        self._worker = SerialWorker(self.name)
        p = self.params

        def start() -> None:
            config = k4a_mod.Config(
                color_resolution=getattr(k4a_mod.ColorResolution, RESOLUTIONS[p.color_resolution]),
                depth_mode=getattr(k4a_mod.DepthMode, DEPTH_MODES[p.depth_mode]),
                camera_fps=getattr(k4a_mod.FPS, f"FPS_{p.fps}"),
                synchronized_images_only=True,
            )
            self._k4a = k4a_mod.PyK4A(config=config, device_id=p.device_id)
            self._k4a.start()
            calibration = self._k4a.calibration
            K = np.asarray(calibration.get_camera_matrix(k4a_mod.CalibrationType.COLOR), dtype=float)
            dist = np.asarray(
                calibration.get_distortion_coefficients(k4a_mod.CalibrationType.COLOR), dtype=float
            )
            capture = self._k4a.get_capture()
            h, w = capture.color.shape[:2]
            self._maps = cv2.initUndistortRectifyMap(K, dist, None, K, (w, h), cv2.CV_32FC1)
            self._intrinsics = CameraIntrinsics(w, h, K[0, 0], K[1, 1], K[0, 2], K[1, 2])

        try:
            await self._worker.call(start)
        except Exception as exc:  # pyk4a raises its own K4AException (and OSError without the SDK)
            raise DriverError(self.name, f"cannot start the Azure Kinect {p.device_id}: {exc}") from None

    async def _disconnect(self) -> None:
        if self._worker is not None:
            await self._worker.finish(self._k4a.stop if self._k4a is not None else None)
        self._k4a = self._worker = None

    async def describe(self) -> dict[str, str]:
        return {
            "device_id": str(self.params.device_id),
            "serial": str(getattr(self._k4a, "serial", "")),
            "mode": f"{self.params.color_resolution} colour, {self.params.depth_mode} depth",
            "fps": str(self.params.fps),
        }

    def _grab(self) -> tuple[np.ndarray, np.ndarray, float]:
        try:
            capture = self._k4a.get_capture(timeout=int(1000 * self.params.frame_timeout_s))
        except Exception as exc:
            raise DriverError(
                self.name, f"no capture within {self.params.frame_timeout_s} s: {exc}"
            ) from None
        if capture.color is None or capture.transformed_depth is None:
            raise DriverError(self.name, "a capture without colour or depth")
        assert self._maps is not None
        map_x, map_y = self._maps
        bgr = cv2.remap(np.ascontiguousarray(capture.color[:, :, :3]), map_x, map_y, cv2.INTER_LINEAR)
        # Nearest neighbour: blending depths across an edge would invent surfaces.
        raw = np.asarray(
            cv2.remap(capture.transformed_depth, map_x, map_y, cv2.INTER_NEAREST), dtype=np.uint16
        )
        # The device's timestamps run on its own clock: the frame is stamped on arrival.
        return bgr[:, :, ::-1].copy(), depth_to_metres(raw, 0.001), arrival_stamp()

    async def _capture(self) -> RGBDFrame:
        assert self._worker is not None and self._intrinsics is not None
        rgb, depth, stamp = await self._worker.call(self._grab)
        frame = RGBDFrame(rgb, depth, self._intrinsics, self.T_world_camera, stamp, self.seq)
        self.seq += 1
        return frame
