"""Kinect-v1-like depth noise, from published figures (shared/FACTS.md section 2).

Applied in this order to a perfect z-depth image:
1. structured-light shadows: points the IR projector, offset by the baseline, cannot see;
2. invalid pixels at depth discontinuities (the sensor returns no reading across edges);
3. axial noise, Nguyen, Izadi and Lovell (3DIMPVT 2012):
   sigma_z(z, theta) = 0.0012 + 0.0019 (z - 0.4)^2 + (0.0001 / sqrt(z)) theta^2 / (pi/2 - theta)^2  [m]
   with theta the angle between the surface normal and the viewing ray;
4. disparity quantisation of libfreenect's raw-to-metres model,
   z = 1 / (-0.0030711 raw + 3.3309495), a step of about 0.00307 z^2 m;
5. random dropout, and readings outside the sensor's range.
Every part can be switched off and every rate changed from the config. Randomness comes from
the caller's generator only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import CameraIntrinsics
from core.params import StrictParams

DISPARITY_SLOPE = -0.0030711  # [1/m per raw unit], libfreenect glpclview.c
DISPARITY_OFFSET = 3.3309495  # [1/m]
MAX_THETA = np.deg2rad(80.0)  # the angle term diverges at grazing incidence; clip there


class KinectNoiseParams(StrictParams):
    enabled: bool = True
    axial: bool = True
    axial_base_m: float = Field(0.0012, ge=0.0)
    axial_quadratic_m: float = Field(0.0019, ge=0.0, description="coefficient of (z - offset)^2 [1/m]")
    axial_offset_m: float = Field(0.4, ge=0.0)
    angle_coefficient_m: float = Field(0.0001, ge=0.0)
    quantization: bool = True
    shadows: bool = True
    baseline_m: float = Field(0.075, description="projector offset along image +x [m]; negative for -x")
    edge_invalid: bool = True
    edge_jump_m: float = Field(0.025, gt=0.0, description="neighbour depth jump read as an edge [m]")
    dropout_rate: float = Field(0.002, ge=0.0, le=1.0)
    min_range_m: float = Field(0.5, ge=0.0)
    max_range_m: float = Field(4.5, gt=0.0)


def axial_sigma(
    z: npt.NDArray[np.float32], theta: npt.NDArray[np.float32] | float, params: KinectNoiseParams
) -> npt.NDArray[np.float32]:
    """Axial standard deviation [m] at depth ``z`` [m] and incidence angle ``theta`` [rad]."""
    theta = np.minimum(theta, MAX_THETA)
    angle = params.angle_coefficient_m / np.sqrt(z) * theta**2 / (np.pi / 2 - theta) ** 2
    return np.asarray(
        params.axial_base_m + params.axial_quadratic_m * (z - params.axial_offset_m) ** 2 + angle,
        dtype=np.float32,
    )


def quantize_depth(z: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """Round depth [m] to the nearest raw disparity level of a Kinect v1."""
    raw = np.round((1.0 / z - DISPARITY_OFFSET) / DISPARITY_SLOPE)
    return np.asarray(1.0 / (DISPARITY_SLOPE * raw + DISPARITY_OFFSET), dtype=np.float32)


def incidence_angle(z: npt.NDArray[np.float32], K: CameraIntrinsics) -> npt.NDArray[np.float32]:
    """Angle between the surface normal (from depth gradients) and the viewing ray [rad]."""
    dz_dv, dz_du = np.gradient(z)
    # Metric slope: one pixel spans z / f metres at depth z.
    gx = dz_du * (K.fx / z)
    gy = dz_dv * (K.fy / z)
    cos_theta = 1.0 / np.sqrt(1.0 + gx * gx + gy * gy)
    return np.arccos(np.clip(cos_theta, 0.0, 1.0)).astype(np.float32)


def projector_shadow(
    z: npt.NDArray[np.float32], K: CameraIntrinsics, baseline_m: float
) -> npt.NDArray[np.bool_]:
    """Pixels the projector cannot see.

    With the projector displaced by ``b`` along the image x axis, a point at column u and depth z
    appears in the projector at u_p = u - f b / z. Along a row, a point is occluded from the
    projector when a point further along the baseline lands at a smaller (for b > 0) projector
    column; a reverse running minimum finds those points in one pass per row.
    """
    u = np.arange(z.shape[1], dtype=np.float32)[None, :]
    if baseline_m < 0:
        z = z[:, ::-1]
    u_p = u - K.fx * abs(baseline_m) / z
    rev_min = np.minimum.accumulate(u_p[:, ::-1], axis=1)[:, ::-1]
    beyond = np.empty_like(rev_min)
    beyond[:, :-1] = rev_min[:, 1:]
    beyond[:, -1] = np.inf
    shadow = u_p > beyond + 0.5
    return shadow[:, ::-1] if baseline_m < 0 else shadow


def depth_edges(z: npt.NDArray[np.float32], jump_m: float) -> npt.NDArray[np.bool_]:
    """Pixels next to a neighbour whose depth differs by more than ``jump_m`` [m]."""
    edges = np.zeros(z.shape, dtype=bool)
    dx = np.abs(np.diff(z, axis=1)) > jump_m
    dy = np.abs(np.diff(z, axis=0)) > jump_m
    edges[:, 1:] |= dx
    edges[:, :-1] |= dx
    edges[1:, :] |= dy
    edges[:-1, :] |= dy
    return edges


def apply_kinect_noise(
    z_true: npt.NDArray[np.float32],
    K: CameraIntrinsics,
    params: KinectNoiseParams,
    rng: np.random.Generator,
) -> npt.NDArray[np.float32]:
    """Turn a perfect depth image (H, W) [m] into a Kinect-like one, NaN where invalid."""
    z = np.asarray(z_true, dtype=np.float32)
    if not params.enabled:
        return z.copy()
    invalid = ~np.isfinite(z)
    z = np.where(invalid, np.float32(params.max_range_m * 2), z)
    if params.shadows and params.baseline_m != 0.0:
        invalid |= projector_shadow(z, K, params.baseline_m)
    if params.edge_invalid:
        invalid |= depth_edges(z, params.edge_jump_m)
    if params.axial:
        sigma = axial_sigma(z, incidence_angle(z, K), params)
        z = z + sigma * rng.standard_normal(z.shape, dtype=np.float32)
    if params.quantization:
        z = quantize_depth(np.maximum(z, np.float32(0.05)))
    if params.dropout_rate > 0.0:
        invalid |= rng.random(z.shape, dtype=np.float32) < params.dropout_rate
    invalid |= (z < params.min_range_m) | (z > params.max_range_m)
    z[invalid] = np.nan
    return z
