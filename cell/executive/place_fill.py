"""Where in the place bin the next object goes, and how high what lies there already stands.

Released at one point, a scene's objects stack into a tower: it rises over the rim, the next
object arriving at the rim's height knocks its top off over the wall, and an object let go on it
stays between the open fingers. So releases are spread over a grid of spots on the place bin's
floor (``SPOT_PITCH_M`` apart, ``SPOT_INSET_M`` from the walls, each reachable by a vertical
release from observe), the next one at the spot with least on it, and the controller keeps, per
spot, the heights of the objects it let go there (each object's height as perception measured it
in the pick bin). The release then clears that pile as it clears the rim
(:meth:`motion.plan.Carry.release_z`). The estimate only grows: an object that rolled off its
pile leaves it lower than counted, and the release a little higher than needed.

A scene starts with the place bin empty (a new scene's objects are spawned, or brought, into an
emptied cell).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core import CellLayout, FloatArray
from motion.errors import MotionError
from motion.ik import solve_top_down
from motion.kinematics import ArmKinematics

SPOT_PITCH_M = 0.07  # about the widest object a gripper here holds, and some [m]
SPOT_INSET_M = 0.04  # a spot's distance from the walls: half the widest object, and some [m]


def spot_grid(layout: CellLayout) -> list[FloatArray]:
    """(2,) xy [m] of the spots on ``layout``'s place bin floor, row by row (at least its centre)."""
    b = layout.place_bin
    axes = []
    for centre, size in zip(b.center, b.inner_size, strict=True):
        span = max(size - 2.0 * SPOT_INSET_M, 0.0)
        n = int(span // SPOT_PITCH_M) + 1
        axes.append(centre + (np.arange(n) - (n - 1) / 2.0) * (span / max(n - 1, 1)))
    return [np.array([x, y]) for y in axes[1] for x in axes[0]]


def reachable_spots(kin: ArmKinematics, layout: CellLayout, release_z: float) -> list[FloatArray]:
    """The grid's spots a vertical release at height ``release_z`` [m] reaches from observe (the
    bin's centre where none does: the cell check asks for that one)."""
    observe = np.array(kin.spec.observe)
    T_observe = kin.fk(observe)
    yaw = float(np.arctan2(T_observe[1, 0], T_observe[0, 0]))
    spots = []
    for xy in spot_grid(layout):
        try:
            solve_top_down(kin, np.array([*xy, release_z]), yaw, observe)
        except MotionError:
            continue
        spots.append(xy)
    return spots or [np.array(layout.place_bin.center, dtype=float)]


@dataclass(frozen=True)
class PlaceTarget:
    """Where a plan releases: the TCP's point before the place height [m], world, and the height
    of the pile already at that spot [m]."""

    position: FloatArray
    pile_m: float


@dataclass
class PlaceFill:
    """The place bin's spots and what the controller let go at each in this scene.

    Attributes:
        spots: (2,) xy of each spot [m], world.
        heights: Sum of the heights of the objects let go at each spot [m].
    """

    spots: list[FloatArray]
    heights: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.heights = self.heights or [0.0] * len(self.spots)

    def choose(self, pending: tuple[int, float] | None = None) -> int:
        """The spot with least on it (the first such in the grid's order), counting ``pending``
        (a spot and the height of an object on its way there, not yet let go)."""
        load = list(self.heights)
        if pending is not None:
            load[pending[0]] += pending[1]
        return int(np.argmin(load))

    def pile_m(self, spot: int, pending: tuple[int, float] | None = None) -> float:
        """How high the objects let go at ``spot`` stand [m] (with ``pending``'s, where it goes
        there)."""
        extra = pending[1] if pending is not None and pending[0] == spot else 0.0
        return self.heights[spot] + extra

    def nearest(self, xy: FloatArray) -> int:
        """The spot nearest to world point ``xy`` [m] (where a release at ``xy`` let go)."""
        return int(np.argmin([float(np.hypot(*(np.asarray(xy[:2]) - s))) for s in self.spots]))

    def released(self, spot: int, height_m: float) -> None:
        """An object ``height_m`` [m] tall was let go at ``spot``."""
        self.heights[spot] += max(height_m, 0.0)
