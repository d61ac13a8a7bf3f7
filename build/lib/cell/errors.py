"""Errors of the controller package; the shared root lives in :mod:`drivers.errors`."""

from drivers.errors import CellError, ConfigError

__all__ = ["CellError", "ConfigError"]
