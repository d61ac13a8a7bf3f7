"""One outcome table and one command table: the machine, the diagram, the bus and the CLI come
from them."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from cell.cli import build_parser
from cell.executive.commands import command_names
from cell.executive.machine import build_machine, export_diagram
from cell.executive.table import COMMAND_TABLE, OUTCOME_TABLE, ROWS, Command, State


def leaves_of(state: State) -> list[State]:
    """The leaf states a row's source covers (a group covers its substates)."""
    inner = [s for s in State if s.value.startswith(state.value + "_")]
    groups = {s for s in State if any(o.value.startswith(s.value + "_") for o in State)}
    return [s for s in inner if s not in groups] or [state]


LEAVES = [s for s in State if leaves_of(s) == [s]]


def test_every_row_is_a_transition_of_the_machine_and_an_arrow_of_the_diagram(tmp_path: Path) -> None:
    model, machine = build_machine(lambda event: None)

    async def applies(state: State, trigger: str) -> bool:
        machine.set_state(state.value, model)
        return await model.may_trigger(trigger)

    for row in ROWS:
        sources = LEAVES if row.sources is None else [leaf for s in row.sources for leaf in leaves_of(s)]
        for source in sources:
            assert asyncio.run(applies(source, row.trigger)), (source, row.trigger)
    text = export_diagram(str(tmp_path / "cell.dot"))
    for row in ROWS:
        assert f'[label="{row.trigger}"' in text
    assert len({(r.trigger, r.sources) for r in ROWS}) == len(ROWS)  # no row written twice


def test_each_working_state_is_left_by_an_outcome_row() -> None:
    from cell.controller_params import ControllerParams
    from cell.executive.bindings import bind_skills

    left = {s for row in OUTCOME_TABLE if row.sources for s in row.sources}
    for state in bind_skills(ControllerParams()):
        assert state in left or state is State.PAUSED  # paused is left by the resume / stop commands


@pytest.mark.parametrize(
    ("state", "allowed"),
    [
        (State.READY, {"start", "stop", "estop"}),
        (State.PLANNING, {"pause", "stop", "estop"}),
        (State.TRANSFER, {"pause", "stop", "estop"}),
        (State.PAUSED, {"resume", "stop", "estop"}),
        (State.CALIBRATING, {"stop", "estop"}),
        (State.DONE, {"start", "stop", "estop"}),
        (State.STOPPED, {"estop"}),
        (State.FAULT, {"estop"}),
    ],
)
def test_which_command_applies_is_the_command_tables_answer(state: State, allowed: set[str]) -> None:
    model, machine = build_machine(lambda event: None)
    machine.set_state(state.value, model)

    async def answers() -> set[str]:
        return {c.value for c in Command if await model.may_trigger(c.value)}

    assert asyncio.run(answers()) == allowed


def test_the_bus_and_the_cli_offer_exactly_the_table_s_commands() -> None:
    assert command_names() == [c.value for c in Command] == [r.trigger for r in COMMAND_TABLE]
    cmd = build_parser()._subparsers._group_actions[0].choices["cmd"]  # type: ignore[union-attr]
    (name,) = [a for a in cmd._actions if a.dest == "name"]
    assert list(name.choices) == command_names()
