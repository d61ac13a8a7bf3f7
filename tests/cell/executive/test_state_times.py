"""The journal's state times measure the work: capturing is the capture, detecting is perception
(or the arm's wait for it), and every other state is its skill's own time."""

from __future__ import annotations

import asyncio
import itertools
from pathlib import Path

import pytest

from cell.events import Ending
from tests.cell.fakes import THREE_BOXES, make_cell

CAPTURE_S = 0.05  # what the fake camera takes per frame, on the clock [s]
TOLERANCE_S = 1e-3


def durations(states: list[dict]) -> list[tuple[str, float, dict]]:
    """(state, time in it [s], the state line that left it) of every state but the last."""
    return [(a["state"], b["t"] - a["t"], b) for a, b in itertools.pairwise(states)]


@pytest.mark.parametrize("concurrency", [False, True])
def test_capturing_is_the_capture_and_detecting_the_arms_wait_for_perception(
    tmp_path: Path, concurrency: bool
) -> None:
    cell = make_cell(tmp_path, capture_s=CAPTURE_S, concurrency=concurrency)
    frame_s = cell.controller.rig.params.camera_frame_s

    async def run() -> Ending:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        return await cell.controller.run_scene(0)

    assert asyncio.run(run()) is Ending.CLEARED
    timed = durations(cell.records("state"))
    attempts = cell.records("attempt")
    captures = [d for state, d, _ in timed if state == "running_capturing"]
    for seconds in captures:  # a capture of its own, or none when the frame was taken in the transfer
        assert seconds == pytest.approx(CAPTURE_S + frame_s, abs=TOLERANCE_S) or (
            concurrency and seconds == pytest.approx(0.0, abs=TOLERANCE_S)
        )
    assert any(s > TOLERANCE_S for s in captures)
    if concurrency:
        assert any(s < TOLERANCE_S for s in captures)
    planned, detecting = 0, None
    for state, seconds, left in timed:
        if state == "running_detecting":
            detecting = seconds
        elif state == "running_verifying":
            assert seconds == pytest.approx(0.0, abs=TOLERANCE_S)  # a judgement: no device, no wait
        if left["state"] == "running_planning":
            # The attempt planning from the frame just perceived waited this long for it.
            (attempt,) = [a for a in attempts if abs(a["t_start"] - left["t"]) < 1e-9]
            assert detecting == pytest.approx(attempt["wait_s"], abs=TOLERANCE_S)
            if not concurrency:
                assert detecting == pytest.approx(attempt["perception_ms"] / 1000, abs=TOLERANCE_S)
            planned += 1
    assert planned == 3


def test_each_phase_state_lasts_as_long_as_its_steps(tmp_path: Path) -> None:
    cell = make_cell(tmp_path, concurrency=False)

    async def run() -> None:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES[:1])
        await cell.controller.run_scene(0)

    asyncio.run(run())
    (attempt,) = cell.records("attempt")
    phases = attempt["phases"]
    steps_of = {
        "running_executing_approach": ("open", "pregrasp", "approach"),
        "running_executing_grasp": ("close",),
        "running_executing_lift": ("lift",),
        "running_executing_transfer": ("transfer",),
        "running_executing_place": ("release",),
        "running_executing_retreat": ("retreat",),
    }
    timed = {state: seconds for state, seconds, _ in durations(cell.records("state"))}
    for state, steps in steps_of.items():
        assert timed[state] == pytest.approx(sum(phases[s] for s in steps), abs=TOLERANCE_S), state
