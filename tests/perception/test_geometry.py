"""Projection and deprojection are inverse, with and without lens distortion."""

from __future__ import annotations

import numpy as np
import pytest

from core import CameraIntrinsics
from drivers.sim import intrinsics_from_fov
from perception.geometry import deproject, project

KINECT = intrinsics_from_fov(640, 480, 57.0)
DISTORTED = CameraIntrinsics(640, 480, 594.21, 591.04, 339.5, 242.7, (0.12, -0.25, 0.001, -0.0015, 0.05))


@pytest.mark.parametrize("K", [KINECT, DISTORTED], ids=["ideal", "distorted"])
def test_project_deproject_round_trip(K: CameraIntrinsics) -> None:
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [K.width - 1, K.height - 1], size=(500, 2))
    z = rng.uniform(0.5, 2.0, size=500)
    points = deproject(uv, z, K)
    np.testing.assert_allclose(points[:, 2], z)
    np.testing.assert_allclose(project(points, K), uv, atol=1e-6)


def test_principal_point_deprojects_onto_the_axis() -> None:
    point = deproject(np.array([KINECT.cx, KINECT.cy]), 0.8, KINECT)
    np.testing.assert_allclose(point, [0.0, 0.0, 0.8])


def test_distortion_moves_border_pixels_more_than_central_ones() -> None:
    centre = deproject(np.array([DISTORTED.cx + 5, DISTORTED.cy]), 1.0, DISTORTED)
    ideal = CameraIntrinsics(640, 480, 594.21, 591.04, 339.5, 242.7)
    border = np.array([630.0, 470.0])
    shift_border = np.linalg.norm(deproject(border, 1.0, DISTORTED) - deproject(border, 1.0, ideal))
    shift_centre = np.linalg.norm(centre - deproject(np.array([DISTORTED.cx + 5, DISTORTED.cy]), 1.0, ideal))
    assert shift_border > 100 * shift_centre
