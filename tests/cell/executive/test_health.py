"""A frame that cannot be decided from is never an empty bin: blind, stale and frozen cameras."""

from __future__ import annotations

import asyncio
import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cell.events import Ending
from cell.executive.controller import CellFault
from cell.executive.health import HealthParams, frame_problem
from core import RGBDFrame
from tests.cell.fakes import THREE_BOXES, FakeCell, make_cell
from tests.perception.synthetic import floor, frame

ROI = np.zeros((480, 640), bool)
ROI[100:380, 150:490] = True


def blind(f: RGBDFrame, last: RGBDFrame | None) -> RGBDFrame:
    return dataclasses.replace(f, depth=np.full_like(f.depth, np.nan))


def frozen(f: RGBDFrame, last: RGBDFrame | None) -> RGBDFrame:
    return last or f  # the stream stalls on the frame before


def stale(f: RGBDFrame, last: RGBDFrame | None) -> RGBDFrame:
    return dataclasses.replace(f, timestamp=f.timestamp - 5.0)  # arrives five seconds late


def test_frame_problems_are_named() -> None:
    params = HealthParams()
    good = frame(floor())
    assert frame_problem(good, None, ROI, 0.0, params) is None
    holes = floor()
    holes[100:300, 150:490] = np.nan  # 71 % of the pick bin
    assert "blind: 71 %" in str(frame_problem(frame(holes), None, ROI, 0.0, params))
    assert "stale" in str(frame_problem(good, None, ROI, 2.5, params))
    assert "frozen" in str(frame_problem(frame(floor(), seq=1), frame(floor(), seq=1), ROI, 0.0, params))
    later = dataclasses.replace(frame(floor(), seq=2), timestamp=0.1)
    assert "same pixels" in str(frame_problem(later, good, ROI, 0.1, params))
    noise_free = params.model_copy(update={"identical_is_frozen": False})
    assert frame_problem(later, good, ROI, 0.1, noise_free) is None


def clear(cell: FakeCell, breakdown: Callable | None, after_calibration: bool = True) -> Ending:
    async def run() -> Ending:
        await cell.start()
        if not after_calibration:
            cell.camera.breakdown = breakdown
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        cell.camera.breakdown = breakdown
        return await cell.controller.run_scene(0)

    return asyncio.run(run())


@pytest.mark.parametrize("breakdown", [blind, frozen, stale], ids=lambda f: f.__name__)
def test_a_camera_that_breaks_down_puts_the_cell_in_fault_and_never_says_cleared(
    tmp_path: Path, breakdown: Callable
) -> None:
    cell = make_cell(tmp_path)
    with pytest.raises(CellFault, match="unusable frames in a row"):
        clear(cell, breakdown)
    assert cell.controller.state == "fault"
    assert not [r for r in cell.records("scene_end") if r["cleared"]]
    attempts = cell.records("attempt")
    assert len(attempts) == 2 and {a["failure"] for a in attempts} == {"camera_blind"}
    assert cell.arm.stops >= 1 and len(cell.bin.boxes) == 3


def test_a_blind_camera_at_calibration_is_a_fault_before_any_scene(tmp_path: Path) -> None:
    cell = make_cell(tmp_path)
    with pytest.raises(CellFault, match="blind"):
        clear(cell, blind, after_calibration=False)
    assert cell.controller.state == "fault" and cell.records("scene_start") == []


def test_one_blind_frame_fails_the_attempt_it_belongs_to_and_the_cell_looks_again(tmp_path: Path) -> None:
    cell = make_cell(tmp_path)
    frames = iter(range(1000))

    def one_blind(f: RGBDFrame, last: RGBDFrame | None) -> RGBDFrame:
        return blind(f, last) if next(frames) == 1 else f  # the frame after the first pick

    assert clear(cell, one_blind) is Ending.CLEARED
    verdicts = [(a["success"], a["failure"]) for a in cell.records("attempt")]
    assert verdicts[0] == (False, "camera_blind")  # the pick could not be verified
    assert "blind" in cell.records("attempt")[0]["detail"]
    assert verdicts.count((True, None)) == 2  # the other two boxes; the first left with the gripper
