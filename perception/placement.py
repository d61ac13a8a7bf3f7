"""Placing the hand at the candidates that passed the image checks: vertical, tilted or flush.

For each candidate the gripper model goes to its world pose (:mod:`perception.hand_fit`):

1. **vertical** — the TCP ``approach_depth`` below the object's top, lifted clear of the floor
   and, where the palm or a finger would dip into what depth sees and the grip allows (the
   fingertips stay ``min_grip_depth_m`` below the top), lifted clear of that too;
2. **tilted** — for regions no vertical grasp fits: tilts about the closing axis in steps of
   ``tilt_step_deg`` up to ``max_tilt_deg``, smallest first, both ways. The closing direction
   (and so the antipodal contacts) is kept; the palm swings away from a wall or a taller
   neighbour. At most ``TILT_CANDIDATES`` per region, those whose fingertips are inside the
   walls (a tilt about the TCP, 10 mm above the tips, moves them 4 mm at most: it cannot take a
   tip out of a wall it is in); a region keeps the
   candidates that fit at the smallest tilt any of them fits at;
3. **flush** — a candidate whose fingertip would enter a wall, closing across that wall: the
   wall-side finger is moved in to run along the wall (``flush_wall_margin_m`` off it) and
   the opening shrinks by as much, when that leaves it at least ``flush_contact_m`` off the
   object (the trimming left ``contact_margin_m``); vertical first, then tilted (in a corner
   the palm may have to lean away from the other wall); checked with the same model.

What fits is returned as a :class:`GraspPose` (score 0 until ranked); the rest are BIN_WALL or
HAND_COLLISION rejections.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core import RGBDFrame
from core.gripper import TIP_BELOW_TCP_M, grasp_frames
from perception.geometry import rect_world
from perception.hand_fit import FIT_OK, FIT_SURFACE, FIT_WALL, HandFit
from perception.types import GraspKind, GraspPose, GraspRect, Region, Reject, Rejected

FloatArray = npt.NDArray[np.float64]
RISE_SLACK_M = 0.001  # a hand lifted clear of a surface goes this much further [m]
TILT_CANDIDATES = 8  # a region's candidates searched for a tilt when no vertical grasp fits it
FLUSH_EPS_M = 2e-4  # a flush finger is placed this much inside its margin (rounding) [m]
FLUSH_MIN_COS = np.cos(np.deg2rad(30.0))  # a flush grasp closes within 30 degrees of the wall's normal


def tilt_steps(max_tilt_deg: float, step_deg: float) -> FloatArray:
    """The tilts searched after vertical [rad]: +-step, +-2 step, ... up to the largest, smallest first."""
    if max_tilt_deg <= 0.0:
        return np.zeros(0)
    steps = np.arange(step_deg, max_tilt_deg + 1e-9, step_deg)
    return np.deg2rad(np.stack([steps, -steps], axis=1).ravel())


@dataclass(frozen=True)
class Placed:
    """Poses of some candidates: (M, 4, 4) TCP poses, ``FIT_*`` codes, approach depths [m]."""

    T: FloatArray
    codes: npt.NDArray[np.int8]
    depth: FloatArray


class HandPlacer:
    """The hand at one frame's candidates (rects that passed the image checks)."""

    def __init__(
        self,
        passed: list[tuple[GraspRect, Region, float]],
        frame: RGBDFrame,
        fit: HandFit,
        static: npt.NDArray[np.float32] | None,
    ) -> None:
        self.passed, self.frame, self.fit, self.static = passed, frame, fit, static
        rects = [p[0] for p in passed]
        top_depth = np.array([p[1].top_depth for p in passed])
        self.top, self.yaw, self.opening = rect_world(
            rects, top_depth, frame.T_world_camera, frame.intrinsics
        )
        self.depth_in = np.array([p[2] for p in passed])
        self.region = np.array([p[1].label for p in passed])
        self.T_camera_world: FloatArray = np.asarray(np.linalg.inv(frame.T_world_camera), dtype=np.float64)
        # The TCP may rise until the fingertips are only ``min_grip_depth_m`` below the object's top.
        self.spare = self.depth_in + TIP_BELOW_TCP_M - fit.params.min_grip_depth_m
        # Camera depth per metre of lift: the cosine of the camera's axis to world -z.
        self.down = max(-frame.T_world_camera[2, 2], 0.1)

    def _gap(self, T: FloatArray, opening: FloatArray) -> FloatArray:
        f = self.frame
        return self.fit.surface_gap(T, opening, f.depth, self.T_camera_world, f.intrinsics, self.static)

    def place(
        self,
        index: npt.NDArray[np.intp],
        tilt: FloatArray,
        shift: FloatArray | None = None,
        opening: FloatArray | None = None,
        wall_margin_m: float | None = None,
    ) -> Placed:
        """Candidates ``index`` at ``tilt`` [rad], their TCP moved ``shift`` [m] along the closing
        axis and the fingers at ``opening`` [m] where given; lifted off the floor and, where the
        palm or a finger would dip into a surface and the grip allows, lifted clear of it."""
        opening = self.opening[index] if opening is None else opening
        tcp = self.top[index] - np.outer(self.depth_in[index], [0.0, 0.0, 1.0])
        T = grasp_frames(tcp, self.yaw[index], tilt)
        if shift is not None:
            T[:, :3, 3] += shift[:, None] * T[:, :3, 0]
        lift = self.fit.floor_lift(T, opening)
        T[:, 2, 3] += lift
        gap = self._gap(T, opening)
        can_rise = (gap > 0.0) & (gap / self.down + RISE_SLACK_M <= self.spare[index] - lift)
        rise = np.where(can_rise, gap / self.down + RISE_SLACK_M, 0.0)
        T[:, 2, 3] += rise
        dips = gap > 0.0
        if can_rise.any():  # risen poses see other pixels: look again
            dips[can_rise] = self._gap(T[can_rise], opening[can_rise]) > 0.0
        walls = self.fit.outside_bin(T, opening, wall_margin_m)
        codes = np.where(walls, FIT_WALL, np.where(dips, FIT_SURFACE, FIT_OK)).astype(np.int8)
        return Placed(T, codes, self.depth_in[index] - lift - rise)

    def run(self) -> tuple[list[GraspPose], list[Rejected]]:
        """Vertical, then tilted, then flush; the fits and the rejections."""
        n = len(self.passed)
        vertical = self.place(np.arange(n), np.zeros(n))
        fits: dict[int, GraspPose] = {}
        for i in np.flatnonzero(vertical.codes == FIT_OK).tolist():
            fits[i] = self._validated(i, vertical, i, 0.0, GraspKind.NORMAL)
        failing = np.flatnonzero(vertical.codes != FIT_OK)
        tips_out = self.fit.tips_outside(vertical.T[failing], self.opening[failing])
        self._tilt(failing[~tips_out], fits)
        self._flush(failing[tips_out], vertical, fits)
        ok: list[GraspPose] = []
        rejected: list[Rejected] = []
        for i, (rect, _, _) in enumerate(self.passed):
            if i in fits:
                ok.append(fits[i])
            elif vertical.codes[i] == FIT_WALL:
                rejected.append(
                    Rejected(rect, Reject.BIN_WALL, "the hand meets a wall, vertical, tilted and flush")
                )
            else:
                rejected.append(
                    Rejected(rect, Reject.HAND_COLLISION, "palm or finger below a surface at every tilt")
                )
        return ok, rejected

    def _validated(
        self, i: int, placed: Placed, k: int, tilt: float, kind: GraspKind, opening: float | None = None
    ) -> GraspPose:
        rect, region, _ = self.passed[i]
        width = float(self.opening[i]) if opening is None else opening
        depth = float(max(placed.depth[k], 0.0))
        T = placed.T[k, :3, 3].copy()
        return GraspPose(T, float(self.yaw[i]), width, depth, region.height, 0.0, rect, tilt, kind)

    def _tilt(self, candidates: npt.NDArray[np.intp], fits: dict[int, GraspPose]) -> None:
        """The tilt search for regions no vertical grasp fits (module docstring, 2)."""
        held = {v.rect.region for v in fits.values()}
        waiting: dict[int, list[int]] = {}
        for i in candidates.tolist():
            label = int(self.region[i])
            if label not in held and len(waiting.setdefault(label, [])) < TILT_CANDIDATES:
                waiting[label].append(i)
        p = self.fit.params
        tilts = tilt_steps(p.max_tilt_deg, p.tilt_step_deg)  # smallest first, both ways
        if not waiting or not len(tilts):
            return
        rows = np.array([i for ids in waiting.values() for i in ids])
        index = np.repeat(rows, len(tilts))
        tilt = np.tile(tilts, len(rows))
        placed = self.place(index, tilt)
        ok = (placed.codes == FIT_OK).reshape(len(rows), len(tilts))
        first = np.where(ok.any(axis=1), ok.argmax(axis=1), len(tilts))  # per row, its first fitting tilt
        magnitude = np.abs(np.append(tilts, np.inf))[first]
        for label in waiting:
            mine = np.flatnonzero(self.region[rows] == label)
            best = magnitude[mine].min()
            for row in mine[magnitude[mine] == best].tolist() if np.isfinite(best) else []:
                k = row * len(tilts) + int(first[row])
                fits[int(rows[row])] = self._validated(
                    int(rows[row]), placed, k, float(tilt[k]), GraspKind.TILTED
                )

    def _flush(self, candidates: npt.NDArray[np.intp], vertical: Placed, fits: dict[int, GraspPose]) -> None:
        """Flush grasps for candidates with a fingertip in a wall (module docstring, 3)."""
        bin_bounds, p = self.fit.bin, self.fit.params
        if bin_bounds is None or not len(candidates):
            return
        T = vertical.T[candidates]
        closing = T[:, :2, 0]  # (M, 2) the closing axis in the world's xy
        half = 0.5 * self.fit.hand.modelled_width(self.opening[candidates])
        thickness, finger_width = self.fit.hand.spec.finger_size_m[:2]
        best_shift = np.zeros(len(candidates))
        found = np.zeros(len(candidates), dtype=bool)
        # Each wall: its outward normal and where its inner face is (less the flush margin).
        for axis, sign, face in (
            (0, -1.0, bin_bounds.lo[0]),
            (0, 1.0, bin_bounds.hi[0]),
            (1, -1.0, bin_bounds.lo[1]),
            (1, 1.0, bin_bounds.hi[1]),
        ):
            along = closing[:, axis] * sign  # closing axis against the wall's outward normal
            facing = np.abs(along) >= FLUSH_MIN_COS
            side = np.sign(along)  # the finger (+1 right, -1 left) on the wall's side
            # How far the wall-side finger's corner nearest the wall overshoots its face (less the margin).
            outer = (
                T[:, axis, 3] * sign
                + side * along * (half + thickness)
                + np.abs(T[:, axis, 1]) * finger_width / 2
            )
            over = outer - (face * sign - p.flush_wall_margin_m - FLUSH_EPS_M)
            shift = over / np.maximum(np.abs(along), 1e-9)  # along the closing axis [m]
            room = p.contact_margin_m - p.flush_contact_m
            usable = facing & (over > 0.0) & (shift <= room) & ~found
            best_shift = np.where(usable, side * shift, best_shift)
            found |= usable
        if not found.any():
            return
        index = candidates[found]
        # The wall finger moves in by |shift|: the TCP by half of it, away from the wall; in a
        # corner the palm may also have to tilt away from the other wall.
        narrowed = self.opening[index] - np.abs(best_shift[found])
        tilts = np.concatenate([[0.0], tilt_steps(p.max_tilt_deg, p.tilt_step_deg)])
        rows = np.repeat(np.arange(len(index)), len(tilts))
        placed = self.place(
            index[rows],
            np.tile(tilts, len(index)),
            -0.5 * best_shift[found][rows],
            narrowed[rows],
            p.flush_wall_margin_m,
        )
        ok = (placed.codes == FIT_OK).reshape(len(index), len(tilts))
        for row in np.flatnonzero(ok.any(axis=1)).tolist():
            k = row * len(tilts) + int(ok[row].argmax())
            i = int(index[row])
            fits[i] = self._validated(
                i, placed, k, float(tilts[k % len(tilts)]), GraspKind.FLUSH, float(narrowed[row])
            )
