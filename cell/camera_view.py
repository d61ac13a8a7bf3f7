"""What the overhead camera sees of a pick: the pick bin's image area, when the arm has left it,
whether a picked object's region is gone, and how many objects left with it."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core import CameraIntrinsics, JointTrajectory, RGBDFrame, StepName
from core.layout import CellLayout
from core.steps import OUT_OF_VIEW
from motion.kinematics import ArmKinematics
from motion.plan import Step
from perception.geometry import box_footprint_mask, project
from perception.types import Detection, GraspPose, Region


def pick_bin_roi(layout: CellLayout, frame: RGBDFrame) -> npt.NDArray[np.bool_]:
    """Image area inside the pick bin (floor to rim): objects elsewhere (placed ones) are not ours."""
    return box_footprint_mask(layout.pick_bin.inner_corners(), frame.T_world_camera, frame.intrinsics)


@dataclass(frozen=True)
class CameraView:
    """What the camera sees of the pick bin: its pose, intrinsics and the bin's image box."""

    T_world_camera: npt.NDArray[np.float64]
    intrinsics: CameraIntrinsics
    bin_box: tuple[float, float, float, float]  # (u0, v0, u1, v1) of the pick bin in the image [px]

    @classmethod
    def of(cls, layout: CellLayout, frame: RGBDFrame, roi: npt.NDArray[np.bool_] | None = None) -> CameraView:
        """The view of the camera that took ``frame``; ``roi`` (H, W) is the pick bin's image area
        where it is known already (:func:`pick_bin_roi`)."""
        vs, us = np.nonzero(pick_bin_roi(layout, frame) if roi is None else roi)
        return cls(frame.T_world_camera, frame.intrinsics, (us.min(), vs.min(), us.max(), vs.max()))


LINK_SAMPLES = 4  # points per link between consecutive joints
MIN_AHEAD_M = 0.05  # points nearer the camera than this along its axis are behind or at the lens [m]


def arm_in_view(kin: ArmKinematics, q: npt.NDArray[np.float64], view: CameraView, radius_m: float) -> bool:
    """Would any part of the arm (joints, points along its links, the TCP, each a ball of
    ``radius_m``) cover part of the pick bin in the camera's image at joints ``q``?"""
    joints = kin.joint_positions(q)
    t = np.linspace(0.0, 1.0, LINK_SAMPLES, endpoint=False)
    points = np.vstack([a + t[:, None] * (b - a) for a, b in itertools.pairwise(joints)] + [joints[-1:]])
    T_camera_world = np.linalg.inv(view.T_world_camera)
    cam = points @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    ahead = cam[:, 2] > MIN_AHEAD_M
    if not ahead.any():
        return False
    cam = cam[ahead]
    uv = project(cam, view.intrinsics)
    r_px = radius_m * view.intrinsics.fx / cam[:, 2]
    u0, v0, u1, v1 = view.bin_box
    du = np.maximum(np.maximum(u0 - uv[:, 0], uv[:, 0] - u1), 0.0)
    dv = np.maximum(np.maximum(v0 - uv[:, 1], uv[:, 1] - v1), 0.0)
    return bool((np.hypot(du, dv) <= r_px).any())


def split_for_capture(
    steps: list[Step], kin: ArmKinematics, view: CameraView, arm_radius_m: float
) -> tuple[list[Step], StepName | None]:
    """Where the next frame can be captured: the first moment after the grasp that the whole arm
    (every link a ball of ``arm_radius_m``) is out of the camera's view of the pick bin.

    Returns the steps, with ``transfer`` or ``retreat`` cut in two at that moment (the second part
    named ``transfer_out`` / ``retreat_out``), and the step before which to capture:
    ``transfer_out``, ``release`` (the place pose is already clear), ``retreat_out``, or None when
    the arm never clears the view before it is back at observe (capture there).
    """
    out: list[Step] = []
    capture: StepName | None = None
    for step in steps:
        traj = step.trajectory
        if capture is not None or step.name not in OUT_OF_VIEW or traj is None or len(traj.times) < 4:
            out.append(step)
            continue
        n = len(traj.times)
        cut = next(
            (i for i in range(1, n - 1) if not arm_in_view(kin, traj.positions[i], view, arm_radius_m)), None
        )
        if cut is None:
            out.append(step)
            if step.name == StepName.TRANSFER and not arm_in_view(
                kin, traj.positions[-1], view, arm_radius_m
            ):
                capture = StepName.RELEASE
            continue
        first = JointTrajectory(
            traj.joint_names, traj.times[: cut + 1], traj.positions[: cut + 1], traj.velocities[: cut + 1]
        )
        rest = JointTrajectory(
            traj.joint_names, traj.times[cut:] - traj.times[cut], traj.positions[cut:], traj.velocities[cut:]
        )
        capture = OUT_OF_VIEW[StepName(step.name)]
        out += [Step(step.name, first), Step(capture, rest)]
    return out, capture


# The pick's region is judged on this square of pixels around the grasp centre (7 x 7): enough to
# outvote a few noisy depth readings, small enough to stay on a 35 mm object.
REGION_PATCH_HALF_PX = 3


def region_gone(
    grasp: GraspPose,
    background_depth: npt.NDArray[np.float32],
    depth: npt.NDArray[np.float32],
    margin_m: float,
) -> bool:
    """Is the surface under the grasp now ``margin_m`` [m] lower than the object that was there?"""
    u, v = (round(c) for c in grasp.rect.center)
    height = background_depth - depth
    r = REGION_PATCH_HALF_PX
    patch = height[max(v - r, 0) : v + r + 1, max(u - r, 0) : u + r + 1]
    finite = patch[np.isfinite(patch)]
    if finite.size == 0:
        return True
    return bool(np.median(finite) < grasp.object_height - margin_m)


VANISHED_FRACTION = 0.6  # a region this much uncovered in the next frame has left its place


def _region_masks(regions: list[Region], shape: tuple[int, int]) -> npt.NDArray[np.bool_]:
    covered = np.zeros(shape, dtype=bool)
    for r in regions:
        x, y, w, h = r.bbox
        covered[y : y + h, x : x + w] |= r.mask
    return covered


def objects_gone(before: Detection, after: Detection, grasped: int, shape: tuple[int, int]) -> int:
    """How many objects left the bin between two frames, the grasped region (label) included.

    Region counts mislead (an object split in two by its colours, two touching ones read as one,
    a pushed neighbour): here another region counts as gone only when most of it is uncovered in
    the next frame *and* the foreground really shrank by that much beyond the grasped region, so a
    neighbour that was merely pushed or re-segmented does not make a multi-object pick.
    """
    covered_after = _region_masks(after.regions, shape)
    area_before = sum(r.area for r in before.regions)
    area_after = int(covered_after.sum())
    grasped_area = next((r.area for r in before.regions if r.label == grasped), 0)
    shrink_beyond_grasped = area_before - area_after - grasped_area
    gone = 1
    for r in before.regions:
        if r.label == grasped:
            continue
        x, y, w, h = r.bbox
        uncovered = float((r.mask & ~covered_after[y : y + h, x : x + w]).sum()) / max(r.area, 1)
        if uncovered >= VANISHED_FRACTION and shrink_beyond_grasped >= VANISHED_FRACTION * r.area:
            gone += 1
            shrink_beyond_grasped -= r.area
    return gone
