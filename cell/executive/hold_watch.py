"""Where a carried object was let go: the grip watched while the arm carries it to the place bin.

The hold is checked once at the place, before the release. An object that slipped out of the
fingers on the way fell somewhere between the bins, or, late in the transfer, into the place
bin: the overhead camera sees neither. So while the arm carries, the gripper's width is read
beside the motion (on every turn of the event loop in simulation, where the physics advances
between them; every ``WATCH_PERIOD_S`` on hardware) and, the first time the fingers stand closed
on nothing, the TCP's position and velocity from the arm's joint state. The object was let go
about there: falling from the TCP's height with the TCP's horizontal velocity, it lands at
:meth:`Loss.landing`. Landing inside the place bin's walls (``LANDING_MARGIN_M`` in from them),
it was placed, early; elsewhere it was dropped (a slip). All from sensors: the gripper's width,
the joint encoders and the layout.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.layout import BinParams
from drivers.base import Arm, Gripper
from motion.kinematics import ArmKinematics

FloatArray = npt.NDArray[np.float64]
WATCH_PERIOD_S = 0.02  # hardware: the grip is read this often while the arm carries [s]
LANDING_MARGIN_M = 0.02  # a let-go object lands at least this far inside the place bin's walls [m]
GRAVITY_M_S2 = 9.81
VELOCITY_STEP_S = 0.01  # the TCP's velocity from its pose at q and at q + qdot * this [s]


@dataclass(frozen=True)
class Loss:
    """The TCP when the fingers were first found closed on nothing while carrying.

    Attributes:
        position: (3,) TCP position [m], world.
        velocity: (3,) TCP velocity [m/s], world.
    """

    position: FloatArray
    velocity: FloatArray

    def landing(self, floor_z_m: float) -> FloatArray:
        """(2,) where an object let go here lands on a floor at height ``floor_z_m`` [m]: a fall
        from the TCP's height, carried along by the TCP's horizontal velocity [m], world xy."""
        z, vz = float(self.position[2]) - floor_z_m, float(self.velocity[2])
        fall_s = (vz + np.sqrt(max(vz * vz + 2.0 * GRAVITY_M_S2 * max(z, 0.0), 0.0))) / GRAVITY_M_S2
        return np.asarray(self.position[:2] + fall_s * self.velocity[:2], dtype=float)

    def falls_into(self, place_bin: BinParams, margin_m: float = LANDING_MARGIN_M) -> bool:
        """Do both where it was let go and where it lands lie inside ``place_bin``'s walls,
        ``margin_m`` [m] in from them?"""
        half = np.asarray(place_bin.inner_size, dtype=float) / 2 - margin_m
        centre = np.asarray(place_bin.center, dtype=float)
        points = (self.position[:2], self.landing(place_bin.floor_thickness))
        return bool(half.min() > 0 and all(np.all(np.abs(p - centre) <= half) for p in points))

    def as_text(self) -> str:
        x, y, z = (float(v) for v in self.position)
        return f"let go at ({x:.3f}, {y:.3f}, {z:.3f}) m, {float(np.linalg.norm(self.velocity)):.2f} m/s"


async def watch_grip(arm: Arm, gripper: Gripper, kin: ArmKinematics, holds_m: float, simulated: bool) -> Loss:
    """Read the grip beside the arm's motion until the fingers stand at ``holds_m`` [m] or closer
    (closed on nothing); then the TCP's :class:`Loss`. Runs until cancelled while they hold.

    ``simulated``: read on every turn of the event loop (the sim arm hands one over after each
    stretch of physics: reading there is reading after every change, reproducibly), else every
    ``WATCH_PERIOD_S``.
    """
    while True:
        await asyncio.sleep(0.0 if simulated else WATCH_PERIOD_S)
        if await gripper.width() > holds_m:
            continue
        state = await arm.joint_state()
        here = kin.fk(state.position)[:3, 3]
        ahead = kin.fk(state.position + VELOCITY_STEP_S * state.velocity)[:3, 3]
        return Loss(np.asarray(here, dtype=float), np.asarray((ahead - here) / VELOCITY_STEP_S, dtype=float))
