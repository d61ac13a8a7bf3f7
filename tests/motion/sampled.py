"""Limits read off a sampled trajectory itself (positions and times only), not from its generator."""

from __future__ import annotations

import numpy as np

from core import JointLimits, JointTrajectory
from motion.trajectory import concatenate

SLACK = 1.03  # finite differences of 120 Hz samples, and the IK residuals of straight lines


def worst_ratios(trajectories: list[JointTrajectory], limits: JointLimits) -> dict[str, float]:
    """The worst share of each limit that ``trajectories``, run one after the other, use.

    Velocities are the secants between samples, accelerations the change of those secants over
    the mean of the two intervals; positions are checked by their distance past the limits [rad].
    """
    whole = concatenate(trajectories)
    t, q = whole.times, whole.positions
    h = np.diff(t)
    keep = h > 1e-6  # a segment's last sample may sit a hair after the one before
    v = np.diff(q, axis=0)[keep] / h[keep, None]
    mid = 0.5 * (h[keep][1:] + h[keep][:-1])
    a = np.diff(v, axis=0) / mid[:, None]
    return {
        "position_past_m": float(max((limits.lower - q).max(), (q - limits.upper).max(), 0.0)),
        "velocity": float((np.abs(v) / limits.velocity).max()),
        "acceleration": float((np.abs(a) / limits.acceleration).max()) if len(a) else 0.0,
    }


def assert_within(trajectories: list[JointTrajectory], limits: JointLimits) -> None:
    ratios = worst_ratios(trajectories, limits)
    assert ratios["position_past_m"] < 1e-6, ratios
    assert ratios["velocity"] <= SLACK, ratios
    assert ratios["acceleration"] <= SLACK, ratios
