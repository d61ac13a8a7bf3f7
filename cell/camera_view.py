"""What the overhead camera sees of a pick: the pick bin's image area, when the arm has left it,
whether a picked object's region is gone, and how many objects left with it."""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import cv2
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

# Regions of one object (a compound part split by its colours) meet on one surface: along their
# shared boundary their heights agree. Each side is read in a band this deep (2 px, about 3 mm at
# 0.75 m): deep enough to outvote noisy and mixed edge pixels, shallow enough that a surface
# tilted across the boundary stays within the step below (up to about 50 degrees).
JOIN_BAND_PX = 2
# Largest height step [m] between the two bands that is still one surface: a Kinect's depth
# steps by about 1.7 mm (quantisation) at 0.75 m and 2.8 mm at 0.95 m, over noise of 1.5-2 mm
# that the bands' medians average out. A lower box against a taller one steps more: by their
# height difference where the taller top hides the other's edge, and where its side shows, by
# that wall's rise over the ~2 px between the bands' medians, about 2.6 mm / tan(view angle):
# >= 8 mm for walls seen within 17 degrees of the optical axis (the corners of the UR5 pick bin).
JOIN_STEP_M = 0.004
MIN_SHARED_PX = 5  # a shorter shared boundary (a corner touching a corner) joins nothing [px]
# A region that left touching the picked object and smaller than this share of it is a piece of
# it seen apart (a mug's handle, a lower part of a mesh), not a second object: the smallest
# object a gripper holds is far larger than such a piece next to the one it held.
PIECE_SHARE = 0.25
# Smaller than any object a suite draws or a parallel gripper holds alone (the smallest, 10 x 35 mm,
# covers 3.5 cm^2): a region under this that vanished is a fleck, not an object that left [m^2].
MIN_OBJECT_M2 = 2e-4
NOMINAL_FX_PX = 589.3  # the Kinect v1's focal length [px], where a caller gives none
PIECE_GAP_PX = 4
KERNEL_3X3 = np.ones((3, 3), np.uint8)
JOIN_BAND_KERNEL = np.ones((2 * JOIN_BAND_PX + 1, 2 * JOIN_BAND_PX + 1), np.uint8)


def _region_masks(regions: list[Region], shape: tuple[int, int]) -> npt.NDArray[np.bool_]:
    """(H, W) pixels covered by any of ``regions``."""
    covered = np.zeros(shape, dtype=bool)
    for r in regions:
        x, y, w, h = r.bbox
        covered[y : y + h, x : x + w] |= r.mask
    return covered


def _pair_window(
    a: Region, b: Region, pad: int, shape: tuple[int, ...]
) -> tuple[npt.NDArray[Any], npt.NDArray[Any], tuple[int, int, int, int]]:
    """Both regions' masks (as bytes, for OpenCV) in the window around them grown by ``pad``
    [px] and clipped to an image of ``shape``, and that window (x0, y0, x1, y1)."""
    ax, ay, aw, ah = a.bbox
    bx, by, bw, bh = b.bbox
    x0, y0 = max(min(ax, bx) - pad, 0), max(min(ay, by) - pad, 0)
    x1, y1 = min(max(ax + aw, bx + bw) + pad, shape[1]), min(max(ay + ah, by + bh) + pad, shape[0])
    masks = []
    for r in (a, b):
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        x, y, w, h = r.bbox
        m[y - y0 : y - y0 + h, x - x0 : x - x0 + w] = r.mask
        masks.append(m)
    return masks[0], masks[1], (x0, y0, x1, y1)


def _near(a: Region, b: Region, shape: tuple[int, ...]) -> bool:
    """Do regions ``a`` and ``b`` come within ``PIECE_GAP_PX`` of each other in an image of
    ``shape`` (the segmentation's cut between the parts of one object is a few pixels wide)?"""
    g = PIECE_GAP_PX
    ma, mb, _ = _pair_window(a, b, g, shape)
    grown = np.asarray(cv2.dilate(mb, np.ones((2 * g + 1, 2 * g + 1), np.uint8)), dtype=np.uint8)
    return bool(np.count_nonzero(ma & grown))


def _one_surface(a: Region, b: Region, height: npt.NDArray[np.float32]) -> bool:
    """Do regions ``a`` and ``b`` touch in the image and meet at one height along their shared
    boundary? ``height`` (H, W) is height above the background [m], NaN where unknown."""
    ma, mb, (x0, y0, x1, y1) = _pair_window(a, b, JOIN_BAND_PX + 1, height.shape)
    if np.count_nonzero(ma & cv2.dilate(mb, KERNEL_3X3)) < MIN_SHARED_PX:
        return False  # not neighbours, or only at a corner
    window = height[y0:y1, x0:x1]
    levels = []
    for m, other in ((ma, mb), (mb, ma)):
        band = window[(m & cv2.dilate(other, JOIN_BAND_KERNEL)).view(bool)]
        band = band[np.isfinite(band)]
        if band.size < MIN_SHARED_PX:
            return False  # no depth to show one surface (a shadow along the boundary)
        levels.append(float(np.median(band)))
    return abs(levels[0] - levels[1]) <= JOIN_STEP_M


