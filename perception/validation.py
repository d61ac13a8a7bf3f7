"""Depth-aware validation of candidate grasps (thesis section 3.6), vectorised per frame.

For every candidate, both finger footprints are sampled in the depth image:
- at least ``min_valid_fraction`` (50 %) valid depth under each finger, else NAN_DEPTH;
- the highest surface under each finger at least ``clearance_m`` (0.01 m) below the object's top,
  measured in absolute depth, else COLLISION (depth-aware, so stacked objects and bin walls are
  handled, as the thesis recommended);
- the opening in metres within the gripper's stroke, else TOO_WIDE (or TOO_NARROW).
The approach depth follows from the object's height and the clearance found under the fingers.

With the bin known in 3-D, what depth reads of the empty bin itself (walls, floor) is not an
obstacle here: the 3-D bin check stands in for it. Every candidate that passes then gets the
whole hand placed where the grasp puts it, vertical, tilted or flush (:mod:`perception.placement`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core import RGBDFrame
from perception.gripper import GripperGeometry
from perception.hand_fit import STATIC_HEIGHT_M, HandFit
from perception.lines import finger_samples, pixel_indices, read_pixels
from perception.placement import HandPlacer
from perception.types import GraspPose, GraspRect, Region, Reject, Rejected

FloatArray = npt.NDArray[np.float64]
MIN_APPROACH_M = 0.005
MIN_SQUEEZE_M = (
    0.008  # the fingers must close at least this much on the object (beyond the hold check's 3 mm) [m]
)
FAR_M = 1e3  # where the static bin's depth goes when the 3-D bin check stands in for it [m]


def validate(
    rects: list[GraspRect],
    regions: dict[int, Region],
    frame: RGBDFrame,
    gripper: GripperGeometry,
    fit: HandFit,
    min_valid_fraction: float = 0.5,
    static: npt.NDArray[np.float32] | None = None,
) -> tuple[list[GraspPose], list[Rejected]]:
    """Check every candidate; each rejection keeps its reason code and the measured value.

    ``static`` is the empty bin's depth (the background) where the bin is known in 3-D: then
    what depth sees of the bin itself (walls, floor) is left to the 3-D bin check and only
    what stands above the background is an obstacle for the fingers and palm.
    """
    passed, rejected = _footprints(
        rects, regions, frame.depth, frame.intrinsics.fx, gripper, min_valid_fraction, static
    )
    if not passed:
        return [], rejected
    ok, more = HandPlacer(passed, frame, fit, static).run()
    return ok, rejected + more


def obstacles(
    depth: npt.NDArray[np.float32], u: FloatArray, v: FloatArray, static: npt.NDArray[np.float32] | None
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Depth [m] at image points, with the static bin (within ``STATIC_HEIGHT_M`` of ``static``)
    pushed out of the way to ``FAR_M``; NaN stays unknown. Also where the points fall in the image."""
    index, inside = pixel_indices(depth.shape, u, v)
    d = read_pixels(depth, index, inside, np.nan)
    if static is None:
        return d, inside
    empty = read_pixels(static, index, inside, np.nan)
    with np.errstate(invalid="ignore"):
        d = np.where(empty - d < STATIC_HEIGHT_M, FAR_M, d)  # NaN compares False: kept as read
    return d, inside


def _footprints(
    rects: list[GraspRect],
    regions: dict[int, Region],
    depth: npt.NDArray[np.float32],
    fx: float,
    gripper: GripperGeometry,
    min_valid_fraction: float,
    static: npt.NDArray[np.float32] | None,
) -> tuple[list[tuple[GraspRect, Region, float]], list[Rejected]]:
    """The image checks: valid depth and clearance under the fingers, the opening in the stroke.

    Returns the passing candidates with their region and approach depth (TCP below top [m]).
    """
    if not rects:
        return [], []
    centres = np.array([r.center for r in rects])
    angles = np.array([r.angle for r in rects])
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    half = np.array([r.opening / 2 for r in rects])
    region_list = [regions[r.region] for r in rects]
    top_depth = np.array([g.top_depth for g in region_list])
    obj_height = np.array([g.height for g in region_list])
    opening_m = np.array([r.opening for r in rects]) * top_depth / fx
    # Finger footprints at each candidate's own depth scale: (N, 2, S, 2).
    px_per_m = fx / top_depth
    u, v = finger_samples(
        centres, dirs, half, gripper.finger_thickness_m * px_per_m, gripper.finger_width_m * px_per_m
    )
    d, inside = obstacles(depth, u, v, static)
    valid_fraction = np.isfinite(d).mean(axis=2)  # (N, 2)
    # Depth-aware clearance in absolute depth: how far below the object's top the highest surface
    # under either finger lies. Neighbours, stacked objects and bin walls all count (the walls
    # are background, so a height-above-background test would miss them). fmin skips NaN; a
    # candidate with no reading under either finger gets +inf (it fails on valid depth anyway).
    finger_surface = np.fmin.reduce(d.reshape(len(d), -1), axis=1, initial=np.inf)  # (N,) [m]
    clearance = np.minimum(finger_surface - top_depth, obj_height)
    # TCP depth below the object's top; the fingertips go tcp_to_tip further down.
    approach = np.maximum(
        np.minimum(gripper.finger_depth_m, clearance - gripper.floor_margin_m) - gripper.tcp_to_tip_m,
        MIN_APPROACH_M,
    )
    # Reductions for all candidates at once; the loop below only reads plain Python values.
    in_image: list[bool] = np.asarray(inside.all(axis=(1, 2))).tolist()
    least_valid = valid_fraction.min(axis=1).tolist()
    opening = opening_m.tolist()
    clear = clearance.tolist()
    depth_in = approach.tolist()
    narrowest = gripper.min_opening_m + MIN_SQUEEZE_M + 2 * gripper.contact_margin_m
    ok: list[tuple[GraspRect, Region, float]] = []
    rejected: list[Rejected] = []
    for i, rect in enumerate(rects):
        if not in_image[i]:
            rejected.append(Rejected(rect, Reject.OUT_OF_IMAGE))
        elif least_valid[i] < min_valid_fraction:
            rejected.append(Rejected(rect, Reject.NAN_DEPTH, f"valid {100 * least_valid[i]:.0f}%"))
        elif opening[i] > gripper.max_opening_m:
            rejected.append(Rejected(rect, Reject.TOO_WIDE, f"{1000 * opening[i]:.0f} mm"))
        elif opening[i] < narrowest:
            rejected.append(Rejected(rect, Reject.TOO_NARROW, f"{1000 * opening[i]:.0f} mm"))
        elif clear[i] < gripper.clearance_m:
            rejected.append(Rejected(rect, Reject.COLLISION, f"clearance {1000 * clear[i]:.0f} mm"))
        else:
            ok.append((rect, region_list[i], depth_in[i]))
    return ok, rejected
