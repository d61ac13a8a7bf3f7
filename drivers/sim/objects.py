"""The sim object set, in the thesis's three shape classes, and seeded sampling from it.

- ``box``: primitive boxes;
- ``round``: primitive cylinders and spheres;
- ``complex``: meshes shipped with pybullet's data (duck, teddy, lego brick, mug and its
  procedurally generated ``random_urdfs``), rescaled.

Every sampled object is one the cell's gripper can hold: its graspable width (box short side,
cylinder and sphere diameter, a mesh's middle extent) lies in the scene's ``grasp_width_m``,
which defaults to :func:`holdable_widths` of the arm's gripper, as the thesis's object set was
chosen for its gripper.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from core.errors import DriverError
from core.gripper import GripperSpec

ObjectClass = Literal["box", "round", "complex"]
OBJECT_CLASSES: tuple[ObjectClass, ...] = ("box", "round", "complex")

# Meshes in pybullet_data used for the complex class; random_urdfs/NNN are its procedural set.
NAMED_MESHES: tuple[str, ...] = (
    "duck_vhacd.urdf",
    "teddy_vhacd.urdf",
    "lego/lego.urdf",
    "objects/mug.urdf",
)
N_RANDOM_URDFS = 1000

# What a parallel gripper holds, as perception validates it (perception/validation.py): the fingers
# close at least SQUEEZE_M on an object after crossing the contact margin left each side.
SQUEEZE_M = 0.008  # perception's MIN_SQUEEZE_M [m]
MEASURE_SLACK_M = 0.002  # beyond the squeeze: what perception's width measurement may be off [m]
OPEN_MARGIN_M = 0.010  # the open fingers stay this much wider than the widest object [m]
RESTING_SHARE = 0.85  # widest object / (opening - margin): a resting pose seen from above still fits
MAX_ASSET_DRAWS = 20  # assets drawn for one object before its size range is called unholdable

Widths = tuple[float, float]
ExtentsOf = Callable[[str, str], npt.NDArray[np.float64]]  # (shape, asset) -> (3,) extents at scale 1 [m]

DENSITY_KG_M3 = 350.0  # light packaging and plastic parts, ~ the thesis's objects
MASS_RANGE_KG = (0.03, 0.4)


@dataclass(frozen=True)
class ObjectSpec:
    """One object to spawn.

    Attributes:
        name: Human-readable name, unique within a scene (``box_3``, ``duck_vhacd_1``...).
        object_class: Shape class (box, round, complex).
        shape: ``box``, ``cylinder``, ``sphere``, ``urdf`` or ``mesh``.
        size: Primitive dimensions [m]: box full extents (x, y, z); cylinder (radius, length, 0);
            sphere (radius, 0, 0); for ``urdf`` and ``mesh``: (target largest extent, widest and
            narrowest middle extent the gripper must span) — the scale is derived at spawn
            (:func:`mesh_scale`).
        asset: For ``urdf``: a pybullet_data-relative or absolute URDF path; for ``mesh``: an
            OBJ or STL path; else "".
        rgba: Colour.
    """

    name: str
    object_class: ObjectClass
    shape: str
    size: tuple[float, float, float]
    asset: str
    rgba: tuple[float, float, float, float]

    @property
    def mass(self) -> float:
        """Mass [kg] from the volume of the primitive (or of the bounding sphere for meshes)."""
        if self.shape == "box":
            volume = self.size[0] * self.size[1] * self.size[2]
        elif self.shape == "cylinder":
            volume = np.pi * self.size[0] ** 2 * self.size[1]
        elif self.shape == "sphere":
            volume = 4.0 / 3.0 * np.pi * self.size[0] ** 3
        else:
            volume = 0.25 * self.size[0] ** 3
        return float(np.clip(volume * DENSITY_KG_M3, *MASS_RANGE_KG))


def holdable_widths(gripper: GripperSpec) -> Widths:
    """(narrowest, widest) graspable width [m] of an object ``gripper`` can hold.

    Narrowest: the closed width plus the squeeze perception asks for (it compares the opening,
    the object plus a contact margin each side, against the closed width plus the squeeze and
    both margins) and a little slack for its measurement. Widest: the share of the opening
    (less a margin) that leaves every resting pose one horizontal width within the stroke.
    """
    return (  # to the micrometre, so a resolved config reads as the figures do
        round(gripper.closed_width_m + SQUEEZE_M + MEASURE_SLACK_M, 6),
        round(RESTING_SHARE * (gripper.max_width_m - OPEN_MARGIN_M), 6),
    )


def within(lo: float, hi: float, widths: Widths) -> Widths:
    """The range ``lo``-``hi`` [m] clipped into ``widths``: the gripper's bounds come first."""
    w_lo, w_hi = widths
    return min(max(lo, w_lo), w_hi), max(min(hi, w_hi), w_lo)


