"""Pushes planned from the depth image: move an object off a wall or out of a squeeze.

A push is the closed hand moved in a straight line (linear push policies, Danielczuk et al.
2018; VPG pushes 10 cm). For a target region it is chosen from five policies, all checked with
the one gripper model (:class:`HandFit`, its palm sampled densely) against the layout's walls and
what depth sees:

- **free space** — fingertips a few millimetres above the floor, the pusher starts behind the
  object and pushes it through its centre along one of ``directions`` headings; the object is
  predicted to slide with the pusher as far as nothing stops it (``distance_m`` at most), and the
  heading that leaves it the most clearance from walls and neighbours is kept (it must gain at
  least ``min_gain_m``);
- **boundary shear** — an object that touches a neighbour, where the pusher cannot get between
  them, is pushed along their boundary or leading up to 35 degrees away from it, from its far
  end, floor-level too. Its gain is not predicted; it ranks after free-space pushes;
- **nudge** — when neither gains anything and nothing presses the object (it stands free, its
  grasps failed), a short floor-level push (``NUDGE_M``), towards the bin's centre first: its
  pose changes, the failure memory forgets it, and fresh grasps come up. Ranked last;
- **wall drag** — an object pressed against a wall or into a corner leaves no room behind it
  for a floor-level pusher. The closed fingertips are set down on its top by the wall,
  ``drag_press_m`` below the top depth sees, and drawn away from the wall(s) (friction on the
  object's top moves it; a round object rolls). It is the last resort, and it needs a gripper
  whose pads give a little: ``drag_press_m: 0`` turns it off (the real configs do; see
  docs/controller.md);
- **gap drag** — the same press and draw along an axis on which a neighbour or a wall leaves no
  room for a finger (packed boxes 8-16 mm apart), until a finger fits on each side
  (:func:`perception.room.finger_room_slides`); only an object whose visible top is one flat
  face (``GAP_DRAG_FLAT_SHARE``): pressed on part of it (a stack's upper box) it would topple.

Where a push may go: the hand lowered at its start must fit the bin and land on nothing but, for
a drag, the target's own top; along the path every pose must stay inside the walls and the
fingers must meet nothing but the target. The controller plans the motion and verifies the
result on the next frame (:func:`perception.change.region_moved`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from pydantic import Field

from core import RGBDFrame
from core.gripper import TIP_BELOW_TCP_M, grasp_frames
from core.params import StrictParams
from core.transforms import transform_points
from perception.geometry import deproject
from perception.hand_fit import HandFit
from perception.room import finger_room_slides, room_ahead, thin_points
from perception.types import Region

FloatArray = npt.NDArray[np.float64]
POINT_STRIDE_PX = 2  # region pixels are sampled every this many pixels for the point sets
PATH_SAMPLES = 6  # poses checked along a push, start and end included
SHEAR_BITE_M = 0.012  # boundary shear: the pusher overlaps the object's far corner this much [m]
DRAG_INSET_M = 0.004  # wall drag: the first fingertip contact this far in from the top's wall-side edge [m]
DRAG_ZONE_M = 0.001  # wall drag: the top the fingertips press on, within the press and this [m]
DRAG_STEP_M = 0.005  # wall drag: the hand moves in from the wall by this much until it fits [m]
DRAG_SHIFTS = 5  # ... this many times at most
DRAG_TOP_PERCENTILE = 95.0  # wall drag: the object's top, as the fingertips meet it
GAP_DRAG_FLAT_SHARE = 0.7  # gap drag: at least this share of the object's points lies on its top
SHEAR_END_M = 0.01  # the object's trailing end: its points this close to the rearmost along the push [m]
SHEAR_ANGLES_DEG = (0.0, 20.0, 35.0)  # boundary shear: headings this far off the boundary, away from it
SWATH_MARGIN_M = 0.003  # the fingers' footprint is checked this much larger each side [m]
ROOM_MARGIN_M = 0.01  # a push stops this short of what its object would run into [m]
MIN_PUSH_M = 0.03  # shorter pushes are not worth the motion [m]
NUDGE_M = 0.03  # a nudge moves its object this far [m]


class PushParams(StrictParams):
    """How pushes are chosen (config ``perception.push``)."""

    distance_m: float = Field(0.08, gt=0.0, le=0.3, description="how far a push moves its object [m]")
    height_m: float = Field(
        0.006, gt=0.0, description="the closed fingertips run this far above the bin's floor [m]"
    )
    start_gap_m: float = Field(0.012, ge=0.0, description="the pusher starts this far off the object [m]")
    directions: int = Field(16, ge=4, le=64, description="free-space headings tried")
    min_gain_m: float = Field(
        0.006, ge=0.0, description="a free-space push must gain this much clearance [m]"
    )
    clearance_cap_m: float = Field(
        0.04, gt=0.0, description="clearance beyond this gains nothing (free enough to grasp) [m]"
    )
    touching_m: float = Field(
        0.008, ge=0.0, description="an object this close to a wall or neighbour is pressed against it [m]"
    )
    drag_press_m: float = Field(
        0.004, ge=0.0, le=0.01, description="wall drag: fingertips this far below the object's top; 0 off [m]"
    )
    drag_distance_m: float = Field(0.04, gt=0.0, le=0.2, description="wall drag: how far [m]")


@dataclass(frozen=True)
class Push:
    """One planned push, world frame.

    Attributes:
        region: Label of the target region in its frame.
        start: (3,) TCP at the push's start, at push height [m].
        end: (3,) TCP at its end [m].
        yaw: Closing axis of the closed hand about world z [rad] (across the push; along it
            for a drag).
        tilt: The hand's tilt about its closing axis [rad] (:func:`core.gripper.grasp_frame`).
        policy: ``free_space``, ``boundary_shear``, ``wall_drag``, ``gap_drag`` or ``nudge``.
        gain_m: Predicted clearance gained by the target (0 for a shear) [m].
        score: What pushes are ranked by (higher first).
    """

    region: int
    start: FloatArray
    end: FloatArray
    yaw: float
    policy: str
    gain_m: float
    score: float
    tilt: float = 0.0

    @property
    def direction(self) -> FloatArray:
        """(2,) unit heading of the push in the world's xy."""
        d = self.end[:2] - self.start[:2]
        return np.asarray(d / max(float(np.linalg.norm(d)), 1e-9))

    def as_json(self) -> dict[str, object]:
        return {
            "region": self.region,
            "start_m": [round(float(x), 4) for x in self.start],
            "end_m": [round(float(x), 4) for x in self.end],
            "yaw_rad": round(self.yaw, 4),
            "tilt_rad": round(self.tilt, 4),
            "policy": self.policy,
            "gain_m": round(self.gain_m, 4),
        }


