"""Overhead Kinect-v1-like RGB-D camera rendered by PyBullet's TinyRenderer.

Intrinsics follow from the horizontal field of view with square pixels: fx = fy = (W / 2) /
tan(hfov / 2), principal point at the image centre. 640x480 at 57 degrees gives fx = 589.3 px and a
vertical field of view of 44.3 degrees (the Kinect v1's published figures are 57 x 43 degrees).
"""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import CameraIntrinsics, RGBDFrame
from core.errors import DriverError
from core.params import StrictParams
from core.transforms import T_from_xyz_rpy
from drivers.base import Camera
from drivers.registry import DriverContext
from drivers.sim.bullet import p
from drivers.sim.noise import KinectNoiseParams, apply_kinect_noise
from drivers.sim.world import SimWorld, sim_world_of

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]


class PoseParams(StrictParams):
    """A pose as translation [m] and fixed-axis roll, pitch, yaw [rad]."""

    xyz: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)


class CalibrationErrorParams(StrictParams):
    """Offset between the camera's true pose and the calibrated pose it reports.

    The image is rendered from ``T_world_camera @ T(error)`` while frames carry the nominal
    ``T_world_camera``, as a slightly wrong hand-eye calibration would.
    """

    translation_m: Vec3 = (0.0, 0.0, 0.0)
    rotation_rad: Vec3 = (0.0, 0.0, 0.0)


class SimKinectParams(StrictParams):
    width: int = Field(640, ge=16, le=4096)
    height: int = Field(480, ge=16, le=4096)
    horizontal_fov_deg: float = Field(57.0, gt=1.0, lt=170.0)
    pose: PoseParams = Field(description="optical frame (x right, y down, z forward) in the world")
    near_m: float = Field(0.05, gt=0.0)
    far_m: float = Field(6.0, gt=0.0)
    noise: KinectNoiseParams = KinectNoiseParams()
    calibration_error: CalibrationErrorParams = CalibrationErrorParams()
    seed: int = Field(0, description="noise seed; reseed() sets it per scene")

    def T_world_camera(self) -> npt.NDArray[np.float64]:
        """The calibrated (nominal) pose of the optical frame."""
        return T_from_xyz_rpy(self.pose.xyz, self.pose.rpy)

    def declared_intrinsics(self) -> CameraIntrinsics:
        return intrinsics_from_fov(self.width, self.height, self.horizontal_fov_deg)


def intrinsics_from_fov(width: int, height: int, horizontal_fov_deg: float) -> CameraIntrinsics:
    """Ideal pinhole intrinsics with square pixels and a centred principal point."""
    f = (width / 2.0) / math.tan(math.radians(horizontal_fov_deg) / 2.0)
    return CameraIntrinsics(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)


class SimKinectCamera(Camera):
    """Renders the :class:`SimWorld` from the configured pose and applies Kinect noise."""

    Params: ClassVar[type[StrictParams]] = SimKinectParams

    def __init__(self, name: str, params: SimKinectParams, world: SimWorld) -> None:
        super().__init__(name)
        self.params = params
        self.world = world
        self.intrinsics = intrinsics_from_fov(params.width, params.height, params.horizontal_fov_deg)
        self.T_world_camera = T_from_xyz_rpy(params.pose.xyz, params.pose.rpy)
        err = params.calibration_error
        self.T_world_camera_true = self.T_world_camera @ T_from_xyz_rpy(err.translation_m, err.rotation_rad)
        self._rng = np.random.default_rng(params.seed)
        self._seq = 0
        self.last_segmentation: npt.NDArray[np.int32] | None = None  # ground truth: tests and pictures only
        self._view = self._view_matrix(self.T_world_camera_true)
        vfov = 2.0 * math.degrees(math.atan((params.height / 2.0) / self.intrinsics.fy))
        self._projection = p.computeProjectionMatrixFOV(
            vfov, params.width / params.height, params.near_m, params.far_m
        )

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> SimKinectCamera:
        return cls(name, params, sim_world_of(context, "camera", name))

    @staticmethod
    def _view_matrix(T: npt.NDArray[np.float64]) -> Any:
        eye = T[:3, 3]
        forward = T[:3, 2]
        up = -T[:3, 1]
        return p.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), up.tolist())

    def reseed(self, seed: int) -> None:
        """Restart the noise sequence (one seed per scene keeps scenes repeatable)."""
        self._rng = np.random.default_rng(seed)
        self._seq = 0

    async def _connect(self) -> None:
        if not self.world.ready:
            raise DriverError(self.name, "the sim world must be set up before its camera")

    async def _disconnect(self) -> None:
        return None

    def render(
        self,
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32], npt.NDArray[np.int32]]:
        """Noise-free RGB (H, W, 3), depth (H, W) [m] and body-id segmentation (H, W)."""
        w, h = self.params.width, self.params.height
        _, _, rgba, depth_buffer, seg = p.getCameraImage(
            w,
            h,
            self._view,
            self._projection,
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=self.world.client,
        )
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3])
        d = np.asarray(depth_buffer, dtype=np.float32).reshape(h, w)
        near, far = self.params.near_m, self.params.far_m
        z = (far * near / (far - (far - near) * d)).astype(np.float32)
        z[d >= 1.0] = np.nan
        return rgb, z, np.asarray(seg, dtype=np.int32).reshape(h, w)

    async def _capture(self) -> RGBDFrame:
        rgb, z, seg = self.render()
        self.last_segmentation = seg
        depth = apply_kinect_noise(z, self.intrinsics, self.params.noise, self._rng)
        frame = RGBDFrame(rgb, depth, self.intrinsics, self.T_world_camera.copy(), self.world.now, self._seq)
        self._seq += 1
        return frame
