"""The cell's states, the one outcome table and the one command table.

Every transition of the machine is a row here: ``(state, trigger) -> next state``. A skill's outcome
is the trigger that leaves its state; a command is a trigger an operator sends. The machine
(:mod:`cell.executive.machine`), the controller's command handling, the Zenoh bus, ``cell cmd`` and
``cell diagram`` are all generated from these rows, so a new behaviour is one skill and one row.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

from cell.events import Ending
from core import Phase


class State(enum.StrEnum):
    """Leaf and group states; nested names join with ``_`` as transitions does."""

    IDLE = "idle"
    CALIBRATING = "calibrating"
    READY = "ready"
    RUNNING = "running"  # the group: any of its substates
    CAPTURING = "running_capturing"
    DETECTING = "running_detecting"
    VERIFYING = "running_verifying"
    PLANNING = "running_planning"
    EXECUTING = "running_executing"  # the group of the phases below
    APPROACH = "running_executing_approach"
    GRASP = "running_executing_grasp"
    LIFT = "running_executing_lift"
    TRANSFER = "running_executing_transfer"
    PLACE = "running_executing_place"
    RETREAT = "running_executing_retreat"
    RECOVERING = "running_recovering"
    PUSHING = "running_pushing"
    PAUSED = "paused"
    DONE = "done"
    FAILED = "failed"
    STOPPED = "stopped"
    FAULT = "fault"


EXECUTING_STATE: dict[Phase, State] = {p: State(f"{State.EXECUTING.value}_{p.value}") for p in Phase}


class Outcome(enum.StrEnum):
    """How a skill ended; the trigger the executive fires next."""

    CALIBRATED = "calibrated"
    CAPTURED = "captured"
    DETECTED = "detected"  # objects in the frame, nothing to verify: plan
    TO_VERIFY = "to_verify"  # the frame after an attempt: judge it
    LOOKS_EMPTY = "looks_empty"  # no object in this frame: confirm on a fresh one
    CLEARED = "cleared"  # two frames in a row without an object
    NEXT_ATTEMPT = "next_attempt"
    GAVE_UP = "gave_up"  # the stop rule, or the attempt cap
    RECAPTURE = "recapture"  # the last frame was unusable: look again
    PLANNED = "planned"
    PUSH_PLANNED = "push_planned"  # the ladder chose a push: execute it
    PUSHED = "pushed"
    FAILED = "failed"  # the attempt failed (its kind is in the record): recover
    REACHED = "reached"
    CLOSED = "closed"
    LIFTED = "lifted"
    ARRIVED = "arrived"
    RELEASED = "released"
    RETREATED = "retreated"
    RECOVERED = "recovered"
    RESUMED = "resume"  # the paused hold ends with the resume command's trigger
    STOP = "stop"  # the paused hold ends with the stop command's trigger


class Command(enum.StrEnum):
    """What an operator can send (in-process, over Zenoh, with ``cell cmd``)."""

    START = "start"
    PAUSE = "pause"
    RESUME = "resume"
    STOP = "stop"
    ESTOP = "estop"


FAULT_TRIGGER = "fault"
INTERRUPT_TRIGGER = "interrupt"  # SIGINT / SIGTERM: stop like an e-stop, journaled as a signal
CALIBRATE_TRIGGER = "calibrate"


@dataclass(frozen=True)
class Row:
    """One transition: from any of ``sources`` on ``trigger`` to ``dest``."""

    sources: tuple[State, ...] | None  # None: from every state
    trigger: str
    dest: State


def _row(source: State | tuple[State, ...] | None, trigger: str, dest: State) -> Row:
    return Row((source,) if isinstance(source, State) else source, trigger, dest)


# (state, outcome) -> next state: what the cell does next when a skill ends.
OUTCOME_TABLE: tuple[Row, ...] = (
    _row((State.IDLE, State.READY, State.DONE, State.FAILED), CALIBRATE_TRIGGER, State.CALIBRATING),
    _row(State.CALIBRATING, Outcome.CALIBRATED, State.READY),
    _row(State.CAPTURING, Outcome.CAPTURED, State.DETECTING),
    _row(State.DETECTING, Outcome.DETECTED, State.PLANNING),
    _row(State.DETECTING, Outcome.TO_VERIFY, State.VERIFYING),
    _row(State.DETECTING, Outcome.LOOKS_EMPTY, State.CAPTURING),
    _row(State.DETECTING, Outcome.CLEARED, State.DONE),
    _row(State.VERIFYING, Outcome.NEXT_ATTEMPT, State.PLANNING),
    _row(State.VERIFYING, Outcome.LOOKS_EMPTY, State.CAPTURING),
    _row(State.VERIFYING, Outcome.GAVE_UP, State.FAILED),
    _row(State.VERIFYING, Outcome.RECAPTURE, State.CAPTURING),
    _row(State.PLANNING, Outcome.PLANNED, State.APPROACH),
    _row(State.PLANNING, Outcome.PUSH_PLANNED, State.PUSHING),
    _row(State.PUSHING, Outcome.PUSHED, State.CAPTURING),
    _row(State.PLANNING, Outcome.FAILED, State.RECOVERING),
    _row(State.APPROACH, Outcome.REACHED, State.GRASP),
    _row(State.GRASP, Outcome.CLOSED, State.LIFT),
    _row(State.GRASP, Outcome.FAILED, State.RECOVERING),
    _row(State.LIFT, Outcome.LIFTED, State.TRANSFER),
    _row(State.LIFT, Outcome.FAILED, State.RECOVERING),
    _row(State.TRANSFER, Outcome.ARRIVED, State.PLACE),
    _row(State.PLACE, Outcome.RELEASED, State.RETREAT),
    _row(State.RETREAT, Outcome.RETREATED, State.CAPTURING),
    _row(State.RECOVERING, Outcome.RECOVERED, State.CAPTURING),
    _row(None, FAULT_TRIGGER, State.FAULT),
    _row(None, INTERRUPT_TRIGGER, State.STOPPED),
)

# Which command applies in which state. ``pause`` and ``stop`` are accepted in any of their
# sources but take effect at the next boundary (BOUNDARY_STATES) so an attempt is never cut in
# half; ``estop`` takes effect at once, from every state.
COMMAND_TABLE: tuple[Row, ...] = (
    _row((State.READY, State.DONE, State.FAILED), Command.START, State.CAPTURING),
    _row(State.RUNNING, Command.PAUSE, State.PAUSED),
    _row(State.PAUSED, Command.RESUME, State.CAPTURING),
    _row(
        (State.CALIBRATING, State.READY, State.RUNNING, State.PAUSED, State.DONE, State.FAILED),
        Command.STOP,
        State.STOPPED,
    ),
    _row(None, Command.ESTOP, State.STOPPED),
)

# Where deferred commands (pause, stop) take effect: when the skill of one of these states ends.
BOUNDARY_STATES: frozenset[State] = frozenset({State.CALIBRATING, State.VERIFYING})
# How a scene ended, by the state it came to rest in.
ENDING_OF_STATE: dict[State, Ending] = {
    State.DONE: Ending.CLEARED,
    State.FAILED: Ending.GAVE_UP,
    State.STOPPED: Ending.STOPPED,
    State.FAULT: Ending.FAULT,
}

ROWS: tuple[Row, ...] = OUTCOME_TABLE + COMMAND_TABLE


def states_tree() -> list[Any]:
    """The states as transitions' nested description (group dicts with ``children``)."""
    tree: dict[str, Any] = {}
    for state in State:
        node = tree
        parts = state.value.split("_")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node.setdefault(parts[-1], {})

    def as_list(node: dict[str, Any]) -> list[Any]:
        return [{"name": k, "children": as_list(v)} if v else k for k, v in node.items()]

    return as_list(tree)


def transitions_list() -> list[dict[str, Any]]:
    """Every row as a transitions ``add_transition`` description."""
    return [
        {
            "trigger": row.trigger,
            "source": "*" if row.sources is None else [s.value for s in row.sources],
            "dest": row.dest.value,
        }
        for row in ROWS
    ]
