"""Frame times on the drivers' clock: the host's monotonic clock, which the controller reads.

A device stamps frames on its own clock (RealSense: the host's wall clock when global time is
on, else the camera's hardware clock; Azure Kinect: the device's clock since it started). The
controller judges a frame's age against its own clock, so real camera drivers hand frames over
stamped on the host's monotonic clock: converted where the device's clock is the host's wall
clock, the arrival time otherwise (a frame is then at most the driver's own latency old).
"""

from __future__ import annotations

import time


def arrival_stamp() -> float:
    """Now, on the host's monotonic clock [s]."""
    return time.monotonic()


# A frame older than this by the wall clock means the wall clock jumped (an NTP step), not that
# the frame is that old: it is stamped on arrival instead, so a clock step is never a camera fault.
PLAUSIBLE_AGE_S = 10.0


def from_wall_clock(stamp_s: float) -> float:
    """A device time on the host's wall clock [s] (``time.time()`` epoch) on the monotonic clock."""
    age = time.time() - stamp_s
    return time.monotonic() - age if 0.0 <= age <= PLAUSIBLE_AGE_S else arrival_stamp()
