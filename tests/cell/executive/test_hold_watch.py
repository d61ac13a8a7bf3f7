"""Where an object left the fingers: the bracket between the last reading that held and the first
that did not must stand over the place bin's inset floor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cell.executive.hold_watch import PLACE_BIN_INSET_M, HoldWatch, over_bin
from core import BinParams
from motion.ik import solve_top_down
from tests.cell.fakes import ROBOTS, make_cell


def test_over_bin_is_the_floor_inset_by_the_margin() -> None:
    b = BinParams(center=(0.4, 0.3), inner_size=(0.2, 0.1))
    assert over_bin(np.array([0.4, 0.3, 0.2]), b, 0.02)
    assert over_bin(np.array([0.475, 0.325, 0.2]), b, 0.02)  # 2.5 cm inside the walls
    assert not over_bin(np.array([0.49, 0.3, 0.2]), b, 0.02)  # 1 cm from a wall
    assert not over_bin(np.array([0.4, 0.345, 0.2]), b, 0.02)


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_loss_counts_as_over_the_place_bin_only_when_both_ends_of_its_bracket_are(
    tmp_path: Path, robot: str
) -> None:
    rig = make_cell(tmp_path, robot).controller.rig
    place, pick = rig.layout.place_bin, rig.layout.pick_bin

    def joints_over(xy: tuple[float, float]) -> np.ndarray:
        q, _ = solve_top_down(rig.kin, np.array([*xy, 0.15]), 0.0, np.array(rig.kin.spec.observe))
        assert np.allclose(rig.kin.fk(q)[:2, 3], xy, atol=1e-3)
        return q

    centre = joints_over(place.center)
    near_wall = joints_over(
        (place.center[0] + place.inner_size[0] / 2 - PLACE_BIN_INSET_M / 2, place.center[1])
    )
    over_pick_bin = joints_over(pick.center)

    watch = HoldWatch()
    assert not watch.lost_over_place_bin(rig, centre)  # no reading held: nothing is known
    watch.last_held_q = centre
    assert watch.lost_over_place_bin(rig, centre)  # held over the bin, found empty there
    assert not watch.lost_over_place_bin(rig, near_wall)  # found empty beside the wall
    watch.last_held_q, watch.lost_q = over_pick_bin, centre
    assert not watch.lost_over_place_bin(rig, centre)  # lost somewhere on the way over
