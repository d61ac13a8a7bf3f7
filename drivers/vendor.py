"""Optional vendor libraries: checked when a config names a driver, imported when it connects."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from dataclasses import dataclass
from types import ModuleType

from core.errors import DriverError


@dataclass(frozen=True)
class VendorModule:
    """A Python module a driver needs and the pickcell extra that installs it."""

    module: str
    extra: str

    @property
    def hint(self) -> str:
        return f"pip install 'pickcell[{self.extra}]'"

    def available(self) -> bool:
        if sys.modules.get(self.module) is not None:  # already imported (or a test's stand-in)
            return True
        try:
            return importlib.util.find_spec(self.module) is not None
        except (ImportError, ValueError):
            return False

    def load(self, driver: str) -> ModuleType:
        """Import the module.

        Raises:
            DriverError: It is not installed (the message says which extra to install).
        """
        try:
            return importlib.import_module(self.module)
        except ImportError as exc:
            raise DriverError(
                driver, f"needs the Python module {self.module!r} ({exc}): {self.hint}"
            ) from None


def missing(modules: tuple[VendorModule, ...]) -> list[VendorModule]:
    """The modules of ``modules`` that cannot be imported here."""
    return [m for m in modules if not m.available()]