def region_points(region: Region, frame: RGBDFrame) -> FloatArray:
    """(N, 3) world points of ``region``'s pixels (every ``POINT_STRIDE_PX``-th) with valid depth [m]."""
    x, y, _, _ = region.bbox
    vs, us = np.nonzero(region.mask)
    keep = ((vs % POINT_STRIDE_PX) == 0) & ((us % POINT_STRIDE_PX) == 0)
    vs, us = vs[keep] + y, us[keep] + x
    d = frame.depth[vs, us].astype(float)
    ok = np.isfinite(d)
    if not ok.any():
        return np.zeros((0, 3))
    uv = np.column_stack([us[ok], vs[ok]]).astype(float)
    return transform_points(frame.T_world_camera, deproject(uv, d[ok], frame.intrinsics))


def _in_swath(
    points_xy: FloatArray,
    start: FloatArray,
    end: FloatArray,
    d: FloatArray,
    half_along: float,
    half_across: float,
) -> bool:
    """Does any of ``points_xy`` (N, 2) lie in the closed fingers' footprint swept from ``start``
    to ``end`` along ``d`` (half sizes along and across it, plus ``SWATH_MARGIN_M``) [m]?"""
    if not len(points_xy):
        return False
    rel = points_xy - start[:2]
    along, across = rel @ d, rel @ np.array([-d[1], d[0]])
    length = float((end[:2] - start[:2]) @ d)
    m = SWATH_MARGIN_M
    inside = (
        (along >= -half_along - m) & (along <= length + half_along + m) & (np.abs(across) <= half_across + m)
    )
    return bool(inside.any())


