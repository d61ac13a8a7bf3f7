"""Which skill runs in which state: the other half of the outcome table."""

from __future__ import annotations

from cell.controller_params import ControllerParams
from cell.executive.registry import ladder_rungs, recovery_chains
from cell.executive.skill import Skill
from cell.executive.skills import (
    Calibrate,
    Capture,
    Detect,
    ExecutePhase,
    ExecutePush,
    Hold,
    PlanPick,
    Recover,
    Verify,
)
from cell.executive.table import EXECUTING_STATE, State


def bind_skills(params: ControllerParams) -> dict[State, Skill]:
    """One skill per working state; resting states (ready, done, ...) have none."""
    return {
        State.CALIBRATING: Calibrate(),
        State.CAPTURING: Capture(),
        State.DETECTING: Detect(),
        State.VERIFYING: Verify(),
        State.PLANNING: PlanPick(ladder_rungs(params.ladder)),
        State.PUSHING: ExecutePush(),
        **{state: ExecutePhase(phase) for phase, state in EXECUTING_STATE.items()},
        State.RECOVERING: Recover(recovery_chains(params.recovery)),
        State.PAUSED: Hold(),
    }
