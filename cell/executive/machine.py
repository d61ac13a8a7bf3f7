"""The state machine generated from the tables: transitions' hierarchical asyncio machine.

Every leaf state's ``on_enter`` is the controller's: it reports the change at the instant of entry
and starts the state's skill, so a state is entered when its skill starts and left when the
skill's outcome fires the next transition. Invalid triggers raise (``ignore_invalid_triggers=False``):
nothing is ever silently dropped.

Triggers are only ever fired one at a time (the controller holds a lock around each), and the
machine leaves out transitions' cancellation of the firing task (``_Machine``): no
``CancelledError`` is swallowed inside a state change.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, cast

from transitions.extensions.asyncio import HierarchicalAsyncMachine

from cell.executive.table import ROWS, State, states_tree, transitions_list


class CellModel(Protocol):
    """What the machine binds onto its model (typed here instead of by ``type: ignore``)."""

    state: str

    async def trigger(self, name: str) -> bool: ...

    async def may_trigger(self, name: str) -> bool: ...


class _Machine(HierarchicalAsyncMachine):
    """transitions' machine without its task bookkeeping.

    ``process_context`` would register the firing task so that a later trigger from another task
    cancels it, and it swallows a ``CancelledError`` aimed at the firing task. The controller fires
    one trigger at a time under a lock, so there is nothing of transitions' to cancel, and a
    cancellation must reach the task it was meant for.
    """

    async def process_context(self, func: Callable[[], Any], model: Any) -> Any:
        return await self._process_async(func, model)


class _Model:
    """The plain object the machine decorates with ``state``, ``trigger`` and ``may_trigger``."""

    state: str


EnterCallback = Callable[[Any], None]


def _with_callbacks(tree: list[Any], on_enter: EnterCallback) -> list[Any]:
    out: list[Any] = []
    for node in tree:
        if isinstance(node, dict):
            out.append({"name": node["name"], "children": _with_callbacks(node["children"], on_enter)})
        else:
            out.append({"name": node, "on_enter": [on_enter]})
    return out


def build_machine(on_enter: EnterCallback) -> tuple[CellModel, HierarchicalAsyncMachine]:
    """A model in ``idle`` and its machine, with ``on_enter`` bound to every leaf state."""
    model = _Model()
    machine = _Machine(
        model=model,
        states=_with_callbacks(states_tree(), on_enter),
        transitions=transitions_list(),
        initial=State.IDLE.value,
        auto_transitions=False,
        ignore_invalid_triggers=False,
        send_event=True,
        queued=False,
    )
    return cast(CellModel, model), machine


def export_diagram(path: str) -> str:
    """The machine as Graphviz dot source, written to ``path`` (no graphviz needed to write it)."""
    lines = ["digraph cell {", "  rankdir=LR; compound=true; node [shape=box, style=rounded];"]

    def clusters(tree: list[Any], prefix: str = "") -> list[str]:
        out = []
        for node in tree:
            if isinstance(node, dict):
                name = prefix + node["name"]
                out.append(f'  subgraph "cluster_{name}" {{ label="{node["name"]}";')
                out += ["  " + x for x in clusters(node["children"], name + "_")]
                out.append("  }")
            else:
                out.append(f'  "{prefix}{node}" [label="{node}"];')
        return out

    lines += clusters(states_tree())
    groups = {s for s in State if any(o.value.startswith(s.value + "_") for o in State)}
    for row in ROWS:
        style = ', style=dashed, color="#b03030"' if row.trigger in ("estop", "interrupt", "fault") else ""
        if row.sources is None:
            lines.append('  "any" [shape=plaintext];')
            sources = ["any"]
        else:
            sources = [s.value for s in row.sources]
        for source in sources:
            tail = ""
            if source in {g.value for g in groups}:  # drawn from the group's border
                tail = f', ltail="cluster_{source}"'
                source = next(s.value for s in State if s.value.startswith(source + "_") and s not in groups)
            lines.append(f'  "{source}" -> "{row.dest.value}" [label="{row.trigger}"{tail}{style}];')
    lines.append("}")
    text = "\n".join(dict.fromkeys(lines)) + "\n"
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return text
