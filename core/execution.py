"""How a commanded motion or grip ended, as the devices report it."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from core.joints import JointState


class ExecutionOutcome(enum.Enum):
    """How a trajectory execution ended."""

    COMPLETED = "completed"
    STOPPED = "stopped"  # a controlled stop was requested (stop() or cancellation)
    PROTECTIVE_STOP = "protective_stop"  # the robot stopped itself (contact, limits, e-stop)


@dataclass(frozen=True)
class ExecutionResult:
    outcome: ExecutionOutcome
    final_state: JointState
    duration_s: float


@dataclass(frozen=True)
class GripResult:
    """What the gripper reports after closing.

    Attributes:
        width: Finger opening when motion ended [m].
        holding: True when the fingers stalled on something before fully closing.
        force: Grip force applied [N] (commanded force where the device does not measure it).
    """

    width: float
    holding: bool
    force: float
