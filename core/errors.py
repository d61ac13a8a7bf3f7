"""Error hierarchy shared by every pickcell package.

The root lives in the leaf package, which every other package may import and which imports none
of them. Every error keeps the facts it reports as attributes so callers can record them (journal,
failure kinds) without parsing text, and rebuilds from those facts when pickled (scenario workers
send errors across processes).
"""

from __future__ import annotations

from pathlib import Path


class CellError(Exception):
    """Root of every error pickcell raises on purpose.

    Subclasses take their facts as constructor arguments; ``__reduce__`` rebuilds them from those
    (kept in ``_init_args``), so errors cross process boundaries (scenario workers) intact.
    """

    _init_args: tuple[object, ...] = ()

    def __reduce__(self) -> tuple[type[CellError], tuple[object, ...]]:
        return (type(self), self._init_args or self.args)


class ConfigError(CellError):
    """A configuration is invalid.

    Attributes:
        file: The config file the error is in (``None`` for configs built in code).
        key: Dotted key path inside the file, e.g. ``camera.noise.dropout_rate``.
        reason: What was expected and what was found.
    """

    def __init__(self, file: Path | str | None, key: str, reason: str) -> None:
        self._init_args = (file, key, reason)
        self.file = Path(file) if file is not None else None
        self.key = key
        self.reason = reason
        where = f"{self.file}: " if self.file is not None else ""
        super().__init__(f"{where}{key}: {reason}" if key else f"{where}{reason}")


class DriverError(CellError):
    """A driver failed while talking to its device (sim or real)."""

    def __init__(self, driver: str, reason: str) -> None:
        self._init_args = (driver, reason)
        self.driver = driver
        self.reason = reason
        super().__init__(f"driver {driver!r}: {reason}")


class DriverTimeout(DriverError):
    """A driver operation did not finish within its deadline.

    Attributes:
        operation: What hung, e.g. ``setup`` or ``capture``.
        timeout_s: The deadline that passed [s].
    """

    def __init__(self, driver: str, operation: str, timeout_s: float) -> None:
        self.operation = operation
        self.timeout_s = timeout_s
        super().__init__(driver, f"{operation} did not finish within {timeout_s:.3g} s")
        self._init_args = (driver, operation, timeout_s)
