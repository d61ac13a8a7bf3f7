"""Skills by name, for the config's ``controller.recovery``.

A name is a built-in skill (``open_gripper``, ``retract``, ``return_to_observe``; the ladder's
rungs ``grasp``, ``grasp_other``, ``push``, ``leave``), a skill another package registers in the
``pickcell.skills`` entry-point group, or ``package.module:Class`` for a skill class of your own.
A skill class is built without arguments.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from collections.abc import Mapping, Sequence

from cell.controller_params import RecoveryKey
from cell.executive.skill import Skill
from cell.executive.skills.ladder import RUNGS, Rung
from cell.executive.skills.recover import OpenGripper, Retract, ReturnToObserve
from core import FailureKind

ENTRY_POINT_GROUP = "pickcell.skills"
BUILT_IN: dict[str, type[Skill]] = {s.name: s for s in (OpenGripper, Retract, ReturnToObserve)}
BUILT_IN.update({r.name: r for r in RUNGS})


def skill_class(name: str) -> type[Skill]:
    """The skill class a config name refers to.

    Raises:
        ValueError: Unknown name, a module that does not import, or not a Skill subclass (the
            config loader turns it into a ConfigError naming the key).
    """
    if name in BUILT_IN:
        return BUILT_IN[name]
    found: object = None
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ValueError(f"skill {name!r}: module {module_name!r} does not import ({exc})") from None
        found = getattr(module, attr, None)
        if found is None:
            raise ValueError(f"skill {name!r}: {module_name} has no {attr!r}")
    else:
        entry = {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}.get(name)
        if entry is None:
            known = ", ".join(sorted(BUILT_IN))
            raise ValueError(f"unknown skill {name!r} (built in: {known}; or package.module:Class)")
        found = entry.load()
    if not (isinstance(found, type) and issubclass(found, Skill)):
        raise ValueError(f"skill {name!r} is not a Skill subclass")
    return found


def recovery_chains(
    config: Mapping[RecoveryKey, Sequence[str]],
) -> dict[FailureKind, list[tuple[str, Skill]]]:
    """Each failure kind's recovery skills as (the config's name, the skill), in order (the
    ``ladder`` entry is not a failure kind: :func:`ladder_rungs`)."""
    return {
        kind: [(name, skill_class(name)()) for name in names]
        for kind, names in config.items()
        if isinstance(kind, FailureKind)
    }


def ladder_rungs(names: Sequence[str]) -> list[tuple[str, Rung]]:
    """The escalation ladder's rungs as (the config's name, the rung), first rung first.

    Raises:
        ValueError: A name is not a rung (the config's validation already refuses it).
    """
    rungs = []
    for name in names:
        rung = skill_class(name)()
        if not isinstance(rung, Rung):
            raise ValueError(f"{name!r} is not a ladder rung")
        rungs.append((name, rung))
    return rungs
