"""Operator commands waiting for the executive: ``pause`` and ``stop`` until the next boundary,
``resume`` and ``stop`` for the paused hold.

Which command applies in which state is the command table's (:mod:`cell.executive.table`) and
transitions' ``may_trigger`` answers it; this inbox only holds what was accepted.
"""

from __future__ import annotations

import asyncio

from cell.executive.table import Command


class CommandInbox:
    """Accepted commands not yet acted on."""

    def __init__(self) -> None:
        self._pending: set[Command] = set()
        self._posted = asyncio.Event()

    def post(self, command: Command) -> None:
        """Hold ``command`` until a skill or a boundary takes it."""
        self._pending.add(command)
        self._posted.set()

    def take(self, command: Command) -> bool:
        """Remove ``command`` if pending; True if it was."""
        if command in self._pending:
            self._pending.discard(command)
            return True
        return False

    def discard(self, *commands: Command) -> None:
        """Forget ``commands`` if pending."""
        for command in commands:
            self._pending.discard(command)

    async def wait_for(self, *commands: Command) -> Command:
        """The first of ``commands`` posted (taken from the inbox); waits until one is."""
        while True:
            for command in commands:
                if self.take(command):
                    return command
            self._posted.clear()
            await self._posted.wait()


def command_names() -> list[str]:
    """Every command's name, in the table's order (the bus's keys, ``cell cmd``'s choices)."""
    return [c.value for c in Command]
