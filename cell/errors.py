"""Errors of the controller package; the shared root lives in :mod:`drivers.errors`."""

from core.errors import CellError, ConfigError

__all__ = ["CellError", "ConfigError"]
