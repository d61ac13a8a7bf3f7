"""A recovery skill of a user's own, added to a cell through its config alone."""

from __future__ import annotations

from cell.executive.context import SkillContext
from cell.executive.skill import Skill
from cell.executive.table import Outcome

RUNS: list[tuple[int, str | None, float]] = []  # (attempt, failure kind, gripper width [m]) per run


class Wiggle(Skill):
    """Reads the gripper and records that it ran; moves nothing."""

    name = "wiggle"

    async def run(self, ctx: SkillContext) -> Outcome:
        record = ctx.scene.current_attempt().record
        width = await ctx.rig.gripper.width()
        RUNS.append((record.index, record.failure.value if record.failure else None, width))
        return Outcome.RECOVERED
