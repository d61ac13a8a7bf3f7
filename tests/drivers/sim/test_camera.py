"""The sim Kinect: intrinsics from the field of view, depth accuracy and noise against the model."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from drivers.registry import DriverContext
from drivers.sim import SimKinectCamera, SimKinectParams, SimWorld
from drivers.sim.bullet import p
from drivers.sim.noise import KinectNoiseParams, axial_sigma, projector_shadow
from drivers.sim.world import SimWorldParams

PLANE_TOP_Z = 0.3
CAMERA_Z = 1.0
DISTANCE = CAMERA_Z - PLANE_TOP_Z
DOWN = (math.pi, 0.0, -math.pi / 2)


def plane_world() -> SimWorld:
    """The default cell with a large flat slab on top, so the camera sees one plane."""
    world = SimWorld("world", SimWorldParams())
    world.connect()
    half = (0.8, 0.8, 0.01)
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=world.client)
    p.createMultiBody(0, col, -1, (0.3, 0.0, PLANE_TOP_Z - half[2]), physicsClientId=world.client)
    return world


def camera(world: SimWorld, **noise: object) -> SimKinectCamera:
    params = SimKinectParams.model_validate(
        {"pose": {"xyz": (0.3, 0.0, CAMERA_Z), "rpy": DOWN}, "noise": noise, "seed": 4}
    )
    cam = SimKinectCamera.from_params("camera", params, DriverContext(world=world))
    asyncio.run(cam.setup())
    return cam


def test_intrinsics_follow_the_field_of_view() -> None:
    cam = camera(plane_world())
    K = cam.intrinsics
    assert K.fx == pytest.approx(320 / math.tan(math.radians(28.5)))
    assert K.fy == K.fx
    assert (K.cx, K.cy) == (319.5, 239.5)


def test_noise_free_depth_is_exact() -> None:
    cam = camera(plane_world(), enabled=False)
    frame = asyncio.run(cam.capture())
    assert frame.depth.shape == (480, 640)
    assert np.all(np.isfinite(frame.depth))
    np.testing.assert_allclose(frame.depth, DISTANCE, atol=2e-5)


def test_plane_depth_error_and_spread_match_the_model() -> None:
    cam = camera(plane_world(), dropout_rate=0.0)
    depth = asyncio.run(cam.capture()).depth[100:380, 120:520]
    values = depth[np.isfinite(depth)]
    sigma = float(axial_sigma(np.float32(DISTANCE), 0.0, KinectNoiseParams()))
    step = 0.0030711 * DISTANCE**2
    expected_std = math.sqrt(sigma**2 + step**2 / 12)
    assert abs(values.mean() - DISTANCE) < 1e-4
    assert values.std() == pytest.approx(expected_std, rel=0.1)
    # Quantisation leaves only a few distinct depth levels around the true distance.
    assert len(np.unique(values)) < 20


def test_axial_sigma_grows_with_distance_squared() -> None:
    params = KinectNoiseParams()
    z = np.array([0.5, 1.0, 2.0, 3.0], dtype=np.float32)
    got = axial_sigma(z, 0.0, params)
    np.testing.assert_allclose(got, 0.0012 + 0.0019 * (z - 0.4) ** 2, rtol=1e-6)


def test_dropout_pixels_are_nan_at_the_configured_rate() -> None:
    cam = camera(plane_world(), dropout_rate=0.01, shadows=False, edge_invalid=False)
    frame = asyncio.run(cam.capture())
    rate = float(np.mean(np.isnan(frame.depth)))
    assert 0.008 < rate < 0.012
    assert not frame.valid.all()


def test_shadows_and_edges_invalidate_pixels_beside_a_raised_object() -> None:
    world = plane_world()
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=(0.04, 0.04, 0.04), physicsClientId=world.client)
    p.createMultiBody(0, col, -1, (0.3, 0.0, PLANE_TOP_Z + 0.04), physicsClientId=world.client)
    cam = camera(world, dropout_rate=0.0)
    frame = asyncio.run(cam.capture())
    invalid = np.isnan(frame.depth)
    assert invalid.sum() > 100
    rows, cols = np.nonzero(invalid)
    # Every invalid pixel is near the box's image footprint (its edges and its shadow).
    u_box = cam.intrinsics.fx * 0.04 / (DISTANCE - 0.08)
    assert np.all(np.abs(cols - 319.5) < u_box + 40)
    assert np.all(np.abs(rows - 239.5) < u_box + 40)


def test_projector_shadow_falls_on_the_far_side_of_a_step() -> None:
    z = np.full((1, 200), 1.0, dtype=np.float32)
    z[0, 80:120] = 0.8  # a raised block
    cam = camera(plane_world())
    shadow = projector_shadow(z, cam.intrinsics, 0.075)
    # Projector at +x: the block hides the background just left of it, f b (1/0.8 - 1/1) px wide.
    width = cam.intrinsics.fx * 0.075 * (1 / 0.8 - 1.0)
    hidden = np.nonzero(shadow[0])[0]
    assert hidden.max() < 80 and hidden.min() >= 80 - math.ceil(width) - 1
    assert abs(len(hidden) - width) <= 2


def test_calibration_error_moves_the_image_but_not_the_reported_pose() -> None:
    world = plane_world()
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=(0.04, 0.04, 0.04), physicsClientId=world.client)
    p.createMultiBody(0, col, -1, (0.3, 0.0, PLANE_TOP_Z + 0.04), physicsClientId=world.client)
    nominal = camera(world, enabled=False)
    data = nominal.params.model_dump()
    data["calibration_error"] = {"translation_m": (0.02, 0.0, 0.0)}
    shifted = SimKinectCamera("camera", SimKinectParams.model_validate(data), world)
    asyncio.run(shifted.setup())
    a, b = asyncio.run(nominal.capture()), asyncio.run(shifted.capture())
    np.testing.assert_array_equal(a.T_world_camera, b.T_world_camera)
    near_a = np.nonzero((a.depth < DISTANCE - 0.04).any(axis=0))[0]
    near_b = np.nonzero((b.depth < DISTANCE - 0.04).any(axis=0))[0]
    # Moving the camera 2 cm along its x axis moves the box about f * 0.02 / 0.62 px the other way.
    shift = near_a.mean() - near_b.mean()
    assert shift == pytest.approx(nominal.intrinsics.fx * 0.02 / (DISTANCE - 0.08), rel=0.15)
