"""Simulator ground truth: where every object is. For scorers and tests only.

The controller never sees this (DESIGN.md section 3): it decides from frames, joint states and
gripper readings. Scenario scoring and tests read it after the fact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from drivers.sim.bullet import p

if TYPE_CHECKING:
    from drivers.sim.world import BinGeometry, SimWorld

Location = Literal["pick_bin", "place_bin", "dropped", "elsewhere"]


@dataclass(frozen=True)
class ObjectTruth:
    """One object's true state.

    Attributes:
        body_id: PyBullet body id.
        name: Scene-unique name.
        object_class: box, round or complex.
        position: (3,) base position in the world [m].
        orientation: (4,) quaternion (x, y, z, w).
        aabb_min, aabb_max: (3,) world axis-aligned bounds [m].
        speed: Linear speed [m/s].
        location: Which container holds it; ``dropped`` means on the table or floor outside
            both bins; ``elsewhere`` means above the table and in neither bin (e.g. held).
    """

    body_id: int
    name: str
    object_class: str
    position: npt.NDArray[np.float64]
    orientation: npt.NDArray[np.float64]
    aabb_min: npt.NDArray[np.float64]
    aabb_max: npt.NDArray[np.float64]
    speed: float
    location: Location


def _inside(bin_: BinGeometry, xyz: npt.NDArray[np.float64]) -> bool:
    half = np.asarray(bin_.inner_size) / 2.0
    dx, dy = np.abs(xyz[:2] - np.asarray(bin_.center))
    return bool(dx <= half[0] and dy <= half[1] and xyz[2] <= bin_.floor_z + bin_.wall_height + 0.05)


class GroundTruth:
    """Read-only view of the objects of a :class:`SimWorld`'s current scene."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world

    def objects(self) -> list[ObjectTruth]:
        """Every object of the current scene, in spawn order."""
        client = self._world.client
        out = []
        for spawned in self._world.scene_objects:
            pos, orn = p.getBasePositionAndOrientation(spawned.body_id, physicsClientId=client)
            lo, hi = p.getAABB(spawned.body_id, physicsClientId=client)
            lin, _ = p.getBaseVelocity(spawned.body_id, physicsClientId=client)
            xyz = np.asarray(pos)
            centre = (np.asarray(lo) + np.asarray(hi)) / 2.0
            if _inside(self._world.pick_bin, centre):
                location: Location = "pick_bin"
            elif _inside(self._world.place_bin, centre):
                location = "place_bin"
            elif np.asarray(lo)[2] < self._world.table_top_z + 0.02:
                location = "dropped"
            else:
                location = "elsewhere"
            out.append(
                ObjectTruth(
                    spawned.body_id,
                    spawned.spec.name,
                    spawned.spec.object_class,
                    xyz,
                    np.asarray(orn),
                    np.asarray(lo),
                    np.asarray(hi),
                    float(np.linalg.norm(lin)),
                    location,
                )
            )
        return out

    def count(self, location: Location) -> int:
        """How many objects are at ``location``."""
        return sum(1 for o in self.objects() if o.location == location)
