"""Where the object left the fingers: the gripper's width watched while the arm carries it.

The check at the release says only *whether* the fingers still hold the object once the arm
stands over the place bin. An object that slides out while the arm decelerates into the release
pose falls into the place bin, as a released one does; one lost on the way falls onto the table
or back into the pick bin. To tell them apart, the gripper's width and the arm's joints are read
beside the transfer's motion, every ``WATCH_PERIOD_S`` of the drivers' clock (in simulation, each
turn the arm's motion gives the event loop, 0.1 s of physics). The loss lies between the last
reading that held and the first that did not (or the arm at the release, where no reading saw
it): where both ends of that bracket stand over the place bin's floor, inset by
``PLACE_BIN_INSET_M``, the object fell into the bin from there. Sensors only: the width, the
joints, the arm's kinematics and the configured layout.
"""

from __future__ import annotations

import asyncio
import logging

import numpy as np

from cell.executive.place_fill import bin_room
from cell.executive.rig import Rig
from core import BinParams, FloatArray

log = logging.getLogger(__name__)

WATCH_PERIOD_S = 0.05  # the width's reading period on hardware [s]
# A loss bracketed within the place bin's floor inset by this lands in the bin [m]: an object
# that falls from the release height next to a wall may bounce over it.
PLACE_BIN_INSET_M = 0.02


def over_bin(position: FloatArray, bin_params: BinParams, inset_m: float) -> bool:
    """Is world point ``position`` [m] over ``bin_params``'s floor, inset by ``inset_m`` [m]?"""
    return bin_room(position, bin_params) >= inset_m


class HoldWatch:
    """Reads the grip and the arm's joints beside the carrying motions of one attempt.

    Attributes:
        last_held_q: The arm's joints [rad] at the last reading that held the object.
        lost_q: The arm's joints [rad] at the first reading that did not (None: none did).
    """

    def __init__(self) -> None:
        self.last_held_q: FloatArray | None = None
        self.lost_q: FloatArray | None = None
        self._task: asyncio.Task[None] | None = None

    def start(self, rig: Rig) -> None:
        """Start reading ``rig``'s gripper and arm (beside the motion the caller starts next),
        unless the loss is seen already."""
        if self.lost_q is None and self._task is None:
            self._task = asyncio.ensure_future(self._read(rig))

    async def stop(self) -> None:
        """Stop reading and wait for the reader to end. A reading that failed is logged, never
        raised: the motion's own outcome is the step's, and the check at the release reads the
        width again (a watch that stopped early knows less: the loss counts as a slip)."""
        task, self._task = self._task, None
        if task is None:
            return
        task.cancel()
        await asyncio.wait({task})
        if not task.cancelled() and task.exception() is not None:
            log.warning("the grip's watch beside the transfer failed: %s", task.exception())

    async def _read(self, rig: Rig) -> None:
        while True:
            q = np.asarray((await rig.arm.joint_state()).position, dtype=float)
            if not await rig.holding():
                self.lost_q = q
                return
            self.last_held_q = q
            await self._wait(rig)

    @staticmethod
    async def _wait(rig: Rig) -> None:
        """One reading period on the drivers' clock: in simulation the clock moves only while
        the arm's motion steps physics, so wait for its next turn; on hardware, the wall's."""
        if rig.world is None:
            await asyncio.sleep(WATCH_PERIOD_S)
            return
        due = rig.now() + WATCH_PERIOD_S
        while rig.now() < due:
            await asyncio.sleep(0)

    def lost_over_place_bin(self, rig: Rig, release_q: FloatArray) -> bool:
        """Did the object leave the fingers over ``rig``'s place bin? ``release_q``: the arm's joints
        [rad] at the release, where the fingers were found empty. Both ends of the loss's
        bracket (the last reading that held; the first that did not, else ``release_q``) must
        stand over the bin's inset floor; without a reading that held, nothing is known."""
        if self.last_held_q is None:
            return False
        kin, place_bin = rig.kin, rig.layout.place_bin
        ends = (self.last_held_q, self.lost_q if self.lost_q is not None else release_q)
        return all(over_bin(kin.fk(q)[:3, 3], place_bin, PLACE_BIN_INSET_M) for q in ends)
