"""The cell's states and transitions, on transitions' hierarchical asyncio machine.

idle -> calibrating -> ready -> running{capturing, detecting, planning,
executing{approach, grasp, lift, transfer, place, retreat}, verifying} -> done | failed,
with paused, stopped and fault reachable as the rules below allow. Invalid triggers raise
(``ignore_invalid_triggers=False``): a command that does not apply is refused, never silently
dropped. Every state change is handed to the listeners (journal, bus).
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any

from transitions.extensions.asyncio import HierarchicalAsyncMachine

PHASES = ("approach", "grasp", "lift", "transfer", "place", "retreat")
STATES: list[Any] = [
    "idle",
    "calibrating",
    "ready",
    {
        "name": "running",
        "children": [
            "capturing",
            "detecting",
            "planning",
            {"name": "executing", "children": list(PHASES)},
            "verifying",
        ],
    },
    "paused",
    "done",
    "failed",
    "stopped",
    "fault",
]
TRANSITIONS: list[dict[str, Any]] = [
    {"trigger": "calibrate", "source": ["idle", "ready", "done", "failed"], "dest": "calibrating"},
    {"trigger": "calibrated", "source": "calibrating", "dest": "ready"},
    {"trigger": "start", "source": ["ready", "done", "failed"], "dest": "running_capturing"},
    {"trigger": "capture", "source": "running", "dest": "running_capturing"},
    {"trigger": "detect", "source": "running", "dest": "running_detecting"},
    {"trigger": "plan", "source": "running", "dest": "running_planning"},
    *({"trigger": f"enter_{p}", "source": "running", "dest": f"running_executing_{p}"} for p in PHASES),
    {"trigger": "verify", "source": "running", "dest": "running_verifying"},
    {"trigger": "cleared", "source": "running", "dest": "done"},
    {"trigger": "give_up", "source": "running", "dest": "failed"},
    {"trigger": "pause", "source": "running", "dest": "paused"},
    {"trigger": "resume", "source": "paused", "dest": "running_capturing"},
    {"trigger": "stop", "source": ["ready", "running", "paused", "calibrating"], "dest": "stopped"},
    {"trigger": "estop", "source": "*", "dest": "stopped"},
    {"trigger": "fault", "source": "*", "dest": "fault"},
]

StateListener = Callable[[str, str, str], Awaitable[None]]  # (event, source, dest)


class CellModel:
    """The model the machine drives: holds the state and fans state changes out."""

    state: str

    def __init__(self) -> None:
        self.listeners: list[StateListener] = []
        self._previous = "idle"

    async def on_change(self, event: Any) -> None:
        source, self._previous = self._previous, self.state
        for listener in self.listeners:
            await listener(event.event.name, source, self.state)


def build_machine(model: CellModel) -> HierarchicalAsyncMachine:
    return HierarchicalAsyncMachine(
        model=model,
        states=STATES,
        transitions=TRANSITIONS,
        initial="idle",
        auto_transitions=False,
        ignore_invalid_triggers=False,
        send_event=True,
        after_state_change="on_change",
        queued=False,
    )


def export_diagram(path: str) -> str:
    """The machine as Graphviz dot source, written to ``path`` (no graphviz needed to write it)."""
    lines = ["digraph cell {", "  rankdir=LR; compound=true; node [shape=box, style=rounded];"]

    def flat(states: list[Any], prefix: str = "") -> list[str]:
        out = []
        for s in states:
            if isinstance(s, dict):
                name = prefix + s["name"]
                out.append(f'  subgraph "cluster_{name}" {{ label="{s["name"]}";')
                out += ["  " + x for x in flat(s["children"], name + "_")]
                out.append("  }")
            else:
                out.append(f'  "{prefix}{s}" [label="{s}"];')
        return out

    lines += flat(STATES)
    for t in TRANSITIONS:
        sources = t["source"] if isinstance(t["source"], list) else [t["source"]]
        for source in sources:
            if source == "*":
                source = "any"
                lines.append('  "any" [shape=plaintext];')
            tail = ""
            if source == "running":  # any running state: drawn from the group's border when leaving it
                leaving = not t["dest"].startswith("running")
                source, tail = "running_capturing", ', ltail="cluster_running"' if leaving else ""
            lines.append(f'  "{source}" -> "{t["dest"]}" [label="{t["trigger"]}"{tail}];')
    lines.append("}")
    text = "\n".join(dict.fromkeys(lines)) + "\n"
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return text
