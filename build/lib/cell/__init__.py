"""The pickcell controller: configs, CLI, and (as they land) the state machine and session."""

from cell.config import CellConfig, DriverSection, load_config
from cell.errors import CellError, ConfigError

__all__ = ["CellConfig", "CellError", "ConfigError", "DriverSection", "load_config"]
