"""Errors of the motion layer; each names what was asked and why it cannot be done."""

from __future__ import annotations

from drivers.errors import CellError


class MotionError(CellError):
    """Root of motion errors. ``kind`` is the failure kind the controller records."""

    kind = "fault"


class Unreachable(MotionError):
    """No joint configuration reaches the target within the limits.

    Attributes:
        target: Human-readable target (position [m], yaw [rad]).
        reason: Why (out of reach, no IK convergence, limits).
    """

    kind = "unreachable"

    def __init__(self, target: str, reason: str) -> None:
        self.target = target
        self.reason = reason
        super().__init__(f"unreachable target {target}: {reason}")


class PlanCollision(MotionError):
    """A planned configuration puts the robot into the cell model."""

    kind = "plan_collision"

    def __init__(self, segment: str, pair: tuple[str, str], t: float) -> None:
        self.segment = segment
        self.pair = pair
        self.t = t
        super().__init__(f"segment {segment!r} at t = {t:.2f} s: {pair[0]} collides with {pair[1]}")


class LimitViolation(MotionError):
    """A trajectory leaves a joint's position, velocity or acceleration limit."""

    kind = "unreachable"

    def __init__(self, segment: str, joint: str, quantity: str, value: float, limit: float) -> None:
        self.segment, self.joint, self.quantity, self.value, self.limit = (
            segment,
            joint,
            quantity,
            value,
            limit,
        )
        super().__init__(f"segment {segment!r}: {joint} {quantity} {value:.4g} exceeds {limit:.4g}")
