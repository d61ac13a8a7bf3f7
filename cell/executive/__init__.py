"""The executive: the state machine that runs the cell, its skills, and its tables.

``Controller`` and ``CellFault`` load on first use (PEP 562): the bus and the config import the
tables from here, and the controller imports them back.
"""

from typing import TYPE_CHECKING, Any

from cell.executive.table import COMMAND_TABLE, OUTCOME_TABLE, Command, Outcome, State

if TYPE_CHECKING:
    from cell.executive.controller import CellFault, Controller

__all__ = ["COMMAND_TABLE", "OUTCOME_TABLE", "CellFault", "Command", "Controller", "Outcome", "State"]


def __getattr__(name: str) -> Any:
    if name in ("Controller", "CellFault"):
        from cell.executive import controller

        return getattr(controller, name)
    raise AttributeError(f"module 'cell.executive' has no attribute {name!r}")
