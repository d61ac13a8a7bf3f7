"""Where in the place bin the next object goes, and how high what lies there already stands.

Released at one point, a scene's objects stack into a tower: it rises over the rim, the next
object arriving at the rim's height knocks its top off over the wall, and an object let go on it
stays between the open fingers. So releases are spread over a grid of spots about the place
bin's centre (``SPOT_PITCH_M`` apart, ``SPOT_INSET_M`` or more from the walls, each reachable by
a vertical release from observe, the most central first): the next object goes to the spot with
least on it among those with room for it as carried (:meth:`PlaceFill.choose`). The controller
keeps, per spot, the heights of the objects it let go there (each object's top above the pick
bin's floor as perception measured it: its own height, or more where it lay on another). The
release then clears that pile as it clears the rim, within the place height
(:meth:`motion.plan.Carry.release_z`). The estimate only grows: an object that rolled off its
pile leaves the release a little higher than needed.

A scene starts with the place bin empty (a new scene's objects are spawned, or brought, into an
emptied cell).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core import BinParams, CellLayout, FloatArray
from motion.errors import MotionError
from motion.ik import solve_top_down
from motion.kinematics import ArmKinematics

SPOT_PITCH_M = 0.05  # between neighbouring spots [m]
SPOT_INSET_M = 0.03  # the outermost spots' distance from the walls [m]
# An object goes only to a spot at least half its size (as the pick carries it) and this much
# from every wall: one that slips as the arm slows into the release, or bounces, stays in [m].
FIT_MARGIN_M = 0.01


def spot_grid(layout: CellLayout) -> list[FloatArray]:
    """(2,) xy [m] of the spots on ``layout``'s place bin floor: a grid about its centre,
    ``SPOT_PITCH_M`` apart, the outermost ``SPOT_INSET_M`` or more from the walls, the most
    central first."""
    b = layout.place_bin
    axes = []
    for centre, size in zip(b.center, b.inner_size, strict=True):
        m = int(max(size / 2.0 - SPOT_INSET_M, 0.0) // SPOT_PITCH_M)
        axes.append(centre + SPOT_PITCH_M * np.arange(-m, m + 1))
    grid = [np.array([x, y]) for y in axes[1] for x in axes[0]]
    return sorted(grid, key=lambda xy: float(np.hypot(*(xy - np.asarray(b.center)))))


def bin_room(xy: FloatArray, bin_params: BinParams) -> float:
    """How far world point ``xy`` [m] lies inside ``bin_params``'s nearest wall [m] (negative
    outside the bin)."""
    offset = np.abs(np.asarray(xy[:2], dtype=float) - np.asarray(bin_params.center, dtype=float))
    return float(np.min(np.asarray(bin_params.inner_size, dtype=float) / 2.0 - offset))


def wall_distance(xy: FloatArray, layout: CellLayout) -> float:
    """How far world point ``xy`` [m] lies from the nearest wall of ``layout``'s place bin [m]."""
    return bin_room(xy, layout.place_bin)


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
        spots: (2,) xy of each spot [m], world, the most central first.
        room: Each spot's distance from the nearest wall [m].
        heights: Sum of the heights of the objects let go at each spot [m].
    """

    spots: list[FloatArray]
    room: list[float]
    heights: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.heights = self.heights or [0.0] * len(self.spots)

    @classmethod
    def of(cls, spots: list[FloatArray], layout: CellLayout) -> PlaceFill:
        """An empty place bin's fill over ``spots`` (:func:`reachable_spots`)."""
        return cls(list(spots), [wall_distance(xy, layout) for xy in spots])

    def choose(self, half_size_m: float, pending: tuple[int, float] | None = None) -> int:
        """The spot for an object reaching ``half_size_m`` [m] from the TCP: of the spots with
        that much room and ``FIT_MARGIN_M`` more, the one with least on it, the most central
        such (the most central spot where none has the room); ``pending`` is a spot and the
        height of an object on its way there, not yet let go."""
        load = list(self.heights)
        if pending is not None:
            load[pending[0]] += pending[1]
        fits = [i for i, room in enumerate(self.room) if room >= half_size_m + FIT_MARGIN_M]
        return min(fits, key=lambda i: (load[i], i)) if fits else 0

    def pile_m(self, spot: int, pending: tuple[int, float] | None = None) -> float:
        """How high the objects let go at ``spot`` stand [m] (with ``pending``'s, where it goes
        there)."""
        extra = pending[1] if pending is not None and pending[0] == spot else 0.0
        return self.heights[spot] + extra

    def copy(self) -> PlaceFill:
        """The fill as it stands now, apart from later releases."""
        return PlaceFill(list(self.spots), list(self.room), list(self.heights))

    def nearest(self, xy: FloatArray) -> int:
        """The spot nearest to world point ``xy`` [m] (where a release at ``xy`` let go)."""
        return int(np.argmin([float(np.hypot(*(np.asarray(xy[:2]) - s))) for s in self.spots]))

    def released(self, spot: int, height_m: float) -> None:
        """An object ``height_m`` [m] tall was let go at ``spot``."""
        self.heights[spot] += max(height_m, 0.0)
