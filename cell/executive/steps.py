"""Run a checked plan's steps on the driver interfaces, timing each on the drivers' clock.

Works on any ``Arm`` and ``Gripper`` (sim or real): a motion that is cancelled or fails stops the
arm on its way out, so a cancelled coroutine never leaves a robot moving.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass

import numpy as np

from cell.events import ArmMoving, EventStream, MotionCut
from core import DriverError, ExecutionOutcome, FloatArray, GripResult, JointTrajectory
from drivers.base import Arm, Gripper
from motion.kinematics import ArmKinematics
from motion.plan import PickPlan, PlanParams, Step
from motion.trajectory import joint_move

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepRun:
    """One executed step: its name, how long it took on the drivers' clock [s], the grip after a
    ``close`` step, and how the motion ended."""

    name: str
    duration_s: float
    grip: GripResult | None
    outcome: ExecutionOutcome


async def run_step(
    step: Step,
    arm: Arm,
    gripper: Gripper,
    force_n: float,
    clock: Callable[[], float],
    events: EventStream | None = None,
) -> StepRun:
    """Execute one step; the arm is stopped if this is cancelled or fails mid-motion. A motion is
    announced on ``events`` as it is sent (:class:`ArmMoving`), and again if it ends early
    (:class:`MotionCut`).

    Raises:
        DriverError: A device failed, or the step has nothing to do.
    """
    t0 = clock()
    grip = None
    outcome = ExecutionOutcome.COMPLETED
    if step.trajectory is not None:
        if events is not None:
            events.emit(ArmMoving(step.name, step.trajectory, t0))
        try:
            result = await arm.execute(step.trajectory)
        except BaseException as exc:
            try:
                await arm.stop()
            except Exception:  # the motion's own error (or cancellation) is the one to report
                log.exception("%s: stop after %s failed", arm.name, step.name)
            if events is not None:
                how = "cancelled" if isinstance(exc, asyncio.CancelledError) else type(exc).__name__
                events.emit(MotionCut(step.name, how, clock()))
            raise
        outcome = result.outcome
        if outcome is not ExecutionOutcome.COMPLETED and events is not None:
            events.emit(MotionCut(step.name, outcome.value, clock()))
    elif step.gripper == "close":
        grip = await gripper.close(force_n)
    elif step.gripper == "open":
        await gripper.open(step.width_m)
    else:
        raise DriverError(arm.name, f"plan step '{step.name}' has nothing to do")
    return StepRun(step.name, clock() - t0, grip, outcome)


class Beside:
    """A gripper step running beside the arm's next motion (a step planned with ``overlap``):
    started, then joined once that motion has ended; cancelled if the run ends before."""

    def __init__(self) -> None:
        self.task: asyncio.Task[StepRun] | None = None

    async def start(self, work: Awaitable[StepRun]) -> None:
        self.task = asyncio.ensure_future(work)
        await asyncio.sleep(0)  # the command reaches the gripper before the arm starts moving

    async def join(self) -> StepRun | None:
        """The step's run, once done (None when nothing runs beside)."""
        task, self.task = self.task, None
        return None if task is None else await task

    async def cancel(self) -> None:
        """Cancel the step if it still runs and wait for it to end (its own error, if any, was
        the run's to report: logged here)."""
        task, self.task = self.task, None
        if task is None:
            return
        task.cancel()
        await asyncio.wait({task})  # a cancellation of the caller itself still propagates
        if not task.cancelled() and task.exception() is not None:
            log.warning("gripper step beside the arm failed: %s", task.exception())


async def come_to_rest(arm: Arm, trajectory: JointTrajectory | None) -> None:
    """Stop ``arm`` if ``trajectory`` (just run) ended in motion and nothing continues it (the
    attempt failed after a lift that hands over to the transfer)."""
    if trajectory is not None and np.any(trajectory.velocities[-1]):
        await arm.stop()


async def run_plan(
    plan: PickPlan,
    arm: Arm,
    gripper: Gripper,
    force_n: float,
    clock: Callable[[], float],
    after_step: Callable[[Step, GripResult | None], Awaitable[bool]] | None = None,
) -> list[StepRun]:
    """Execute every step in order, up to the first that does not complete.

    ``after_step`` may inspect each step (e.g. the grip after ``close``) and return False to end
    the run early (the arm then stays where it is, stopped).
    """
    runs: list[StepRun] = []
    beside = Beside()
    try:
        for step in plan.steps:
            if step.overlap:
                await beside.start(run_step(step, arm, gripper, force_n, clock))
                continue
            run = await run_step(step, arm, gripper, force_n, clock)
            joined = await beside.join()
            runs += [joined, run] if joined is not None else [run]
            if run.outcome is not ExecutionOutcome.COMPLETED:
                log.warning("%s: step %s ended %s", arm.name, step.name, run.outcome.value)
                return runs
            if after_step is not None and not await after_step(step, run.grip):
                return runs
    finally:
        await beside.cancel()
    return runs


def joint_move_to(
    kin: ArmKinematics, params: PlanParams, q: FloatArray, target: FloatArray, name: str
) -> JointTrajectory:
    """A time-optimal joint move from rest at ``q`` to rest at ``target`` at the plan's speed."""
    return joint_move(
        q, target, kin.limits, kin.spec.arm_joints, params.control_dt_s, params.speed_scale, name
    )
