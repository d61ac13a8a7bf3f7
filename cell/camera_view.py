"""What the overhead camera sees of a pick: the pick bin's image area, when the arm has left it,
and whether a picked object's region is gone."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from drivers.base import JointTrajectory, RGBDFrame
from drivers.layout import CellLayout
from motion.kinematics import ArmKinematics
from motion.plan import Step
from perception.geometry import box_footprint_mask
from perception.types import GraspPose


def pick_bin_roi(layout: CellLayout, frame: RGBDFrame) -> npt.NDArray[np.bool_]:
    """Image area inside the pick bin (floor to rim): objects elsewhere (placed ones) are not ours."""
    b = layout.pick_bin
    hx, hy = b.inner_size[0] / 2, b.inner_size[1] / 2
    corners = np.array(
        [
            [b.center[0] + sx * hx, b.center[1] + sy * hy, z]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for z in (b.floor_thickness, b.floor_thickness + b.wall_height)
        ]
    )
    return box_footprint_mask(corners, frame.T_world_camera, frame.intrinsics)


def split_transfer(steps: list[Step], kin: ArmKinematics, layout: CellLayout, margin_m: float) -> list[Step]:
    """Cut the transfer where the TCP is ``margin_m`` [m] outside the pick bin (out of the view),
    into ``transfer`` and ``transfer_out``, so the next capture can start there."""
    out: list[Step] = []
    b = layout.pick_bin
    half = np.asarray(b.inner_size) / 2 + margin_m
    centre = np.asarray(b.center)
    for step in steps:
        traj = step.trajectory
        if step.name != "transfer" or traj is None or len(traj.times) < 4:
            out.append(step)
            continue
        cut = next(
            (
                i
                for i in range(1, len(traj.times) - 1)
                if np.any(np.abs(kin.fk(traj.positions[i])[:2, 3] - centre) > half)
            ),
            None,
        )
        if cut is None:
            out.append(step)
            continue
        first = JointTrajectory(
            traj.joint_names, traj.times[: cut + 1], traj.positions[: cut + 1], traj.velocities[: cut + 1]
        )
        rest = JointTrajectory(
            traj.joint_names, traj.times[cut:] - traj.times[cut], traj.positions[cut:], traj.velocities[cut:]
        )
        out += [Step("transfer", first), Step("transfer_out", rest)]
    return out


def region_gone(
    grasp: GraspPose,
    background_depth: npt.NDArray[np.float32],
    depth: npt.NDArray[np.float32],
    margin_m: float,
) -> bool:
    """Is the surface under the grasp now ``margin_m`` [m] lower than the object that was there?"""
    u, v = (round(c) for c in grasp.rect.center)
    height = background_depth - depth
    patch = height[max(v - 3, 0) : v + 4, max(u - 3, 0) : u + 4]
    finite = patch[np.isfinite(patch)]
    if finite.size == 0:
        return True
    return bool(np.median(finite) < grasp.object_height - margin_m)