def mesh_scale(extents: npt.NDArray[np.float64], size: tuple[float, float, float]) -> float:
    """Scale of a mesh with ``extents`` (3,) [m] at scale 1 for an ``ObjectSpec.size``:
    its longest extent at the target, then its middle extent brought into the width range."""
    scale = size[0] / float(extents.max())
    middle = float(np.sort(extents)[1]) * scale
    if middle > size[1]:
        scale *= size[1] / middle
    elif middle < size[2]:
        scale *= size[2] / middle
    return scale


def draw_asset(
    rng: np.random.Generator,
    draw: Callable[[], str],
    shape: str,
    size_range: tuple[float, float],
    widths: Widths,
    extents_of: ExtentsOf,
) -> str:
    """An asset from ``draw`` whose middle extent reaches the narrowest width while its longest
    stays within ``size_range`` [m] (a thin stick scaled up to the gripper's closed width would
    outgrow the bin); others are drawn again.

    Raises:
        DriverError: ``MAX_ASSET_DRAWS`` draws found none.
    """
    tried = []
    for _ in range(MAX_ASSET_DRAWS):
        asset = draw()
        extents = extents_of(shape, asset)
        if float(np.sort(extents)[1]) / float(extents.max()) * size_range[1] >= widths[0]:
            return asset
        tried.append(asset)
    raise DriverError(
        "world",
        f"no asset of {', '.join(sorted(set(tried))[:3])}... is {1000 * widths[0]:.0f} mm across "
        f"with its longest side within {1000 * size_range[1]:.0f} mm: widen the entry's size_m",
    )


def random_colour(rng: np.random.Generator) -> tuple[float, float, float, float]:
    """An opaque colour away from black and white."""
    r, g, b = rng.uniform(0.15, 0.95, size=3)
    return (float(r), float(g), float(b), 1.0)


def sample_object(
    rng: np.random.Generator,
    object_class: ObjectClass,
    index: int,
    widths: Widths,
    size_range: tuple[float, float],
    extents_of: ExtentsOf,
) -> ObjectSpec:
    """Draw one object of ``object_class``.

    Args:
        rng: The scene's generator; the same draws give the same object.
        index: Position in the scene, used to make the name unique.
        widths: (narrowest, widest) graspable width [m] (:func:`holdable_widths`).
        size_range: (smallest, largest) extent of the object's longest side [m].
        extents_of: A mesh's extents at scale 1 (the world measures them).

    Raises:
        DriverError: No mesh of the class can be held within ``size_range``.
    """
    w_lo, grip = widths
    lo, hi = max(size_range[0], w_lo), max(size_range[1], w_lo)  # the longest side spans the fingers
    if object_class == "box":
        long_side = rng.uniform(lo, hi)
        short_side = rng.uniform(max(min(lo, grip) * 0.7, w_lo), min(grip, long_side))
        # On its side it is grasped across its height: that too lies within the widths.
        height = rng.uniform(max(0.02, w_lo), max(min(0.06, long_side, grip), w_lo))
        return ObjectSpec(
            f"box_{index}", "box", "box", (long_side, short_side, height), "", random_colour(rng)
        )
    if object_class == "round":
        radius = rng.uniform(max(0.35 * min(lo, grip), 0.5 * w_lo), 0.5 * grip)
        if rng.random() < 0.25:
            return ObjectSpec(
                f"sphere_{index}", "round", "sphere", (radius, 0.0, 0.0), "", random_colour(rng)
            )
        length = rng.uniform(max(lo, 2.2 * radius), hi)
        return ObjectSpec(
            f"cylinder_{index}", "round", "cylinder", (radius, length, 0.0), "", random_colour(rng)
        )

    def draw() -> str:
        if rng.random() < 0.4:
            return NAMED_MESHES[int(rng.integers(len(NAMED_MESHES)))]
        number = int(rng.integers(N_RANDOM_URDFS))
        return f"random_urdfs/{number:03d}/{number:03d}.urdf"

    urdf = draw_asset(rng, draw, "urdf", (lo, hi), widths, extents_of)
    stem = urdf.split("/")[-1].removesuffix(".urdf")
    target = rng.uniform(lo, hi)
    return ObjectSpec(f"{stem}_{index}", "complex", "urdf", (target, grip, w_lo), urdf, random_colour(rng))
