"""What a session would crash on, found before it starts: the cell's geometry against its config.

``load_config`` checks the camera's view of the pick bin (cheap); :func:`check_reach` plans whole
picks over the pick bin — vertical grasps at every yaw and, at its edges and corners, grasps
tilted towards its centre as perception proposes them beside a wall — and solves the arm's IK
over the place bin (two or three seconds, then remembered per robot, base pose, layout and
motion settings under the user's cache folder), in ``cell check`` and ``cell run``. Each problem
is a ``ConfigError`` naming the file, the key and the reason, raised before any session folder
exists.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from core import BinParams, CellLayout, ConfigError, FloatArray
from core.gripper import grasp_frame
from drivers.base import DeclaresIntrinsics, DeclaresPose
from motion.errors import MotionError, Unreachable
from motion.ik import solve_top_down
from motion.kinematics import ArmKinematics
from motion.plan import PlanParams, plan_pick
from motion.robots import robot_spec
from motion.urdf import cache_dir
from perception.geometry import project

if TYPE_CHECKING:
    from cell.config import CellConfig

MIN_AHEAD_M = 0.05  # a bin corner nearer the lens than this along its axis is behind the camera [m]
REACH_INSET = 0.8  # reach is tested at the bin's centre, edge midpoints and corners inset to this
GRASP_ABOVE_FLOOR_M = 0.02  # ... at this height above the floor: a grasp on a flat object [m]
VERTICAL_YAWS_RAD = np.radians([0.0, 45.0, 90.0, 135.0])  # with their half turns: every 45 degrees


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
    """The arm picks from every part of the pick bin and reaches every part of the place bin.

    In the pick bin, every grasp of :func:`pick_grasps` — vertical at every yaw, and at the edges
    and corners tilted towards the bin's centre as far as ``perception.grasp`` lets perception
    tilt them — is planned as a whole pick (:func:`check_pick`). In the place bin: a top-down
    pose at some yaw.

    Raises:
        ConfigError: A point of ``layout.pick_bin`` or ``layout.place_bin`` is out of reach.
    """
    from cell.executive.rig import PLACE_ABOVE_FLOOR_M
    from cell.hardware import build_drivers  # it loads configs, which run the checks above

    drivers = build_drivers(config)
    if drivers.arm is None:
        return
    model = drivers.arm.model
    spec = robot_spec(model.robot)
    kin = ArmKinematics(spec, model.T_world_base)
    passed = reach_marker(config, kin)
    if passed.is_file():
        return  # these very inputs passed before
    base = np.round(model.T_world_base[:3, 3], 3).tolist()
    place = config.layout.place_bin
    place_position = np.array([*place.center, place.floor_thickness + PLACE_ABOVE_FLOOR_M])
    tilt = config.perception.grasp
    grasps = pick_grasps(
        config.layout.pick_bin, np.radians(tilt.max_tilt_deg), np.radians(tilt.tilt_step_deg)
    )
    for point, T, what in grasps:
        try:
            check_pick(kin, T, place_position, config.motion)
        except MotionError as exc:
            x, y, z = point
            raise ConfigError(
                config.path,
                "layout.pick_bin",
                f"a {what} grasp at ({x:.3f}, {y:.3f}, {z:.3f}) m in the bin is out of the {spec.name}'s "
                f"reach (base at {base} m; {exc}): move the bin or the arm",
            ) from None
    for point in reach_points(place, config.motion.place_height_m):
        if not reachable(kin, point):
            x, y, z = point
            raise ConfigError(
                config.path,
                "layout.place_bin",
                f"({x:.3f}, {y:.3f}, {z:.3f}) m in the bin is out of the {spec.name}'s reach "
                f"(base at {base} m): move the bin or the arm",
            )
    passed.parent.mkdir(parents=True, exist_ok=True)
    passed.touch()


REACH_CHECK_VERSION = 1  # bump when what check_reach plans changes


def reach_marker(config: CellConfig, kin: ArmKinematics) -> Path:
    """The cache file that says :func:`check_reach` passed for these inputs: the composed robot
    (its URDF's content hash), its base pose, the layout, the motion settings and the tilts."""
    inputs = json.dumps(
        [
            REACH_CHECK_VERSION,
            str(kin.urdf),
            np.round(kin.T_world_base, 9).tolist(),
            config.layout.model_dump(mode="json"),
            config.motion.model_dump(mode="json"),
            [config.perception.grasp.max_tilt_deg, config.perception.grasp.tilt_step_deg],
        ],
        sort_keys=True,
    )
    return cache_dir().parent / "reach" / f"{hashlib.sha1(inputs.encode()).hexdigest()[:16]}.ok"


def pick_grasps(
    b: BinParams, max_tilt_rad: float, step_rad: float
) -> list[tuple[FloatArray, FloatArray, str]]:
    """(point, (4, 4) TCP pose, description) of the grasps :func:`check_reach` plans in a pick bin.

    At each of :func:`reach_points`: vertical grasps at ``VERTICAL_YAWS_RAD``; away from the
    centre also grasps tilted by every ``step_rad`` up to ``max_tilt_rad`` about a closing axis
    along the wall, the palm leaning towards the bin's centre (away from the wall, as perception
    tilts them; at a corner along the diagonal).
    """
    out = []
    centre = np.asarray(b.center, dtype=float)
    tilts: list[float] = []
    if max_tilt_rad > 0:
        tilts = sorted({*np.arange(step_rad, max_tilt_rad - 1e-9, step_rad).tolist(), max_tilt_rad})
    for point in reach_points(b, GRASP_ABOVE_FLOOR_M):
        out += [
            (point, grasp_frame(point, yaw), f"vertical (yaw {np.degrees(yaw):.0f} deg)")
            for yaw in VERTICAL_YAWS_RAD
        ]
        inward = centre - point[:2]
        if np.linalg.norm(inward) < 1e-9:
            continue
        # grasp_frame leans the palm towards its vertical frame's +y, (sin yaw, -cos yaw): inward.
        yaw = float(np.arctan2(inward[0], -inward[1]))
        out += [
            (
                point,
                grasp_frame(point, yaw, tilt),
                f"{np.degrees(tilt):.0f} deg tilted (towards the bin's centre)",
            )
            for tilt in tilts
        ]
    return out


def check_pick(
    kin: ArmKinematics, T_grasp: FloatArray, place_position: FloatArray, motion: PlanParams
) -> None:
    """A whole pick at the TCP pose ``T_grasp`` (4, 4), planned from the observe pose to release
    at ``place_position`` [m] (:func:`motion.plan.plan_pick`: pre-grasp back along the approach,
    straight approach and lift, transfer), without the cell's collision model: reach, not
    clearance, which perception checks grasp by grasp.

    Raises:
        Unreachable: A pose has no IK solution, or IK fails along a line.
        LimitViolation: A segment leaves a joint's limits.
    """
    spec = kin.spec
    plan_pick(kin, None, np.array(spec.observe), T_grasp, spec.gripper.closed_width_m, place_position, motion)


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
