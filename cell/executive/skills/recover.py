"""``recovering``: after a failed attempt, the recovery skills configured for its failure kind.

``controller.recovery`` maps a failure kind to skill names, run in order
(``empty_grasp: [open_gripper, retract, return_to_observe]``); a kind without an entry needs
nothing (a planning failure moved nothing: the next attempt plans from where the arm stands,
and from observe where every grasp is refused there, :mod:`cell.executive.skills.plan`). The
skills below are the built-in ones; :mod:`cell.executive.registry` resolves names, including a
user's own ``module:Class``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from cell.executive.context import SkillContext
from cell.executive.skill import Skill
from cell.executive.steps import come_to_rest, run_step
from cell.executive.table import Outcome
from core import FailureKind, StepName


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
        steps = plan.steps if plan is not None else []
        fully = rig.kin.spec.gripper.max_width_m
        await rig.gripper.open(next((s.width_m for s in steps if s.name == StepName.OPEN), fully))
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
