"""Skills: one state's work, with one lifecycle.

A skill is a small async class with one concept: ``run`` does the work and returns an outcome (the
trigger that leaves its state); ``terminate`` leaves the arm stopped and is called on every way out
that is not a normal outcome — cancellation (an e-stop) or an error (a fault). A :class:`SkillRun`
is one run of a skill in its own task: started when its state is entered, awaited by the
executive, cancellable at any moment.
"""

from __future__ import annotations

import asyncio
import logging
from abc import ABC, abstractmethod

from cell.executive.context import SkillContext
from cell.executive.table import Outcome, State

log = logging.getLogger(__name__)


class Skill(ABC):
    """One state's work. Subclasses set ``name`` (journaled, and how configs refer to recovery
    skills) and implement ``run``."""

    name: str = "skill"

    @abstractmethod
    async def run(self, ctx: SkillContext) -> Outcome:
        """Do the work; return how it ended.

        Raises:
            DriverError: A device failed (the executive puts the cell in ``fault``).
        """

    async def terminate(self, ctx: SkillContext) -> None:
        """Leave the arm stopped (called when the run is cancelled or fails)."""
        await ctx.rig.arm.stop()


class SkillRun:
    """One run of ``skill`` for ``state``, in its own task."""

    def __init__(self, skill: Skill, state: State, ctx: SkillContext) -> None:
        self.skill, self.state, self.ctx = skill, state, ctx
        self.task: asyncio.Task[Outcome] = asyncio.get_running_loop().create_task(
            self._main(), name=f"skill {skill.name} in {state.value}"
        )

    async def _main(self) -> Outcome:
        try:
            return await self.skill.run(self.ctx)
        except BaseException:
            try:
                await self.skill.terminate(self.ctx)
            except Exception:  # the original error is the one to report; this one is logged
                log.exception("%s: %s could not stop the arm", self.ctx.rig.cell_id, self.skill.name)
            raise

    async def finished(self, timeout_s: float | None = None) -> bool:
        """Wait (at most ``timeout_s`` [s]) for the task to end, however it ends."""
        done, _ = await asyncio.wait({self.task}, timeout=timeout_s)
        return bool(done)

    def cancel(self) -> None:
        """Ask the run to stop at its next await; ``terminate`` then stops the arm."""
        self.task.cancel()