def _clearance(points_xy: FloatArray, obstacles_xy: FloatArray, lo: FloatArray, hi: FloatArray) -> float:
    """Smallest distance [m] from ``points_xy`` (N, 2) to the walls (the rectangle lo-hi) and to
    ``obstacles_xy`` (M, 2); negative where a point is outside the walls."""
    walls = float(np.min(np.concatenate([points_xy - lo, hi - points_xy], axis=1)))
    if not len(obstacles_xy):
        return walls
    gaps = np.linalg.norm(points_xy[:, None, :] - obstacles_xy[None, :, :], axis=2)
    return min(walls, float(gaps.min()))


@dataclass(frozen=True)
class _Candidate:
    """A push before its checks: ranked by ``score``; the hand at ``start`` (2,) [m], the TCP at
    height ``tcp_z`` [m], moving ``travel`` [m] along ``heading`` [rad], its closing axis at
    ``heading + turn`` [rad] and tilted by ``tilt`` [rad] about it (the palm leaning along the
    motion)."""

    score: float
    start: FloatArray
    heading: float
    policy: str
    gain: float
    travel: float
    tcp_z: float
    turn: float = np.pi / 2
    tilt: float = 0.0
    contact: FloatArray | None = None  # (N, 2) what the fingertips must land on (a drag) [m]

    @property
    def d(self) -> FloatArray:
        return np.array([np.cos(self.heading), np.sin(self.heading)])