def _objects(regions: list[Region], height: npt.NDArray[np.float32]) -> list[list[Region]]:
    """``regions`` grouped into objects: regions that meet on one surface
    (:func:`_one_surface`), directly or through others of ``regions``, are one object."""
    root = list(range(len(regions)))

    def find(i: int) -> int:
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    for i, j in itertools.combinations(range(len(regions)), 2):
        if find(i) != find(j) and _one_surface(regions[i], regions[j], height):
            root[find(i)] = find(j)
    groups: dict[int, list[Region]] = {}
    for i, r in enumerate(regions):
        groups.setdefault(find(i), []).append(r)
    return list(groups.values())


def objects_gone(
    before: Detection,
    after: Detection,
    grasped: int,
    shape: tuple[int, int],
    height_before: npt.NDArray[np.float32] | None = None,
    height_after: npt.NDArray[np.float32] | None = None,
    fx_px: float = NOMINAL_FX_PX,
) -> int:
    """How many objects left the bin between two frames, the grasped region's (label) included.

    Region counts mislead (an object split in two by its colours, two touching ones read as one,
    a pushed neighbour): here another region counts as gone only when most of it is uncovered in
    the next frame *and* the foreground really shrank by that much beyond the grasped object —
    by its volume under the surface depth sees, where the heights are given (a neighbour that
    slid into the gap, toppled or was re-segmented keeps its volume), else by its area — so a
    neighbour that was merely pushed does not make a multi-object pick. Regions that left and
    meet on one surface in the frame before (:func:`_objects`) are one object: a compound part
    split by its colours counts once, two touching objects at different heights twice; a region
    that left touching the picked object and under ``PIECE_SHARE`` of its size is a piece of it.

    Args:
        before: Detection of the frame the grasp was chosen in.
        after: Detection of the frame after the pick.
        grasped: Label of the grasped region in ``before``.
        shape: (H, W) of the frames [px].
        height_before: (H, W) height above the background of the frame before [m] (background
            depth minus depth, NaN where unknown); without it every region is its own object.
        height_after: The same of the frame after; with both, the shrink is measured in volume.
        fx_px: The camera's focal length [px], for the regions' areas in square metres.
    """
    covered_after = _region_masks(after.regions, shape)
    if height_before is not None and height_after is not None:

        def size(regions: list[Region]) -> float:
            return _volume(regions, height_before)

        size_after = _volume(after.regions, height_after)
    else:

        def size(regions: list[Region]) -> float:
            return float(sum(r.area for r in regions))

        size_after = float(covered_after.sum())

    def vanished(r: Region) -> bool:
        x, y, w, h = r.bbox
        uncovered = float((r.mask & ~covered_after[y : y + h, x : x + w]).sum()) / max(r.area, 1)
        return uncovered >= VANISHED_FRACTION

    left = [r for r in before.regions if r.label == grasped or vanished(r)]
    objects = [[r] for r in left] if height_before is None else _objects(left, height_before)
    picked = next((o for o in objects if any(r.label == grasped for r in o)), [])
    if height_before is not None:  # small pieces that left touching the picked object are of it
        pieces = [
            o
            for o in objects
            if o is not picked
            and sum(r.area for r in o) < PIECE_SHARE * sum(r.area for r in picked)
            and any(_near(r, q, shape) for r in o for q in picked)
        ]
        picked = picked + [r for o in pieces for r in o]
        objects = [o for o in objects if not any(o is p for p in pieces) and o is not picked] + [picked]
    shrink_beyond_picked = size(before.regions) - size_after - size(picked)
    gone = 1
    for obj in objects:
        if obj is picked or sum(_area_m2(r, fx_px) for r in obj) < MIN_OBJECT_M2:
            continue  # a fleck (segmentation flicker, a speck of noise) is no object
        if shrink_beyond_picked >= VANISHED_FRACTION * size(obj):
            gone += 1
            shrink_beyond_picked -= size(obj)
    return gone


def _area_m2(region: Region, fx: float) -> float:
    """``region``'s area at its top's depth [m^2] (pixels x (depth / focal length)^2)."""
    return region.area * (region.top_depth / fx) ** 2


def _volume(regions: list[Region], height: npt.NDArray[np.float32]) -> float:
    """Sum of the height above the background [m] over the regions' pixels (unknown depth and
    dips below the background count 0): their volume under the surface depth sees, in m x px."""
    total = 0.0
    for r in regions:
        x, y, w, h = r.bbox
        values = height[y : y + h, x : x + w][r.mask]
        total += float(np.nansum(np.clip(values, 0.0, None)))
    return total
