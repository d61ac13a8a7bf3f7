"""What one attempt was, and how it ended (failure kinds: :class:`core.FailureKind`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from core import FailureKind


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
        perception_ms: Compute time of perceiving the attempt's frame [ms].
        motion_s: Time the arm spent moving in this attempt [s].
        wait_s: Time the arm stood still waiting for perception [s].
        cycle_s: Clock time from the attempt's start to the next attempt's start [s].
        phases: Step name -> duration [s].
        grip_width_m: Gripper width after closing [m].
        rejected: Validation reason -> candidates it rejected.
        windows: Wall-clock [start, end] of overlapping work (transfer, next perception) [s].
        recovery: The recovery skills run after a failure, in order.
        action: ``grasp`` (a pick, or none could be planned) or ``push``.
        rung: The escalation ladder's rung that chose the action (``controller.recovery.ladder``).
        push: The push (JSON form) of a push action; its ``success`` is that its target moved.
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
    windows: dict[str, list[float]] = field(default_factory=dict)
    t_start: float = 0.0
    recovery: list[str] = field(default_factory=list)
    action: str = "grasp"
    rung: str = ""
    push: dict[str, Any] | None = None

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["failure"] = self.failure.value if self.failure else None
        return out
