"""The scene's failure memory: what failed where, kept only while the depth there is unchanged.

Every failed action (an executed grasp that failed, a push that moved nothing) is remembered with
the depth of its neighbourhood in the frame it was planned from: the object's box in the image,
grown by ``NEIGHBOURHOOD_M`` (about where a finger or the pusher goes beside it). Each new frame
is compared with it first (:meth:`refresh`): once pixels as many as ``CHANGED_SHARE`` of the
object's own area differ there by more than the configured ``change_m`` (a few sensor sigmas,
beyond a shift of an edge by a pixel or two: :mod:`perception.change`), something moved there
— a push, a neighbour's removal, a settle — and the failure is forgotten. While it is remembered:

- perception skips grasps near a failed one (:meth:`avoid`, the detector's radius and angle);
- the escalation ladder counts the failures on an object (:meth:`failures_at`): its next action
  is the ladder's next rung (``controller.recovery.ladder``, :mod:`cell.executive.skills.ladder`).

Decided from frames only: the controller never knows where an object truly is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from perception.change import CHANGED_SHARE, changed_mask
from perception.types import GraspPose, Region

FloatArray = npt.NDArray[np.float64]
NEIGHBOURHOOD_M = 0.03  # a failure's neighbourhood: its object's box grown by this much [m]
SAME_OBJECT_M = 0.03  # an object within this of a failure's place is the failed one [m]


@dataclass(frozen=True)
class Failure:
    """One failed action on one object.

    Attributes:
        place: (2,) where the object was, world xy [m] (its region's top under the grasp or push).
        box: (x0, y0, x1, y1) the neighbourhood in the image [px].
        depth: The frame's depth over ``box`` when the action was planned [m].
        area: The object's region's area [px].
        grasp: The failed grasp (None for a push).
        source: What proposed it (the grasp's generator and kind, or ``push``).
    """

    place: FloatArray
    box: tuple[int, int, int, int]
    depth: npt.NDArray[np.float32]
    area: int
    grasp: GraspPose | None
    source: str


def source_of(grasp: GraspPose) -> str:
    """What proposed a grasp, as failures keep it: generator and kind (``pca/tilted``)."""
    return f"{grasp.rect.source}/{grasp.kind.value}"


def neighbourhood(region: Region, shape: tuple[int, ...], fx: float) -> tuple[int, int, int, int]:
    """``region``'s box grown by ``NEIGHBOURHOOD_M`` (at its top's depth, focal length ``fx``
    [px]), clipped to an image of ``shape`` [px]."""
    x, y, w, h = region.bbox
    g = int(np.ceil(NEIGHBOURHOOD_M * fx / max(region.top_depth, 1e-3)))
    return max(x - g, 0), max(y - g, 0), min(x + w + g, shape[1]), min(y + h + g, shape[0])


def changed_pixels(before: npt.NDArray[np.float32], after: npt.NDArray[np.float32], change_m: float) -> int:
    """How many pixels changed between two crops (:func:`perception.change.changed_mask`)."""
    return int(np.count_nonzero(changed_mask(before, after, change_m)))


@dataclass
class FailureMemory:
    """Failed actions of this scene, forgotten where the depth changed (module docstring)."""

    change_m: float = 0.006
    failures: list[Failure] = field(default_factory=list)
    forgotten: int = 0  # failures forgotten so far in this scene

    def add(
        self,
        place: FloatArray,
        region: Region,
        depth: npt.NDArray[np.float32],
        fx: float,
        grasp: GraspPose | None,
        source: str,
    ) -> None:
        """Remember a failed action on ``region`` of the frame with ``depth`` (focal length ``fx``
        [px]) it was planned from."""
        box = neighbourhood(region, depth.shape, fx)
        x0, y0, x1, y1 = box
        crop = np.array(depth[y0:y1, x0:x1], dtype=np.float32)
        self.failures.append(
            Failure(np.asarray(place[:2], dtype=float), box, crop, region.area, grasp, source)
        )

    def refresh(self, depth: npt.NDArray[np.float32]) -> int:
        """Forget the failures whose neighbourhood changed in this frame; how many were forgotten."""
        kept = []
        for f in self.failures:
            x0, y0, x1, y1 = f.box
            if changed_pixels(f.depth, depth[y0:y1, x0:x1], self.change_m) >= CHANGED_SHARE * f.area:
                continue
            kept.append(f)
        gone = len(self.failures) - len(kept)
        self.failures, self.forgotten = kept, self.forgotten + gone
        return gone

    def as_seen_in(self, depth: npt.NDArray[np.float32]) -> FailureMemory:
        """A copy of this memory refreshed for the frame with ``depth`` [m]: what the frame's
        perception will leave of it. Failures judged after this call do not reach the copy, so
        one who plans from it (the lookahead) sees the same failures however its thread is timed
        against the scene's."""
        copy = FailureMemory(self.change_m, list(self.failures), self.forgotten)
        copy.refresh(depth)
        return copy

    def avoid(self) -> list[GraspPose]:
        """The failed grasps perception skips grasps near."""
        return [f.grasp for f in self.failures if f.grasp is not None]

    def failures_at(self, place: FloatArray) -> list[Failure]:
        """The remembered failures on the object at ``place`` (world xy [m])."""
        p = np.asarray(place[:2], dtype=float)
        return [f for f in self.failures if float(np.linalg.norm(f.place - p)) < SAME_OBJECT_M]
