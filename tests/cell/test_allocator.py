"""The cell process keeps freed memory: a frame's large temporaries reuse pages, not fault them in."""

from __future__ import annotations

import subprocess
import sys

import pytest

# One "frame" makes the kind of temporaries perception does (640x480 float32 heights, a bool
# mask, an int32 label image, a float64 window) and frees them; the script prints the minor page
# faults per frame over 40 frames, after optionally applying the cell's allocator setting.
SCRIPT = """
import resource, sys
import numpy as np
from cell.allocator import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
def frame():
    height = np.ones((480, 640), np.float32)
    mask = height > 0
    labels = np.zeros((480, 640), np.int32)
    labels[mask] = 1
    window = np.ones((250, 250), np.float64)
    return float(height.sum() + labels.sum() + window.sum())
frame()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(40):
    frame()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 40)
"""
FRAME_PAGES = (480 * 640 * (4 + 1 + 4) + 250 * 250 * 8) // 4096  # what one frame allocates


def _faults_per_frame(mode: str) -> float:
    out = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_kept_memory_is_reused_instead_of_faulted_in_again() -> None:
    default, kept = _faults_per_frame("default"), _faults_per_frame("keep")
    assert default > FRAME_PAGES / 2  # glibc returns the freed blocks, the next frame faults them in
    assert kept < 0.05 * FRAME_PAGES  # every frame reuses the first one's pages
