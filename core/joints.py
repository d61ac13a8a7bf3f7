"""Joint-space data: limits, measured states and time-parametrised trajectories (SI units)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, each an array of shape (n_joints,).

    Attributes:
        lower, upper: Position limits [rad] or [m] for prismatic joints.
        velocity: Maximum speed [rad/s].
        acceleration: Maximum acceleration [rad/s^2].
        jerk: Maximum jerk [rad/s^3].
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray


@dataclass(frozen=True)
class JointState:
    """Measured joint positions [rad] and velocities [rad/s] at ``timestamp`` [s]."""

    names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    timestamp: float


@dataclass(frozen=True)
class JointTrajectory:
    """A time-parametrised joint path sampled at the control rate.

    Attributes:
        joint_names: The joints the columns refer to.
        times: (N,) sample times from the trajectory start [s], strictly increasing, times[0] == 0.
        positions: (N, n_joints) [rad].
        velocities: (N, n_joints) [rad/s].
    """

    joint_names: tuple[str, ...]
    times: FloatArray
    positions: FloatArray
    velocities: FloatArray

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.times[-1])
