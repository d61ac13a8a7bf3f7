"""What a session would crash on, found before it starts: the cell's geometry against its config.

``load_config`` checks the camera's view of the pick bin (cheap); :func:`check_reach` solves the
arm's IK over both bins (a fraction of a second) and runs in ``cell check`` and ``cell run``. Each
problem is a ``ConfigError`` naming the file, the key and the reason, raised before any session
folder exists.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from core import BinParams, CellLayout, ConfigError, FloatArray
from drivers.base import DeclaresIntrinsics, DeclaresPose
from motion.errors import Unreachable
from motion.ik import solve_top_down
from motion.kinematics import ArmKinematics
from motion.robots import robot_spec
from perception.geometry import project

if TYPE_CHECKING:
    from cell.config import CellConfig

MIN_AHEAD_M = 0.05  # a bin corner nearer the lens than this along its axis is behind the camera [m]
REACH_INSET = 0.8  # reach is tested at the bin's centre, edge midpoints and corners inset to this
GRASP_ABOVE_FLOOR_M = 0.02  # ... at this height above the floor: a grasp on a flat object [m]


def check_camera_view(file: Path, params: object, layout: CellLayout) -> None:
    """The camera, where its config fixes its pose, sees the whole pick bin.

    Raises:
        ConfigError: A bin corner is behind the camera or outside its image (``camera.pose`` or
            ``camera.hand_eye``).
    """
    if not isinstance(params, DeclaresPose):
        return
    key = "camera.hand_eye" if hasattr(params, "hand_eye") else "camera.pose"
    T_camera_world = np.linalg.inv(params.T_world_camera())
    corners = layout.pick_bin.inner_corners()
    in_camera = corners @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    behind = in_camera[:, 2] < MIN_AHEAD_M
    if behind.any():
        x, y, z = corners[int(np.argmax(behind))]
        raise ConfigError(
            file,
            key,
            f"the pick bin's corner ({x:.3f}, {y:.3f}, {z:.3f}) m is behind the camera: it must look down "
            f"onto the bin from above (camera at z = {params.T_world_camera()[2, 3]:.3f} m)",
        )
    if not isinstance(params, DeclaresIntrinsics):
        return
    K = params.declared_intrinsics()
    for corner, (u, v) in zip(corners, project(in_camera, K).tolist(), strict=True):
        if not (0.0 <= u <= K.width - 1 and 0.0 <= v <= K.height - 1):
            x, y, z = corner
            raise ConfigError(
                file,
                key,
                f"the camera sees only part of the pick bin: its corner ({x:.3f}, {y:.3f}, {z:.3f}) m "
                f"falls at pixel ({u:.0f}, {v:.0f}), outside the {K.width}x{K.height} image",
            )


def reach_points(b: BinParams, height_m: float) -> FloatArray:
    """(9, 3) the bin's centre, edge midpoints and inset corners at ``height_m`` above its floor."""
    hx, hy = REACH_INSET * b.inner_size[0] / 2, REACH_INSET * b.inner_size[1] / 2
    return np.array(
        [
            [b.center[0] + fx * hx, b.center[1] + fy * hy, b.floor_thickness + height_m]
            for fx, fy in itertools.product((-1, 0, 1), (-1, 0, 1))
        ]
    )


def check_reach(config: CellConfig) -> None:
    """Every part of both bins is within the arm's reach for a top-down grasp (IK, either yaw).

    Raises:
        ConfigError: A point of ``layout.pick_bin`` or ``layout.place_bin`` is out of reach.
    """
    from cell.hardware import build_drivers  # it loads configs, which run the checks above

    drivers = build_drivers(config)
    if drivers.arm is None:
        return
    model = drivers.arm.model
    spec = robot_spec(model.robot)
    kin = ArmKinematics(spec, model.T_world_base)
    for name in ("pick_bin", "place_bin"):
        b: BinParams = getattr(config.layout, name)
        height = GRASP_ABOVE_FLOOR_M if name == "pick_bin" else config.motion.place_height_m
        for point in reach_points(b, height):
            if not reachable(kin, point):
                x, y, z = point
                base = np.round(model.T_world_base[:3, 3], 3).tolist()
                raise ConfigError(
                    config.path,
                    f"layout.{name}",
                    f"({x:.3f}, {y:.3f}, {z:.3f}) m in the bin is out of the {spec.name}'s reach "
                    f"(base at {base} m): move the bin or the arm",
                )


def reachable(kin: ArmKinematics, point: FloatArray) -> bool:
    """A top-down grasp at ``point`` [m] has an IK solution at some yaw."""
    spec = kin.spec
    for yaw in (0.0, np.pi / 2):  # solve_top_down also tries yaw + pi
        try:
            solve_top_down(kin, point, yaw, np.array(spec.home), [np.array(spec.observe)])
            return True
        except Unreachable:
            continue
    return False
