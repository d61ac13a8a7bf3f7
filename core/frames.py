"""Camera data: pinhole intrinsics and registered RGB-D frames.

Units are SI. Camera data uses the optical frame convention: x right, y down, z forward along the
optical axis; ``T_world_camera`` maps optical-frame coordinates to the world (REP-103, z up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics with Brown-Conrady distortion, in pixels.

    Pixel coordinates are continuous with the centre of pixel (u, v) at (u, v); for an ideal
    640x480 camera centred on its axis that puts the principal point at (319.5, 239.5).

    Attributes:
        width, height: Image size [px].
        fx, fy: Focal lengths [px].
        cx, cy: Principal point [px].
        distortion: (k1, k2, p1, p2, k3), OpenCV's order; zeros for an ideal camera.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def K(self) -> FloatArray:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def is_distorted(self) -> bool:
        return any(c != 0.0 for c in self.distortion)


@dataclass(frozen=True)
class RGBDFrame:
    """One registered colour + depth image.

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth: (H, W) float32 depth along the optical axis [m]; NaN where invalid.
        intrinsics: Intrinsics of both images (depth is registered to colour).
        T_world_camera: (4, 4) pose of the camera's optical frame in the world, as calibrated
            (on hardware the hand-eye result; in sim the nominal pose, which may differ from the
            true one when a calibration error is configured).
        timestamp: Capture time on the driver's clock [s].
        seq: Frame sequence number, starting at 0 for each camera.
    """

    rgb: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32]
    intrinsics: CameraIntrinsics
    T_world_camera: FloatArray
    timestamp: float
    seq: int

    def __post_init__(self) -> None:
        h, w = self.intrinsics.height, self.intrinsics.width
        if self.rgb.shape != (h, w, 3) or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be ({h}, {w}, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}")
        if self.depth.shape != (h, w) or self.depth.dtype != np.float32:
            raise ValueError(f"depth must be ({h}, {w}) float32, got {self.depth.shape} {self.depth.dtype}")
        if self.T_world_camera.shape != (4, 4):
            raise ValueError(f"T_world_camera must be 4x4, got {self.T_world_camera.shape}")

    @property
    def valid(self) -> npt.NDArray[np.bool_]:
        """(H, W) mask of pixels with a depth reading."""
        return np.isfinite(self.depth)
