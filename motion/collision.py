"""Collision checks of the arm and gripper against the static cell, with coal via Pinocchio.

The cell model is a list of boxes (table, bin floors and walls, camera mount) in the world. The
robot's collision geometry comes from its composed URDF, whose palm and fingers are the one
gripper model (:class:`core.gripper.HandModel`); the fingers are placed at the opening a step
plans (:meth:`CellCollisionModel.set_opening`: the grasp's opening plus the model's margin on
the way in, fully open after the release), the same model perception validated the grasp with.
Pairs are every moving robot geometry against every box; geometry fixed to the robot's base
(pedestal, torso) is left out, since it rests on the table by design. Self collision is not
checked (the plans move between a few known, collision-free postures).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from core.gripper import HandModel
from core.layout import CellLayout
from motion.kinematics import ArmKinematics
from motion.urdf import FINGER_LINKS

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CellBox:
    """A static box of the cell: full extents [m] and its centre's pose in the world."""

    name: str
    size: tuple[float, float, float]
    T_world_box: FloatArray


class CellCollisionModel:
    """Answers whether a joint configuration puts the robot into the cell, fingers at an opening."""

    def __init__(
        self, kin: ArmKinematics, boxes: list[CellBox], hand: HandModel, margin_m: float = 0.002
    ) -> None:
        self.kin = kin
        self.hand = hand
        full_geom = pin.buildGeomFromUrdf(kin.full_model, str(kin.urdf), pin.GeometryType.COLLISION)
        _, geom = pin.buildReducedModel(kin.full_model, full_geom, kin.locked_joints, kin.q_lock)
        robot_ids = [i for i, g in enumerate(geom.geometryObjects) if g.parentJoint != 0]
        box_ids = []
        for box in boxes:
            shape = coal.Box(*(s + 2 * margin_m for s in box.size))
            placement = pin.SE3(kin.T_base_world @ box.T_world_box)
            obj = pin.GeometryObject(f"cell/{box.name}", 0, 0, placement, shape)
            box_ids.append(geom.addGeometryObject(obj))
        for r in robot_ids:
            for b in box_ids:
                geom.addCollisionPair(pin.CollisionPair(r, b))
        self.geom = geom
        self.data = pin.GeometryData(geom)
        self._world_boxes = [(box.name, *_coal_box(box, margin_m)) for box in boxes]
        self.margin_m = margin_m
        self.names = [g.name for g in geom.geometryObjects]
        # The fingers' geometry as built (locked fully open) and the way each one closes: along
        # the palm's x, inwards (the left finger opens along -x, the right along +x).
        self._fingers = [
            (i, geom.geometryObjects[i].placement.copy(), sign)
            for i, name in enumerate(self.names)
            for link, sign in zip(FINGER_LINKS, (-1.0, 1.0), strict=True)
            if name.startswith(link)
        ]
        self._open_travel = kin.spec.gripper.stroke_m / 2 if kin.fingers_open else 0.0
        self.opening_m = float("nan")

    def set_opening(self, width_m: float, margin: bool = True) -> None:
        """Place the fingers ``width_m`` [m] apart (plus the hand model's margin if ``margin``)."""
        hand = self.hand
        width = float(hand.modelled_width(np.array(width_m))) if margin else hand.spec.clamp_width(width_m)
        if width == self.opening_m:
            return
        travel = (width - hand.spec.closed_width_m) / 2
        for i, built, sign in self._fingers:
            shift = sign * (travel - self._open_travel) * built.rotation[:, 0]
            self.geom.geometryObjects[i].placement = pin.SE3(built.rotation, built.translation + shift)
        self.opening_m = width

    def first_collision(self, q: FloatArray) -> tuple[str, str] | None:
        """The first colliding (robot part, cell box) pair at joints ``q``, or None."""
        qm = self.kin.to_model(q)
        if not pin.computeCollisions(self.kin.model, self.kin.data, self.geom, self.data, qm, True):
            return None
        for k, result in enumerate(self.data.collisionResults):
            if result.isCollision():
                pair = self.geom.collisionPairs[k]
                return self.names[pair.first], self.names[pair.second]
        return None

    def held_collision(
        self, q: FloatArray, size_xy_m: tuple[float, float], below_m: float, extra: list[CellBox]
    ) -> tuple[str, str] | None:
        """The first cell box (or one of ``extra``) that a carried object meets at joints ``q``.

        The object is a box hanging ``below_m`` [m] below the TCP along its approach axis,
        ``size_xy_m`` [m] across it; None when it meets nothing (or there is nothing to carry).
        """
        if below_m <= 0.0:
            return None
        T = self.kin.fk(q)
        centre = T[:3, 3] + 0.5 * below_m * T[:3, 2]
        shape = coal.Box(*size_xy_m, below_m)
        placement = coal.Transform3s(T[:3, :3], centre)
        boxes = self._world_boxes + [(b.name, *_coal_box(b, self.margin_m)) for b in extra]
        for name, box, at in boxes:
            if coal.collide(shape, placement, box, at, coal.CollisionRequest(), coal.CollisionResult()):
                return "held_object", f"cell/{name}"
        return None


def _coal_box(box: CellBox, margin_m: float) -> tuple[coal.Box, coal.Transform3s]:
    """``box`` inflated by ``margin_m`` [m] each side, and its world placement."""
    shape = coal.Box(*(s + 2 * margin_m for s in box.size))
    return shape, coal.Transform3s(box.T_world_box[:3, :3].copy(), box.T_world_box[:3, 3].copy())


def bin_boxes(
    name: str,
    center: tuple[float, float],
    inner: tuple[float, float],
    wall_height: float,
    wall: float,
    floor: float,
) -> list[CellBox]:
    """Floor and four walls of an open bin standing on the table (z = 0)."""
    cx, cy = center
    lx, ly = inner

    def at(x: float, y: float, z: float) -> FloatArray:
        T = np.eye(4)
        T[:3, 3] = (x, y, z)
        return T

    boxes = [CellBox(f"{name}_floor", (lx + 2 * wall, ly + 2 * wall, floor), at(cx, cy, floor / 2))]
    for sign in (-1, 1):
        boxes.append(
            CellBox(
                f"{name}_wall_x{sign:+d}",
                (wall, ly + 2 * wall, wall_height),
                at(cx + sign * (lx / 2 + wall / 2), cy, floor + wall_height / 2),
            )
        )
        boxes.append(
            CellBox(
                f"{name}_wall_y{sign:+d}",
                (lx, wall, wall_height),
                at(cx, cy + sign * (ly / 2 + wall / 2), floor + wall_height / 2),
            )
        )
    return boxes


def layout_boxes(layout: CellLayout) -> list[CellBox]:
    """The cell model of a layout: table, both bins and any obstacles."""
    T = np.eye(4)
    T[:3, 3] = (*layout.table_center, -layout.table_size[2] / 2)
    boxes = [CellBox("table", layout.table_size, T)]
    for name, b in (("pick_bin", layout.pick_bin), ("place_bin", layout.place_bin)):
        boxes += bin_boxes(name, b.center, b.inner_size, b.wall_height, b.wall_thickness, b.floor_thickness)
    for i, box in enumerate(layout.obstacles):
        T = np.eye(4)
        T[:3, 3] = box.center
        boxes.append(CellBox(f"obstacle_{i}", box.size, T))
    return boxes
