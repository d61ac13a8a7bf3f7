"""Strict, typed parameter models and readable errors for them.

Every config section is a pydantic model derived from :class:`StrictParams`: unknown keys are
errors, values are immutable after load, and a validation failure becomes a :class:`ConfigError`
that names the file, the dotted key path and the reason.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypeVar, get_args

from pydantic import BaseModel, ConfigDict, ValidationError

from core.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


class StrictParams(BaseModel):
    """Base of every config model: unknown keys are errors, instances are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def join_key(*parts: str | int) -> str:
    """Dotted key path, with list indices in brackets: ``bins[0].size``."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else part
    return out


def _model_at(model: type[BaseModel], loc: Sequence[str | int]) -> type[BaseModel] | None:
    """The model class that holds the key at ``loc`` (for suggesting the allowed keys)."""
    current: type[BaseModel] = model
    for part in loc:
        if isinstance(part, int):
            continue
        info = current.model_fields.get(part)
        if info is None:
            return None
        candidates = [info.annotation, *get_args(info.annotation)]
        nested = [c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)]
        nested += [
            a for c in candidates for a in get_args(c) if isinstance(a, type) and issubclass(a, BaseModel)
        ]
        if not nested:
            return None
        current = nested[0]
    return current


def _describe(error: Any, model: type[BaseModel]) -> tuple[list[str | int], str]:
    loc = [p for p in error["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
    if error["type"] == "extra_forbidden":
        holder = _model_at(model, loc[:-1])
        allowed = sorted(holder.model_fields) if holder is not None else []
        reason = "unknown key"
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        if close:
            reason += f"; did you mean {close[0]!r}?"
        if allowed:
            reason += f" (allowed: {', '.join(allowed)})"
        return loc, reason
    if error["type"] == "missing":
        return loc, "required key is missing"
    reason = str(error["msg"]).removeprefix("Value error, ")
    if "input" in error and error["type"] not in ("model_type", "dict_type"):
        reason += f" (got {error['input']!r})"
    return loc, reason


def validate_params(
    model: type[M], data: Any, file: Path | str | None, prefix: Sequence[str | int] = ()
) -> M:
    """Validate ``data`` against ``model``.

    Raises:
        ConfigError: On the first invalid key, naming ``file``, the key path and the reason.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        # A misspelt key shows up twice (unknown, and its right name missing); the unknown key is
        # the cause, so it is reported first.
        first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
        loc, reason = _describe(first, model)
        raise ConfigError(file, join_key(*prefix, *loc), reason) from None
