"""Run a checked pick plan on the driver interfaces, timing every phase.

Works on any ``Arm`` and ``Gripper`` (sim or real): every motion stops the arm on the way out if
it is cancelled or fails, so a cancelled coroutine never leaves a robot moving.
"""

from __future__ import annotations

import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass

from drivers.base import Arm, ExecutionOutcome, Gripper, GripResult
from drivers.errors import DriverError
from motion.plan import PickPlan, Step

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PhaseTiming:
    """One executed step: its name and how long it took on the drivers' clock [s]."""

    name: str
    duration_s: float


@dataclass(frozen=True)
class PickRun:
    """What executing a plan did: phase timings, the grip after closing, and how it ended."""

    phases: list[PhaseTiming]
    grip: GripResult | None
    outcome: ExecutionOutcome


async def run_step(
    step: Step, arm: Arm, gripper: Gripper, force_n: float, clock: Callable[[], float]
) -> tuple[PhaseTiming, GripResult | None, ExecutionOutcome]:
    """Execute one step; the arm is stopped if this is cancelled or fails mid-motion."""
    t0 = clock()
    grip = None
    outcome = ExecutionOutcome.COMPLETED
    if step.trajectory is not None:
        try:
            result = await arm.execute(step.trajectory)
        except BaseException:
            await arm.stop()
            raise
        outcome = result.outcome
    elif step.gripper == "close":
        grip = await gripper.close(force_n)
    elif step.gripper == "open":
        await gripper.open(step.width_m)
    else:
        raise DriverError(arm.name, f"plan step {step.name!r} has nothing to do")
    return PhaseTiming(step.name, clock() - t0), grip, outcome


async def run_plan(
    plan: PickPlan,
    arm: Arm,
    gripper: Gripper,
    force_n: float,
    clock: Callable[[], float],
    after_step: Callable[[Step, GripResult | None], Awaitable[bool]] | None = None,
) -> PickRun:
    """Execute every step in order.

    ``after_step`` may inspect each step (e.g. the grip after ``close``) and return False to end
    the run early (the arm then stays where it is, stopped).
    """
    phases: list[PhaseTiming] = []
    grip: GripResult | None = None
    for step in plan.steps:
        timing, step_grip, outcome = await run_step(step, arm, gripper, force_n, clock)
        phases.append(timing)
        grip = step_grip or grip
        if outcome is not ExecutionOutcome.COMPLETED:
            log.warning("%s: step %s ended %s", arm.name, step.name, outcome.value)
            return PickRun(phases, grip, outcome)
        if after_step is not None and not await after_step(step, step_grip):
            return PickRun(phases, grip, ExecutionOutcome.STOPPED)
    return PickRun(phases, grip, ExecutionOutcome.COMPLETED)
