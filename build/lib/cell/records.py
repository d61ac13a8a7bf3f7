"""What one attempt was, and how it ended (the thesis's failure kinds, table 4.3)."""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field
from typing import Any


class FailureKind(enum.Enum):
    NO_FEASIBLE_GRASP = "no_feasible_grasp"
    UNREACHABLE = "unreachable"
    PLAN_COLLISION = "plan_collision"
    EMPTY_GRASP = "empty_grasp"
    SLIP = "slip"
    MULTIPLE_OBJECTS = "multiple_objects"
    NAN_DEPTH = "nan_depth"
    NOT_REMOVED = "not_removed"  # held through transfer, yet the region is still in the bin
    FAULT = "fault"


@dataclass
class AttemptRecord:
    """One attempt: from the frame it started with to its verification.

    Times are on the drivers' clock [s] (sim time in simulation) unless named ``wall``.

    Attributes:
        index: Attempt number in the scene, from 1.
        frame_seq: Sequence number of the frame the grasp came from.
        grasp: The chosen grasp (JSON form) or None.
        success: Lifted, held to the place bin and released, and its region gone from the bin.
        failure: Failure kind, None on success.
        detail: Human-readable reason.
        perception_ms: Wall time of perceiving the attempt's frame [ms].
        motion_s: Time the arm spent moving in this attempt [s].
        wait_s: Time the arm stood still waiting for perception [s].
        cycle_s: Clock time from the attempt's start to the next attempt's start [s].
        phases: Phase name -> duration [s].
        grip_width_m: Gripper width after closing [m].
    """

    index: int
    frame_seq: int
    grasp: dict[str, Any] | None = None
    success: bool = False
    failure: FailureKind | None = None
    detail: str = ""
    perception_ms: float = 0.0
    motion_s: float = 0.0
    wait_s: float = 0.0
    cycle_s: float = 0.0
    phases: dict[str, float] = field(default_factory=dict)
    grip_width_m: float | None = None
    rejected: dict[str, int] = field(default_factory=dict)
    windows: dict[str, list[float]] = field(default_factory=dict)  # wall-clock [start, end] of overlaps
    t_start: float = 0.0

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["failure"] = self.failure.value if self.failure else None
        return out
