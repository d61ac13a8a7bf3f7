"""Import PyBullet without its build banner.

PyBullet's C extension writes "pybullet build time: ..." to standard error on import, which would
clutter every ``cell`` command's output; every sim module imports ``p`` from here instead.
"""

from __future__ import annotations

import os
import sys
from typing import Any


def _quiet_import() -> Any:
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            import pybullet

            return pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)


p: Any = _quiet_import()
