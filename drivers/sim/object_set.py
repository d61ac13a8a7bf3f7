"""Object sets declared in config: primitives with size ranges, pybullet_data assets, own files.

A scene's ``object_set`` lists entries; each object of a scene draws one entry (probability in
proportion to ``weight``), then its size and colour, from the scene's seeded generator. Without
an ``object_set`` the scene draws from the built-in classes of :mod:`drivers.sim.objects`.

Entry kinds:
- ``box``, ``cylinder``, ``sphere``: primitives; ``size_m`` is the range of the longest side
  (box long side, cylinder length, sphere diameter); boxes also take ``height_m``;
- ``pybullet_data``: URDFs shipped with pybullet's data, by relative path or glob
  (``random_urdfs/*/*.urdf``), rescaled so the longest extent falls in ``size_m``;
- ``urdf`` and ``mesh``: the user's own URDF or mesh file (OBJ, STL), same rescaling; a relative
  ``path`` is taken from the file that declares it (the suite loader resolves it).

Every drawn object is one the gripper can hold: its graspable width (box short side and height,
cylinder and sphere diameter, a mesh's middle extent) lies in the scene's ``grasp_width_m``; an
entry's size range is clipped into it (the gripper's bounds come first, so the longest side of a
box, for one, grows to the narrowest width where its range starts below it).
"""

from __future__ import annotations

import glob
from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np
import pybullet_data
from pydantic import Field, model_validator

from core.params import StrictParams
from drivers.sim.objects import ExtentsOf, ObjectClass, ObjectSpec, Widths, draw_asset, random_colour, within

EntryKind = Literal["box", "cylinder", "sphere", "pybullet_data", "urdf", "mesh"]
DEFAULT_CLASS: dict[str, ObjectClass] = {
    "box": "box",
    "cylinder": "round",
    "sphere": "round",
    "pybullet_data": "complex",
    "urdf": "complex",
    "mesh": "complex",
}
MESH_SUFFIXES = (".obj", ".stl")


@cache
def pybullet_assets(pattern: str) -> tuple[str, ...]:
    """pybullet_data-relative paths matching ``pattern``, sorted (so draws are reproducible)."""
    root = Path(pybullet_data.getDataPath())
    return tuple(sorted(str(Path(m).relative_to(root)) for m in glob.glob(str(root / pattern))))


class ObjectEntry(StrictParams):
    """One kind of object in an object set."""

    kind: EntryKind
    object_class: ObjectClass | None = Field(
        None, description="box | round | complex for the report; default from the kind"
    )
    weight: float = Field(1.0, gt=0.0, description="relative probability of drawing this entry")
    size_m: tuple[float, float] = Field((0.035, 0.10), description="range of the longest side or extent [m]")
    height_m: tuple[float, float] = Field((0.02, 0.06), description="boxes: range of the height [m]")
    names: tuple[str, ...] = Field((), description="pybullet_data: relative URDF paths or globs")
    path: str = Field("", description="urdf | mesh: the file; relative to the declaring file")
    rgba: tuple[float, float, float, float] | None = Field(None, description="fixed colour; default random")

    @model_validator(mode="after")
    def _check(self) -> ObjectEntry:
        for name, (lo, hi) in (("size_m", self.size_m), ("height_m", self.height_m)):
            if not 0.0 < lo <= hi:
                raise ValueError(f"{name} must be 0 < min <= max, got {[lo, hi]}")
        if self.kind == "pybullet_data":
            if not self.names:
                raise ValueError("a pybullet_data entry needs 'names' (relative URDF paths or globs)")
            missing = [n for n in self.names if not pybullet_assets(n)]
            if missing:
                raise ValueError(f"not in pybullet_data: {', '.join(missing)}")
        elif self.kind in ("urdf", "mesh"):
            if not self.path:
                raise ValueError(f"a {self.kind} entry needs 'path'")
            file = Path(self.path)
            if not file.is_file():
                raise ValueError(f"{self.kind} file not found: {file}")
            if self.kind == "mesh" and file.suffix.lower() not in MESH_SUFFIXES:
                raise ValueError(f"mesh must be one of {', '.join(MESH_SUFFIXES)}, got {file.name}")
        elif self.names or self.path:
            raise ValueError(f"a {self.kind} entry takes sizes, not 'names' or 'path'")
        return self

    @property
    def shape_class(self) -> ObjectClass:
        return self.object_class or DEFAULT_CLASS[self.kind]

    def assets(self) -> tuple[str, ...]:
        """The files this entry draws from (empty for primitives)."""
        if self.kind == "pybullet_data":
            return tuple(a for n in self.names for a in pybullet_assets(n))
        return (self.path,) if self.path else ()


def draw_object(
    rng: np.random.Generator,
    entries: tuple[ObjectEntry, ...],
    index: int,
    widths: Widths,
    extents_of: ExtentsOf,
) -> ObjectSpec:
    """One object from the set: entry by weight, then its size and colour.

    Args:
        widths: (narrowest, widest) graspable width [m] (:func:`drivers.sim.objects.holdable_widths`).
        extents_of: A mesh's extents at scale 1 (the world measures them).

    Raises:
        DriverError: No asset of a mesh entry can be held within its ``size_m``.
    """
    weights = np.array([e.weight for e in entries])
    entry = entries[int(rng.choice(len(entries), p=weights / weights.sum()))]
    w_lo, grip = widths
    lo, hi = max(entry.size_m[0], w_lo), max(entry.size_m[1], w_lo)  # the longest spans the fingers
    colour = entry.rgba or random_colour(rng)
    cls = entry.shape_class
    if entry.kind == "box":
        long_side = rng.uniform(lo, hi)
        short_side = rng.uniform(max(min(lo, grip) * 0.7, w_lo), min(grip, long_side))
        h_lo, h_hi = entry.height_m
        # On its side it is grasped across its height: that too lies within the widths.
        height = rng.uniform(max(min(h_lo, grip), w_lo), max(min(h_hi, grip), w_lo))
        return ObjectSpec(f"box_{index}", cls, "box", (long_side, short_side, height), "", colour)
    if entry.kind == "sphere":
        radius = rng.uniform(*within(lo, hi, widths)) / 2
        return ObjectSpec(f"sphere_{index}", cls, "sphere", (radius, 0.0, 0.0), "", colour)
    if entry.kind == "cylinder":
        radius = rng.uniform(max(0.35 * min(lo, grip), 0.5 * w_lo), 0.5 * grip)
        length = rng.uniform(max(lo, 2.2 * radius), max(hi, 2.2 * radius))
        return ObjectSpec(f"cylinder_{index}", cls, "cylinder", (radius, length, 0.0), "", colour)
    assets = entry.assets()
    shape = "mesh" if entry.kind == "mesh" else "urdf"
    asset = draw_asset(
        rng, lambda: assets[int(rng.integers(len(assets)))], shape, (lo, hi), widths, extents_of
    )
    stem = Path(asset).stem
    return ObjectSpec(f"{stem}_{index}", cls, shape, (rng.uniform(lo, hi), grip, w_lo), asset, colour)
