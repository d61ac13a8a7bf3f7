"""The hand model placed at grasp poses in 3-D, checked against the bin and against depth.

Two checks of the one gripper model (:class:`core.gripper.HandModel`, at the grasp's opening
plus its margin, swept along the approach):

- **the bin** (walls and floor from the cell layout, not from depth): every part of the hand
  below the walls' rim (and ``wall_margin_m`` above it) must lie inside the bin's inner volume,
  ``wall_margin_m`` off each wall.
  A box is clipped at the rim plane and the clipped polytope's vertices (the box corners below
  the rim and the edges' crossings of it) are tested against the inner rectangle: exact for a
  box against the convex inner volume, and a few array operations for all grasps at once.
  The fingertips' lowest corner is kept ``floor_margin_m`` above the floor by lifting the TCP
  (:meth:`HandFit.floor_lift`): the approach depth is clamped, never refused.
- **what depth sees** (neighbours, the object's own top, the walls' rims): points on the palm's
  underside (at the grasp, halfway up the approach and at its start) and on the fingers' corners
  (at their upper ends and halfway down) must lie ``surface_margin_m`` nearer the camera than
  the surface seen along their pixel ray; everything below a visible surface is taken as solid.
  Unknown depth (NaN) is free: the fingers' own 50 % valid-depth rule guards the grasp itself.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core import BinParams, CameraIntrinsics
from core.gripper import TIP_BELOW_TCP_M, HandModel
from perception.geometry import project_uv
from perception.gripper import GraspParams
from perception.lines import pixel_indices, read_pixels

FloatArray = npt.NDArray[np.float64]
CORNER_SIGNS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # (8, 3); index 4x + 2y + z
EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1])  # (12, 2)
FIT_OK, FIT_WALL, FIT_SURFACE = 0, 1, 2
STATIC_HEIGHT_M = 0.005  # depth within this of the empty bin's is the bin itself [m]
# The fingers' upper ends, four corners each: side (-1 left, +1 right), inner (0) or outer (1)
# face, and across (-1, +1).
FINGER_SIDE = np.repeat([-1.0, 1.0], 4)
FINGER_FACE = np.tile(np.repeat([0.0, 1.0], 2), 2)
FINGER_ACROSS = np.tile([-1.0, 1.0], 4)
SWEEP_FRACTIONS = (0.0, 0.5, 1.0)  # palm samples along the approach: at the grasp, halfway, its start
FINGER_LEVELS = (0.0, 0.5)  # finger samples: at their upper ends and halfway down to the tips
DENSE_PALM_SPACING_M = 0.01  # a dense palm sample's spacing across the palm, at most [m]


@dataclass(frozen=True)
class BinBounds:
    """The pick bin's inner volume [m], world: xy rectangle, floor top and rim heights."""

    lo: FloatArray
    hi: FloatArray
    floor_z: float
    rim_z: float

    @classmethod
    def of(cls, b: BinParams) -> BinBounds:
        centre, half = np.asarray(b.center, dtype=float), np.asarray(b.inner_size, dtype=float) / 2
        return cls(centre - half, centre + half, b.floor_thickness, b.floor_thickness + b.wall_height)


