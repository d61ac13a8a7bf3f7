"""``recovering``: after a failed attempt, the recovery skills configured for its failure kind.

``controller.recovery`` maps a failure kind to skill names, run in order
(``empty_grasp: [open_gripper, retract, return_to_observe]``); a kind without an entry needs
nothing (the arm is already at observe after a planning failure). The skills below are the
built-in ones; :mod:`cell.executive.registry` resolves names, including a user's own
``module:Class``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from cell.camera_view import arm_in_view
from cell.executive.context import SkillContext
from cell.executive.skill import Skill
from cell.executive.skills.plan import leave_view
from cell.executive.steps import come_to_rest, run_step
from cell.executive.table import Outcome
from core import DriverError, ExecutionOutcome, FailureKind, StepName
from motion.plan import Step


class Recover(Skill):
    """Runs the recovery chain of the attempt's failure kind."""

    name = "recover"

    def __init__(self, chains: Mapping[FailureKind, Sequence[tuple[str, Skill]]]) -> None:
        self.chains = chains

    async def run(self, ctx: SkillContext) -> Outcome:
        record = ctx.scene.current_attempt().record
        for name, skill in self.chains.get(record.failure, ()) if record.failure is not None else ():
            record.recovery.append(name)  # as the config names it
            await skill.run(ctx)
        return Outcome.RECOVERED


class OpenGripper(Skill):
    """Open the fingers to the attempt's approach opening (what its approach and lift were
    checked at, so a retract along the lift is too; whatever that grasp closed on fits between
    them), fully without a pick plan."""

    name = "open_gripper"

    async def run(self, ctx: SkillContext) -> Outcome:
        rig, plan = ctx.rig, ctx.scene.current_attempt().plan
        opens = [s.width_m for s in plan.steps if s.name == StepName.OPEN] if plan is not None else []
        await rig.gripper.open(opens[0] if opens else rig.kin.spec.gripper.max_width_m)
        return Outcome.RECOVERED


class Retract(Skill):
    """Straight up out of the bin along the plan's lift (fingers low after an empty grasp)."""

    name = "retract"

    async def run(self, ctx: SkillContext) -> Outcome:
        rig, attempt = ctx.rig, ctx.scene.current_attempt()
        if attempt.plan is not None:
            lift = attempt.plan.step(StepName.LIFT)
            await run_step(lift, rig.arm, rig.gripper, rig.params.grip_force_n, rig.now, rig.events)
            await come_to_rest(rig.arm, lift.trajectory)  # the plan's lift may end rising
        return Outcome.RECOVERED


class ReturnToObserve(Skill):
    """Joint move back to the observe pose, out of the camera's view."""

    name = "return_to_observe"

    async def run(self, ctx: SkillContext) -> Outcome:
        await ctx.rig.move_to_observe()
        return Outcome.RECOVERED


class OutOfView(Skill):
    """Out of the camera's view by the shortest way back: nothing if the arm is out of it
    already; with concurrency on, toward observe, ending at rest where the arm first leaves the
    view (where that move is clear of the cell), so the next frame is taken there and the next
    action starts from there, as after a push; to observe otherwise."""

    name = "out_of_view"

    async def run(self, ctx: SkillContext) -> Outcome:
        """Raises:
        DriverError: The move did not complete."""
        rig = ctx.rig
        if rig.params.concurrency and rig.calibration is not None:
            q = (await rig.arm.joint_state()).position
            if not arm_in_view(rig.kin, q, rig.calibration.view, rig.params.arm_radius_m):
                return Outcome.RECOVERED
            out = leave_view(rig, q, await rig.gripper.width())
            if out is not None:
                step = Step(StepName.RETREAT, out)
                run = await run_step(step, rig.arm, rig.gripper, rig.params.grip_force_n, rig.now, rig.events)
                if run.outcome is not ExecutionOutcome.COMPLETED:
                    raise DriverError(rig.arm.name, f"the move out of view ended {run.outcome.value}")
                return Outcome.RECOVERED
        await rig.move_to_observe()
        return Outcome.RECOVERED
