"""Data types of the perception pipeline (image space and world space)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class Reject(enum.Enum):
    """Why a candidate grasp was rejected (the thesis's failure kinds where they match)."""

    NAN_DEPTH = "nan_depth"  # under 50 % valid depth under a finger
    COLLISION = "collision"  # the surface under a finger is not 0.01 m below the grasp height
    TOO_WIDE = "too_wide"  # the opening exceeds the gripper's stroke
    TOO_NARROW = "too_narrow"  # the object is narrower than the closed fingers
    OUT_OF_IMAGE = "out_of_image"  # a finger footprint leaves the image
    NO_DEPTH_AT_OBJECT = "no_depth_at_object"  # no valid depth on the object near the centre
    AVOIDED = "avoided"  # too close to a grasp that already failed


@dataclass(frozen=True)
class Region:
    """One connected foreground blob: one object, or touching objects read as one.

    Attributes:
        label: Label in the frame's label image (1..N).
        bbox: (x, y, w, h) [px] of the blob.
        mask: (h, w) bool crop of the blob inside ``bbox``.
        contour: (N, 2) outer contour in image coordinates [px].
        hull: (M, 2) convex hull in image coordinates [px].
        area: Pixel count.
        centroid: (u, v) centre of mass [px].
        angle: Principal (major) axis angle in the image [rad], in [0, pi).
        height: Height of the blob's top above the background [m] (robust 90th percentile).
        top_depth: Camera depth of that top surface [m].
    """

    label: int
    bbox: tuple[int, int, int, int]
    mask: npt.NDArray[np.bool_]
    contour: npt.NDArray[np.int32]
    hull: npt.NDArray[np.int32]
    area: int
    centroid: tuple[float, float]
    angle: float
    height: float
    top_depth: float


@dataclass(frozen=True)
class GraspRect:
    """A planar grasp in the image.

    Attributes:
        center: (u, v) [px].
        angle: Closing direction (finger to finger) in the image [rad], in [0, pi).
        opening: Distance between the fingers' inner faces [px].
        finger_width: Finger extent perpendicular to the closing direction [px].
        score: Ranking score (higher is better); 0 until scored.
        source: Generator that proposed it (mip, pca, skeleton, com_rotation).
        region: Label of the region it belongs to.
    """

    center: tuple[float, float]
    angle: float
    opening: float
    finger_width: float
    source: str
    region: int
    score: float = 0.0

    @property
    def direction(self) -> FloatArray:
        """Unit closing direction (du, dv)."""
        return np.array([np.cos(self.angle), np.sin(self.angle)])

    def finger_centres(self) -> FloatArray:
        """(2, 2) image positions of the two fingers' inner faces [px]."""
        c = np.asarray(self.center)
        d = self.direction * self.opening / 2.0
        return np.stack([c - d, c + d])


@dataclass(frozen=True)
class GraspPose:
    """A top-down grasp in the world.

    Attributes:
        position: (3,) TCP position at closing [m], world frame.
        yaw: Rotation of the closing direction about world z [rad], in (-pi/2, pi/2].
        opening: Finger opening to approach with [m].
        approach_depth: How far below the object's top the fingertips close [m].
        object_height: Height of the object's top above the bin floor [m].
        score: Ranking score.
        rect: The image grasp it came from.
    """

    position: FloatArray
    yaw: float
    opening: float
    approach_depth: float
    object_height: float
    score: float
    rect: GraspRect


@dataclass(frozen=True)
class Rejected:
    """A candidate that failed validation, with its reason."""

    rect: GraspRect
    reason: Reject
    detail: str = ""


@dataclass(frozen=True)
class Detection:
    """The result of perceiving one frame.

    Attributes:
        grasps: Validated grasps, best first (highest object first, then score).
        rejected: Candidates that failed validation, with reasons.
        regions: Object regions found.
        reason: Why ``grasps`` is empty, when it is ("" otherwise).
        timings_ms: Stage latencies [ms].
    """

    grasps: list[GraspPose]
    rejected: list[Rejected]
    regions: list[Region]
    reason: str = ""
    timings_ms: dict[str, float] = field(default_factory=dict)