class PushPlanner:
    """Pushes for one frame's regions, checked with the hand model against the bin and depth."""

    def __init__(
        self, fit: HandFit, params: PushParams, static: npt.NDArray[np.float32] | None = None
    ) -> None:
        """``static``: the empty bin's depth (the background); what depth sees of the bin itself
        is then left to the 3-D wall check, as in grasp validation."""
        if fit.bin is None:
            raise ValueError("pushes need the pick bin's walls (a detector built with the layout)")
        self.fit, self.params, self.static = fit, params, static
        self.bin = fit.bin
        spec = fit.hand.spec
        self.closed = spec.closed_width_m
        fingers = 0.5 * float(fit.hand.modelled_width(np.array(self.closed))) + spec.finger_size_m[0]
        self.half_across = fingers  # the closed fingers side by side, across the push [m]
        self.half_along = 0.5 * spec.finger_size_m[1]  # the fingers' depth along the push [m]
        # Turned a quarter (a drag), the fingers and palm reach this far along the motion [m].
        self.half_open = 0.5 * float(fit.hand.modelled_width(np.array(self.closed)))  # TCP to a finger [m]
        self.tcp_z = self.bin.floor_z + params.height_m + TIP_BELOW_TCP_M
        self.centre = 0.5 * (self.bin.lo + self.bin.hi)  # the bin's centre, world xy [m]

    def pushes(self, frame: RGBDFrame, regions: list[Region], target: Region) -> list[Push]:
        """Feasible pushes of ``target`` among ``regions`` of ``frame``, best first."""
        p = self.params
        points = region_points(target, frame)
        high = points[points[:, 2] > self.bin.floor_z + p.height_m]  # what the pusher meets
        if len(high) < 3:
            return []
        others = [region_points(r, frame) for r in regions if r.label != target.label]
        obstacles = np.concatenate(others) if others else np.zeros((0, 3))
        xy, obstacles_xy = thin_points(high[:, :2]), thin_points(obstacles[:, :2])
        candidates = self._free_space(xy, obstacles_xy)
        normal = self._neighbour_normal(xy, obstacles_xy)
        if normal is not None:
            candidates += self._shears(xy, normal, obstacles_xy)
        if p.drag_press_m > 0.0:
            candidates += self._drags(high, obstacles_xy)
        candidates.sort(key=lambda c: -c.score)
        out: list[Push] = []
        depth_without_target = self._without(frame, target)
        for c in candidates:
            start = np.array([*c.start, c.tcp_z])
            end = start + np.array([*(c.travel * c.d), 0.0])
            floor = c.tcp_z - TIP_BELOW_TCP_M
            in_way = obstacles[obstacles[:, 2] > floor, :2]  # what the fingers would meet
            if c.contact is not None:  # a drag
                # The fingers' footprint along and across the motion: closing along it, or across.
                turned = c.turn == 0.0
                half_along = self.half_across if turned else self.half_along
                half_across = self.half_along if turned else self.half_across
                landing_on = np.zeros((0, 2))  # the fingertips land on the target's top on purpose
            else:
                half_along, half_across = self.half_along, self.half_across
                landing_on = high[:, :2]
            clear = not _in_swath(landing_on, start, start, c.d, half_along, half_across) and not _in_swath(
                in_way, start, end, c.d, half_along, half_across
            )
            yaw = c.heading + c.turn
            if c.contact is not None and not self._on(c.contact, start, yaw):
                continue  # the fingertips would press on nothing
            # A drag's fingertips land on the target's top: only the rest of the scene must be free there.
            landing_depth = depth_without_target if c.contact is not None else frame.depth
            if clear and self._fits(landing_depth, depth_without_target, frame, start, end, yaw, c.tilt):
                out.append(Push(target.label, start, end, yaw, c.policy, c.gain, c.score, c.tilt))
        return out

    def _free_space(self, xy: FloatArray, obstacles_xy: FloatArray) -> list[_Candidate]:
        p, lo, hi = self.params, self.bin.lo, self.bin.hi
        before = _clearance(xy, obstacles_xy, lo, hi)
        centre = xy.mean(axis=0)
        out = []
        for a in np.arange(p.directions) * 2 * np.pi / p.directions:
            d = np.array([np.cos(a), np.sin(a)])
            slide = min(p.distance_m, room_ahead(xy, d, obstacles_xy, lo, hi) - ROOM_MARGIN_M)
            if slide < MIN_PUSH_M:
                continue
            after = _clearance(xy + slide * d, obstacles_xy, lo, hi)
            gain = min(after, p.clearance_cap_m) - min(before, p.clearance_cap_m)
            start = self._start(xy, centre, d, 0.0)
            if gain >= p.min_gain_m:
                out.append(
                    _Candidate(gain, start, float(a), "free_space", gain, slide + p.start_gap_m, self.tcp_z)
                )
            else:  # a nudge: nothing to gain in clearance, but the object's pose changes
                towards_centre = float(d @ (self.centre - centre)) / max(
                    float(np.linalg.norm(self.centre - centre)), 1e-9
                )
                score = -3.0 + 0.1 * towards_centre
                out.append(
                    _Candidate(score, start, float(a), "nudge", 0.0, NUDGE_M + p.start_gap_m, self.tcp_z)
                )
        return out

    def _start(self, xy: FloatArray, centre: FloatArray, d: FloatArray, offset: float) -> FloatArray:
        """Where the pusher's centre starts for a push along ``d`` whose contact line runs
        ``offset`` [m] across ``d`` off ``centre``: behind the object's points in its swath."""
        across = np.array([-d[1], d[0]])
        line = centre + offset * across
        lateral = (xy - line) @ across
        swath = xy[np.abs(lateral) <= self.half_across]
        along = ((swath if len(swath) else xy) - line) @ d
        return np.asarray(line + (float(along.min()) - self.params.start_gap_m - self.half_along) * d)

    def _shears(self, xy: FloatArray, normal: FloatArray, obstacles_xy: FloatArray) -> list[_Candidate]:
        """Boundary-shear pushes: along the boundary with the touching neighbour (``normal``
        points at it), or leading away from it, contact at the far corner of the object's end."""
        p, lo, hi = self.params, self.bin.lo, self.bin.hi
        tangent = np.array([-normal[1], normal[0]])
        out = []
        for t in (tangent, -tangent):
            for angle in np.deg2rad(SHEAR_ANGLES_DEG):
                d = np.cos(angle) * t - np.sin(angle) * normal
                across = np.array([-d[1], d[0]])
                free_side = -float(np.sign(across @ normal) or 1.0)  # across d, away from the neighbour
                # The pusher meets the object's trailing end at its corner away from the
                # neighbour, overlapping it by SHEAR_BITE_M.
                along = xy @ d
                end = xy[along <= along.min() + SHEAR_END_M]
                corner = end[int(np.argmin(end @ normal))]
                slide = min(p.distance_m, room_ahead(xy, d, obstacles_xy, lo, hi) - ROOM_MARGIN_M)
                if slide < MIN_PUSH_M:
                    continue
                start = self._start(xy, corner, d, free_side * (self.half_across - SHEAR_BITE_M))
                score = -1.0 + slide * (1.0 + float(np.sin(angle)))  # below free space; away first
                heading = float(np.arctan2(d[1], d[0]))
                out.append(
                    _Candidate(
                        score, start, heading, "boundary_shear", 0.0, slide + p.start_gap_m, self.tcp_z
                    )
                )
        return out

    def _drags(self, high: FloatArray, obstacles_xy: FloatArray) -> list[_Candidate]:
        """Drags of the object: off the wall(s) it is pressed against (within ``touching_m`` of
        one wall or two, a corner), and along an axis on which a neighbour or a wall leaves too
        little room for a finger (a gap drag, :func:`perception.room.finger_room_slides`)."""
        p, lo, hi = self.params, self.bin.lo, self.bin.hi
        xy = high[:, :2]
        gaps = {
            (1.0, 0.0): float(xy[:, 0].min() - lo[0]),
            (-1.0, 0.0): float(hi[0] - xy[:, 0].max()),
            (0.0, 1.0): float(xy[:, 1].min() - lo[1]),
            (0.0, -1.0): float(hi[1] - xy[:, 1].max()),
        }
        # What the fingertips press on: the object's top within the press (a box's whole top, a
        # lying cylinder's ridge).
        top = float(np.percentile(high[:, 2], DRAG_TOP_PERCENTILE))
        on_top = high[:, 2] >= top - p.drag_press_m - DRAG_ZONE_M
        zone, thinned = high[on_top, :2], thin_points(xy)
        out: list[_Candidate] = []
        inward = [np.array(n) for n, gap in gaps.items() if gap < p.touching_m]
        if inward:
            d = np.sum(inward, axis=0)
            d = d / float(np.linalg.norm(d))
            slide = min(p.drag_distance_m, room_ahead(thinned, d, obstacles_xy, lo, hi) - ROOM_MARGIN_M)
            if slide >= MIN_PUSH_M / 2:
                out += self._drag_at(zone, top, d, slide, "wall_drag", -2.0 + slide)
        if float(np.mean(on_top)) < GAP_DRAG_FLAT_SHARE:
            return out  # pressed on part of it (one box of a stack, a ridge), it would turn or topple
        g = self.fit.params
        spec = self.fit.hand.spec
        for s in finger_room_slides(
            thinned,
            obstacles_xy,
            lo,
            hi,
            finger_room_m=spec.finger_size_m[0] + g.contact_margin_m + SWATH_MARGIN_M,
            max_span_m=spec.max_width_m - 2 * g.contact_margin_m,
            min_slide_m=MIN_PUSH_M / 2,
            max_slide_m=p.drag_distance_m,
        ):
            out += self._drag_at(zone, top, s.d, s.distance, "gap_drag", -2.5 + s.room_after)
        return out

    def _drag_at(
        self, zone: FloatArray, top: float, d: FloatArray, slide: float, policy: str, score: float
    ) -> list[_Candidate]:
        """The hand poses of one drag by ``slide`` [m] along ``d`` of the object whose top, at
        height ``top`` [m], the fingertips press on at ``zone`` (N, 2) [m].

        The first contact is the zone's trailing point (nearest the wall(s) of a wall drag),
        ``DRAG_INSET_M`` in; the hand closing along the drag (rear finger there) or across it
        (fingers there, the palm leaning by the largest tilt: in a corner the palm's length
        would meet the other wall), moved along by ``DRAG_STEP_M`` at a time until it fits
        (:meth:`pushes` checks the fingertips still land on the zone).
        """
        p = self.params
        across = np.array([-d[1], d[0]])
        contact = (float((zone @ d).min()) + DRAG_INSET_M) * d + float(np.median(zone @ across)) * across
        tcp_z = top - p.drag_press_m + TIP_BELOW_TCP_M
        heading = float(np.arctan2(d[1], d[0]))
        lean = np.deg2rad(self.fit.params.max_tilt_deg)
        rear_finger = self.half_open + 0.5 * self.fit.hand.spec.finger_size_m[0]  # TCP to its centre [m]
        return [
            _Candidate(
                score - 1e-3 * k,
                contact + (offset + k * DRAG_STEP_M) * d,
                heading,
                policy,
                0.0,
                slide,
                tcp_z,
                turn,
                tilt,
                zone,
            )
            for turn, tilt, offset in ((0.0, 0.0, rear_finger), (np.pi / 2, lean, 0.0))
            for k in range(DRAG_SHIFTS)
        ]

    def _on(self, points_xy: FloatArray, tcp: FloatArray, yaw: float) -> bool:
        """Does a fingertip of the closed hand at ``tcp`` (closing axis at ``yaw``) lie over any
        of ``points_xy`` (N, 2) [m]?"""
        fx, fy = self.fit.hand.spec.finger_size_m[:2]
        closing = np.array([np.cos(yaw), np.sin(yaw)])
        across = np.array([-closing[1], closing[0]])
        for side in (-1.0, 1.0):
            rel = points_xy - (tcp[:2] + side * (self.half_open + fx / 2) * closing)
            if ((np.abs(rel @ closing) <= fx / 2) & (np.abs(rel @ across) <= fy / 2)).any():
                return True
        return False

    def _neighbour_normal(self, xy: FloatArray, obstacles_xy: FloatArray) -> FloatArray | None:
        """(2,) unit direction from the object to the neighbour it touches (within
        ``touching_m``), or None when it touches none."""
        if not len(obstacles_xy):
            return None
        gaps = np.linalg.norm(xy[:, None, :] - obstacles_xy[None, :, :], axis=2)
        i, j = np.unravel_index(int(gaps.argmin()), gaps.shape)
        if gaps[i, j] >= self.params.touching_m:
            return None
        v = obstacles_xy[j] - xy[i]
        return np.asarray(v / max(float(np.linalg.norm(v)), 1e-9))

    @staticmethod
    def _without(frame: RGBDFrame, target: Region) -> npt.NDArray[np.float32]:
        """The frame's depth with the target's pixels unknown (free): the push meets it on purpose."""
        depth = frame.depth.copy()
        x, y, w, h = target.bbox
        view = depth[y : y + h, x : x + w]
        view[target.mask] = np.nan
        return depth

    def _fits(
        self,
        landing_depth: npt.NDArray[np.float32],
        depth_without_target: npt.NDArray[np.float32],
        frame: RGBDFrame,
        start: FloatArray,
        end: FloatArray,
        yaw: float,
        tilt: float,
    ) -> bool:
        """The closed hand (closing axis at ``yaw``, tilted ``tilt``) lowered at ``start`` lands
        free of ``landing_depth`` and runs to ``end`` inside the walls, its palm and fingers'
        upper parts meeting nothing but the target."""
        fit = self.fit
        t = np.linspace(0.0, 1.0, PATH_SAMPLES)
        positions = start[None, :] + t[:, None] * (end - start)[None, :]
        T = grasp_frames(positions, np.full(PATH_SAMPLES, yaw), np.full(PATH_SAMPLES, tilt))
        closed = np.full(PATH_SAMPLES, self.closed)
        if fit.outside_bin(T, closed).any():
            return False
        T_camera_world = np.asarray(np.linalg.inv(frame.T_world_camera), dtype=np.float64)
        static = self.static
        K = frame.intrinsics
        # The palm sampled finely: one pose's samples must not step over an object beside the path.
        landing = fit.surface_gap(T[:1], closed[:1], landing_depth, T_camera_world, K, static, dense=True)
        if landing[0] > 0.0:
            return False
        along = fit.surface_gap(
            T[1:], closed[1:], depth_without_target, T_camera_world, K, static, dense=True
        )
        return bool((along <= 0.0).all())
