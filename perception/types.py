"""Data types of the perception pipeline (image space and world space)."""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core import RGBDFrame
from core.gripper import grasp_frame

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
    BIN_WALL = "bin_wall"  # the hand model meets the bin's wall, at every tilt searched
    HAND_COLLISION = "hand_collision"  # palm or finger bodies would enter a surface seen in depth
    OFF_OBJECT = "off_object"  # a learned detector's rectangle centred on no object region
    PLANNER = "planner"  # valid, but the planner refused it (detail: why); counted per reason


class GraspKind(enum.StrEnum):
    """How the hand meets the object."""

    NORMAL = "normal"  # vertical approach, both fingers beside the object
    TILTED = "tilted"  # approach tilted about the closing axis, away from a wall or neighbour
    FLUSH = "flush"  # against a wall: one finger on the free side, the other along the wall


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
    """A grasp in the world: vertical, or tilted about its closing axis.

    Attributes:
        position: (3,) TCP position at closing [m], world frame.
        yaw: Rotation of the closing direction about world z [rad], in (-pi/2, pi/2].
        opening: Finger opening to approach with [m].
        approach_depth: How far below the object's top the TCP closes [m].
        object_height: Height of the object's top above the bin floor [m].
        score: Ranking score.
        rect: The image grasp it came from.
        tilt: Rotation of the approach about the closing axis [rad] (0 vertical); the pose is
            :func:`core.gripper.grasp_frame` (position, yaw, tilt).
        kind: normal, tilted or flush.
    """

    position: FloatArray
    yaw: float
    opening: float
    approach_depth: float
    object_height: float
    score: float
    rect: GraspRect
    tilt: float = 0.0
    kind: GraspKind = GraspKind.NORMAL

    def scored(self, score: float) -> GraspPose:
        """This grasp with ``score`` on it and on its rect (positional construction: the ranking
        scores every valid grasp of a frame, and ``dataclasses.replace`` costs several times more)."""
        r = self.rect
        rect = GraspRect(r.center, r.angle, r.opening, r.finger_width, r.source, r.region, score)
        return GraspPose(
            self.position, self.yaw, self.opening, self.approach_depth, self.object_height, score, rect,
            self.tilt, self.kind,
        )  # fmt: skip

    def tcp_pose(self) -> FloatArray:
        """(4, 4) the TCP's world pose at closing."""
        return grasp_frame(self.position, self.yaw, self.tilt)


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


@dataclass(frozen=True)
class DetectorInput:
    """What a learned rectangle detector is given of a frame.

    Attributes:
        frame: The frame.
        background_depth: (H, W) the empty bin's depth [m], NaN where unknown.
        regions: The frame's object regions.
        box: The pick bin's image box (u0, v0, u1, v1) [px], ``u1`` and ``v1`` exclusive.
    """

    frame: RGBDFrame
    background_depth: npt.NDArray[np.float32]
    regions: Sequence[Region]
    box: tuple[int, int, int, int]
