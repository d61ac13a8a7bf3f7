"""Errors of the motion layer; each names what was asked and why it cannot be done.

Each carries the :class:`core.FailureKind` the controller records for an attempt it ends, and
rebuilds from its facts when pickled (scenario workers send errors across processes).
"""

from __future__ import annotations

from typing import ClassVar

from core import CellError, FailureKind


class MotionError(CellError):
    """Root of motion errors. ``kind`` is the failure kind the controller records."""

    kind: ClassVar[FailureKind] = FailureKind.UNREACHABLE


class Unreachable(MotionError):
    """No joint configuration reaches the target within the limits.

    Attributes:
        target: Human-readable target (position [m], yaw [rad]).
        reason: Why (out of reach, no IK convergence, limits).
    """

    kind = FailureKind.UNREACHABLE

    def __init__(self, target: str, reason: str) -> None:
        self._init_args = (target, reason)
        self.target = target
        self.reason = reason
        super().__init__(f"unreachable target {target}: {reason}")


class PlanCollision(MotionError):
    """A planned configuration puts the robot into the cell model.

    Attributes:
        segment: The plan step, e.g. ``approach``.
        pair: The two colliding bodies (robot link, cell part).
        t: Time into the segment of the first colliding sample [s].
    """

    kind = FailureKind.PLAN_COLLISION

    def __init__(self, segment: str, pair: tuple[str, str], t: float) -> None:
        self._init_args = (segment, pair, t)
        self.segment = segment
        self.pair = pair
        self.t = t
        super().__init__(f"segment '{segment}' at t = {t:.2f} s: {pair[0]} collides with {pair[1]}")


class LimitViolation(MotionError):
    """A trajectory leaves a joint's position, velocity or acceleration limit."""

    kind = FailureKind.UNREACHABLE

    def __init__(self, segment: str, joint: str, quantity: str, value: float, limit: float) -> None:
        self._init_args = (segment, joint, quantity, value, limit)
        self.segment, self.joint, self.quantity, self.value, self.limit = (
            segment,
            joint,
            quantity,
            value,
            limit,
        )
        super().__init__(f"segment '{segment}': {joint} {quantity} {value:.4g} exceeds {limit:.4g}")
