"""The sim object set, in the thesis's three shape classes, and seeded sampling from it.

- ``box``: primitive boxes;
- ``round``: primitive cylinders and spheres;
- ``complex``: meshes shipped with pybullet's data (duck, teddy, lego brick, mug and its
  procedurally generated ``random_urdfs``), rescaled.

Every sampled object has at least one horizontal dimension the gripper can span
(``max_grasp_width``), as the thesis's object set did for its gripper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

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
            sphere (radius, 0, 0); for ``urdf`` and ``mesh``: (target largest extent, widest
            middle extent the gripper must span, 0) — the scale is derived at spawn.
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


def random_colour(rng: np.random.Generator) -> tuple[float, float, float, float]:
    """An opaque colour away from black and white."""
    r, g, b = rng.uniform(0.15, 0.95, size=3)
    return (float(r), float(g), float(b), 1.0)


def sample_object(
    rng: np.random.Generator,
    object_class: ObjectClass,
    index: int,
    max_grasp_width: float,
    size_range: tuple[float, float],
) -> ObjectSpec:
    """Draw one object of ``object_class``.

    Args:
        rng: The scene's generator; the same draws give the same object.
        index: Position in the scene, used to make the name unique.
        max_grasp_width: Widest opening the gripper can grasp across [m].
        size_range: (smallest, largest) extent of the object's longest side [m].
    """
    lo, hi = size_range
    grip = 0.85 * max_grasp_width
    if object_class == "box":
        long_side = rng.uniform(lo, hi)
        short_side = rng.uniform(min(lo, grip) * 0.7, min(grip, long_side))
        height = rng.uniform(0.02, min(0.06, long_side))
        return ObjectSpec(
            f"box_{index}", "box", "box", (long_side, short_side, height), "", random_colour(rng)
        )
    if object_class == "round":
        radius = rng.uniform(0.35 * min(lo, grip), 0.5 * grip)
        if rng.random() < 0.25:
            return ObjectSpec(
                f"sphere_{index}", "round", "sphere", (radius, 0.0, 0.0), "", random_colour(rng)
            )
        length = rng.uniform(max(lo, 2.2 * radius), hi)
        return ObjectSpec(
            f"cylinder_{index}", "round", "cylinder", (radius, length, 0.0), "", random_colour(rng)
        )
    if rng.random() < 0.4:
        urdf = NAMED_MESHES[int(rng.integers(len(NAMED_MESHES)))]
    else:
        number = int(rng.integers(N_RANDOM_URDFS))
        urdf = f"random_urdfs/{number:03d}/{number:03d}.urdf"
    stem = urdf.split("/")[-1].removesuffix(".urdf")
    target = rng.uniform(lo, hi)
    return ObjectSpec(f"{stem}_{index}", "complex", "urdf", (target, grip, 0.0), urdf, random_colour(rng))
