"""``paused``: hold still until the operator resumes or stops the cell."""

from __future__ import annotations

from cell.executive.context import SkillContext
from cell.executive.skill import Skill
from cell.executive.table import Command, Outcome


class Hold(Skill):
    """Nothing moves while paused; ends with the operator's ``resume`` or ``stop``."""

    name = "hold"

    async def run(self, ctx: SkillContext) -> Outcome:
        command = await ctx.inbox.wait_for(Command.RESUME, Command.STOP)
        return Outcome.RESUMED if command is Command.RESUME else Outcome.STOP
