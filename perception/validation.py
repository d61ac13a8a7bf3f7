"""Depth-aware validation of candidate grasps (thesis section 3.6), vectorised per frame.

For every candidate, both finger footprints are sampled in the depth image:
- at least ``min_valid_fraction`` (50 %) valid depth under each finger, else NAN_DEPTH;
- the highest surface under each finger at least ``clearance_m`` (0.01 m) below the object's top,
  measured in absolute depth, else COLLISION (depth-aware, so stacked objects and bin walls are
  handled, as the thesis recommended);
- the opening in metres within the gripper's stroke, else TOO_WIDE.
The approach depth follows from the object's height and the clearance found under the fingers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from perception.gripper import GripperGeometry
from perception.lines import finger_samples, sample_uv
from perception.types import GraspRect, Region, Reject, Rejected

FloatArray = npt.NDArray[np.float64]
MIN_APPROACH_M = 0.005
FLOOR_MARGIN_M = 0.005  # fingertips stop this far above the surface under them [m]
MIN_SQUEEZE_M = 0.004  # the fingers must close at least this much on the object [m]


@dataclass(frozen=True)
class Validated:
    """A candidate that passed, with what validation measured."""

    rect: GraspRect
    opening_m: float
    approach_depth_m: float
    region: Region


def validate(
    rects: list[GraspRect],
    regions: dict[int, Region],
    depth: npt.NDArray[np.float32],
    fx: float,
    gripper: GripperGeometry,
    min_valid_fraction: float = 0.5,
) -> tuple[list[Validated], list[Rejected]]:
    """Check every candidate; each rejection keeps its reason code and the measured value."""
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
    d, inside = sample_uv(depth, u, v, np.nan)
    valid_fraction = np.isfinite(d).mean(axis=2)  # (N, 2)
    # Depth-aware clearance in absolute depth: how far below the object's top the highest surface
    # under either finger lies. Neighbours, stacked objects and bin walls all count (the walls
    # are background, so a height-above-background test would miss them). fmin skips NaN; a
    # candidate with no reading under either finger gets +inf (it fails on valid depth anyway).
    finger_surface = np.fmin.reduce(d.reshape(len(d), -1), axis=1, initial=np.inf)  # (N,) [m]
    clearance = np.minimum(finger_surface - top_depth, obj_height)
    # TCP depth below the object's top; the fingertips go tcp_to_tip further down.
    approach = np.maximum(
        np.minimum(gripper.finger_depth_m, clearance - FLOOR_MARGIN_M) - gripper.tcp_to_tip_m, MIN_APPROACH_M
    )
    # Reductions for all candidates at once; the loop below only reads plain Python values.
    in_image: list[bool] = np.asarray(inside.all(axis=(1, 2))).tolist()
    least_valid = valid_fraction.min(axis=1).tolist()
    opening = opening_m.tolist()
    clear = clearance.tolist()
    depth_in = approach.tolist()
    narrowest = gripper.min_opening_m + MIN_SQUEEZE_M + 2 * gripper.contact_margin_m
    ok: list[Validated] = []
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
            ok.append(Validated(rect, opening[i], depth_in[i], region_list[i]))
    return ok, rejected