class HandFit:
    """The hand model's checks at grasp poses: the bin (:meth:`outside_bin`, :meth:`tips_outside`,
    :meth:`floor_lift`) and depth (:meth:`surface_gap`); validation combines them into
    ``FIT_*`` codes."""

    def __init__(self, hand: HandModel, params: GraspParams, bin_bounds: BinBounds | None) -> None:
        self.hand = hand
        self.params = params
        self.bin = bin_bounds
        g = hand.spec
        self._finger_x = g.finger_size_m[0]
        self._finger_y = g.finger_size_m[1]
        self._finger_top = -(g.finger_size_m[2] - TIP_BELOW_TCP_M)  # TCP-frame z where fingers meet the palm
        swept = hand.boxes(0.0)
        self._halves = np.stack([b.half for b in swept])  # (3, 3): palm, left, right
        self._palm_centre = swept[0].centre
        self._finger_z = swept[1].centre[2]
        self._palm_points = self._palm_grid(3, 3)  # (27, 3) TCP frame
        # Pushes (a few poses each) sample the palm every DENSE_PALM_SPACING_M or closer.
        cells = np.ceil(np.array(g.palm_size_m[:2]) / DENSE_PALM_SPACING_M).astype(int) + 1
        self._dense_palm_points = self._palm_grid(int(cells[0]), int(cells[1]))
        # TCP-frame heights of the finger samples of the depth check (FINGER_LEVELS).
        self._finger_heights = tuple(
            self._finger_top + f * (TIP_BELOW_TCP_M - self._finger_top) for f in FINGER_LEVELS
        )

    def _palm_grid(self, nx: int, ny: int) -> FloatArray:
        """(3 nx ny, 3) TCP-frame points on the palm's underside, ``nx`` x ``ny`` across it
        (corners included), at each of the sweep's fractions along the approach."""
        px, py, _ = self.hand.spec.palm_size_m
        grid = [(x * px / 2, y * py / 2) for x in np.linspace(-1, 1, nx) for y in np.linspace(-1, 1, ny)]
        top, approach = self._finger_top, self.hand.approach_m
        return np.array([(x, y, top - f * approach) for f in SWEEP_FRACTIONS for x, y in grid])

    def _half_open(self, opening: FloatArray) -> FloatArray:
        return 0.5 * self.hand.modelled_width(opening)

    def _box_centres(self, opening: FloatArray) -> FloatArray:
        """(N, 3, 3) centres of palm, left and right finger (swept) in the TCP frame [m]."""
        n = len(opening)
        x = self._half_open(opening) + self._finger_x / 2
        out = np.empty((n, 3, 3))
        out[:, 0] = self._palm_centre
        out[:, 1, 0], out[:, 2, 0] = -x, x
        out[:, 1:, 1] = 0.0
        out[:, 1:, 2] = self._finger_z
        return out

    def floor_lift(self, T: FloatArray, opening: FloatArray) -> FloatArray:
        """(N,) how far [m] each TCP must rise for the lowest fingertip corner to clear the floor."""
        if self.bin is None or not len(T):
            return np.zeros(len(T))
        inner = self._half_open(opening)
        xs = np.stack([-inner - self._finger_x, -inner, inner, inner + self._finger_x], axis=1)  # (N, 4)
        # World z of a TCP-frame point is R[2] . p + t_z; the lowest tip corner minimises it.
        r = T[:, 2, :3]
        z_tip = r[:, 2] * TIP_BELOW_TCP_M + np.abs(r[:, 1]) * (-self._finger_y / 2)
        lowest = (xs * r[:, :1]).min(axis=1) + z_tip + T[:, 2, 3]
        return np.maximum(self.bin.floor_z + self.params.floor_margin_m - lowest, 0.0)

    def tips_outside(self, T: FloatArray, opening: FloatArray) -> npt.NDArray[np.bool_]:
        """(N,) a fingertip corner lies below the rim outside the walls' margin: no tilt about
        the closing axis can help (it moves the tips by 10 mm x sin(tilt) at most)."""
        if self.bin is None or not len(T):
            return np.zeros(len(T), dtype=bool)
        tips = self._finger_corners(opening, (TIP_BELOW_TCP_M,))
        world = np.matmul(tips, T[:, :3, :3].transpose(0, 2, 1)) + T[:, None, :3, 3]
        inside = self._inside(world, self.params.wall_margin_m)
        return np.asarray(((world[..., 2] < self.bin.rim_z) & ~inside).any(axis=1))

    def outside_bin(
        self, T: FloatArray, opening: FloatArray, margin_m: float | None = None
    ) -> npt.NDArray[np.bool_]:
        """(N,) the swept hand meets a wall (leaves the inner volume below the rim, ``margin_m``
        off the walls, default ``wall_margin_m``).

        Each box's world bounding box settles most poses at once (inside the walls, or above
        the rim); only the rest get the exact clipped-box test.
        """
        n = len(T)
        if self.bin is None or not n:
            return np.zeros(n, dtype=bool)
        R = T[:, :3, :3]
        local = self._box_centres(opening)  # (N, 3, 3)
        centre = np.matmul(local, R.transpose(0, 2, 1)) + T[:, None, :3, 3]
        extent = np.matmul(self._halves, np.abs(R).transpose(0, 2, 1))  # (N, 3, 3) half sizes, world
        m = self.params.wall_margin_m if margin_m is None else margin_m
        lo, hi = centre - extent, centre + extent
        clear = (lo[..., 2] >= self.bin.rim_z + m) | (
            (lo[..., 0] >= self.bin.lo[0] + m)
            & (lo[..., 1] >= self.bin.lo[1] + m)
            & (hi[..., 0] <= self.bin.hi[0] - m)
            & (hi[..., 1] <= self.bin.hi[1] - m)
        )
        out = np.zeros(n, dtype=bool)
        unsure = np.flatnonzero(~clear.all(axis=1))
        if len(unsure):
            out[unsure] = self._clipped_outside(R[unsure], centre[unsure], m)
        return out

    def _clipped_outside(self, R: FloatArray, centre: FloatArray, margin_m: float) -> npt.NDArray[np.bool_]:
        """The exact test for (M,) poses: world box centres (M, 3, 3), rotations (M, 3, 3)."""
        assert self.bin is not None
        offsets = np.matmul(self._halves[:, None, :] * CORNER_SIGNS, R[:, None].transpose(0, 1, 3, 2))
        world = centre[:, :, None, :] + offsets  # (M, 3, 8, 3)
        rim = self.bin.rim_z + margin_m  # the margin above the rim too: the wall's top is a wall
        below = world[..., 2] < rim
        bad = below & ~self._inside(world, margin_m)
        a, b = world[:, :, EDGES[:, 0]], world[:, :, EDGES[:, 1]]  # (M, 3, 12, 3)
        za, zb = a[..., 2], b[..., 2]
        crosses = (za < rim) != (zb < rim)
        t = np.where(crosses, (rim - za) / np.where(crosses, zb - za, 1.0), 0.0)
        at_rim = a + t[..., None] * (b - a)
        bad_edge = crosses & ~self._inside(at_rim, margin_m)
        return np.asarray(bad.any(axis=(1, 2)) | bad_edge.any(axis=(1, 2)))

    def _inside(self, p: FloatArray, m: float) -> npt.NDArray[np.bool_]:
        assert self.bin is not None
        lo, hi = self.bin.lo + m, self.bin.hi - m
        x, y = p[..., 0], p[..., 1]
        return np.asarray((x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]))

    def _finger_corners(self, opening: FloatArray, heights: tuple[float, ...]) -> FloatArray:
        """(N, 8 x len(heights), 3) both fingers' four corners at each TCP-frame height [m]."""
        out = np.empty((len(opening), len(FINGER_SIDE) * len(heights), 3))
        self._write_finger_corners(out, opening, heights)
        return out

    def _write_finger_corners(self, out: FloatArray, opening: FloatArray, heights: tuple[float, ...]) -> None:
        """:meth:`_finger_corners` written into ``out`` (N, 8 x len(heights), 3)."""
        k = len(FINGER_SIDE)
        x = FINGER_SIDE * self._half_open(opening)[:, None] + FINGER_SIDE * FINGER_FACE * self._finger_x
        for i, z in enumerate(heights):
            out[:, i * k : (i + 1) * k, 0] = x
            out[:, i * k : (i + 1) * k, 1] = FINGER_ACROSS * self._finger_y / 2
            out[:, i * k : (i + 1) * k, 2] = z

    def _depth_points(self, opening: FloatArray, dense: bool = False) -> FloatArray:
        """(N, 43, 3) TCP-frame samples: the palm's underside along the sweep (27; ``dense``: every
        ``DENSE_PALM_SPACING_M`` or closer), the fingers' corners at their upper ends and halfway
        down (16; a tilted finger leans over what the fingertips' footprint does not cover).
        Written into one array (no broadcast palm and concatenation)."""
        points = self._dense_palm_points if dense else self._palm_points
        p = len(points)
        out = np.empty((len(opening), p + len(FINGER_SIDE) * len(self._finger_heights), 3))
        out[:, :p] = points
        self._write_finger_corners(out[:, p:], opening, self._finger_heights)
        return out

    def surface_gap(
        self,
        T: FloatArray,
        opening: FloatArray,
        depth: npt.NDArray[np.float32],
        T_camera_world: FloatArray,
        K: CameraIntrinsics,
        static: npt.NDArray[np.float32] | None = None,
        dense: bool = False,
    ) -> FloatArray:
        """(N,) how far [m] the hand's lowest-lying sample dips into the margin above the surface
        seen along its ray (camera depth); 0 or less where every sample is clear. With
        ``static`` (the empty bin's depth) the bin itself is left to :meth:`outside_bin`;
        ``dense`` samples the palm finely (for a few poses: a push's)."""
        if not len(T):
            return np.zeros(0)
        # Camera-frame points straight from the TCP frame: (R_cw R) p + (R_cw t + t_cw).
        R = np.matmul(T_camera_world[:3, :3], T[:, :3, :3])
        t = T[:, :3, 3] @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
        cam = np.matmul(self._depth_points(opening, dense), R.transpose(0, 2, 1)) + t[:, None, :]
        u, v = project_uv(cam, K)
        index, inside = pixel_indices(depth.shape, u, v)
        surface = read_pixels(depth, index, inside, np.nan)
        if static is not None:
            empty = read_pixels(static, index, inside, np.nan)
            with np.errstate(invalid="ignore"):
                surface[empty - surface < STATIC_HEIGHT_M] = np.nan  # the bin: free here
        dip = cam[..., 2] + self.params.surface_margin_m - surface
        # NaN (unknown, or off the image) is free.
        return np.asarray(np.fmax.reduce(dip, axis=1, initial=-np.inf), dtype=float)
