"""Process-wide allocator settings for a cell process (glibc's malloc).

Every frame the perception pipeline makes a few megabytes of full-frame temporaries (640x480
float32 heights, masks, label images) and frees them. glibc's defaults hand such blocks back to
the kernel (a freed top of heap over the trim threshold is trimmed; blocks over the dynamic mmap
threshold are unmapped), so the next frame touches fresh pages again, each a page fault
(``tests/cell/test_allocator.py`` counts them for a frame's worth). Keeping freed memory in
the heap makes every frame reuse the same pages. The price is that the process keeps its peak
heap (tens of MB) instead of shrinking between frames.

This is an application's choice, so ``cell`` makes it at startup (``cell.cli.main``); the
``perception`` package itself changes no process state. Other C libraries (musl, macOS) are left
as they are. The same effect from the environment: ``MALLOC_TRIM_THRESHOLD_`` and
``MALLOC_MMAP_THRESHOLD_``.
"""

from __future__ import annotations

import ctypes
import logging

log = logging.getLogger(__name__)

M_TRIM_THRESHOLD = -1  # glibc's mallopt parameter numbers (malloc.h)
M_MMAP_THRESHOLD = -3
TRIM_THRESHOLD_BYTES = 256 << 20  # a freed top of heap up to this stays mapped
MMAP_THRESHOLD_BYTES = 32 << 20  # glibc's largest allowed: blocks below it come from the heap


def keep_freed_memory() -> bool:
    """Tell glibc's malloc to keep freed memory for reuse; True when it took the settings.

    Returns False (and changes nothing) where the C library is not glibc.
    """
    try:
        # The process's own symbols (libc among them): no library search, which would spawn
        # ldconfig at every start of the command.
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc: no mallopt
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    done = mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1
    done = mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1 and done
    log.debug("malloc keeps freed memory: %s", done)
    return done
