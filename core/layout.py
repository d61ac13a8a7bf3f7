"""The cell's fixed geometry: table, pick bin, place bin and camera mount.

One description serves the simulator (which builds it), the planner (which checks collisions
against it) and a real cell (where it is measured). World frame: table top at z = 0.
"""

from __future__ import annotations

import itertools
from typing import Annotated

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core.params import StrictParams

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Length = Annotated[float, Field(gt=0.0)]  # a size: strictly positive [m]
Size2 = tuple[Length, Length]
Size3 = tuple[Length, Length, Length]


class BinParams(StrictParams):
    """An open box on the table. Sizes are inner dimensions [m]."""

    center: Vec2 = Field(description="xy of the bin floor's centre in the world [m]")
    inner_size: Size2 = (0.40, 0.30)
    wall_height: float = Field(0.10, gt=0.0, le=0.5)
    wall_thickness: float = Field(0.01, gt=0.0, le=0.1)
    floor_thickness: float = Field(0.01, gt=0.0, le=0.1)
    rgba: tuple[float, float, float, float] = (0.55, 0.55, 0.6, 1.0)

    def inner_corners(self) -> npt.NDArray[np.float64]:
        """(8, 3) the bin's inner corners at its floor and at its rim [m], world."""
        hx, hy = self.inner_size[0] / 2, self.inner_size[1] / 2
        heights = (self.floor_thickness, self.floor_thickness + self.wall_height)
        return np.array(
            [
                [self.center[0] + sx * hx, self.center[1] + sy * hy, z]
                for sx, sy in itertools.product((-1, 1), (-1, 1))
                for z in heights
            ]
        )


class BoxParams(StrictParams):
    """A static box: centre [m] and full extents [m] (e.g. the camera mount)."""

    center: Vec3
    size: Size3


class CellLayout(StrictParams):
    table_size: Size3 = Field((1.6, 1.6, 0.05), description="full extents [m]; its top is z = 0")
    table_center: Vec2 = (0.3, 0.0)
    pick_bin: BinParams = BinParams(center=(0.45, -0.25))
    place_bin: BinParams = BinParams(center=(0.45, 0.30), inner_size=(0.30, 0.25))
    obstacles: tuple[BoxParams, ...] = ()
