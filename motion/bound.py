"""The time-optimal lower bound of a motion: the same joint path at the same limits, no jerk limit.

TOPP-RA (Pham & Pham 2018, package ``toppra``) finds the fastest time law along a fixed joint path
under joint velocity and acceleration limits. Run on the path a plan's segments trace between two
rests, it says how fast that path could be run at all: no jerk limit, no straight-line speed caps,
no hand-over constraints. The benchmark divides the executed cycle by it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import toppra
import toppra.algorithm
import toppra.constraint

from core import JointLimits, JointTrajectory

FloatArray = npt.NDArray[np.float64]
MIN_STEP_RAD = 1e-6  # samples closer than this (at rest) are one point of the path
GRIDPOINTS = 400


def path_of(segments: list[JointTrajectory]) -> FloatArray:
    """(n, joints) the joint path the segments trace, one after the other, repeated points dropped."""
    points = np.vstack([s.positions for s in segments])
    keep = [0]
    for i in range(1, len(points)):
        if np.abs(points[i] - points[keep[-1]]).max() > MIN_STEP_RAD:
            keep.append(i)
    return points[keep]


def time_optimal_s(path: FloatArray, limits: JointLimits, speed_scale: float = 1.0) -> float:
    """Shortest duration [s] along ``path`` (n, joints) from rest to rest within the joint velocity
    and acceleration limits (times ``speed_scale``)."""
    if len(path) < 2:
        return 0.0
    lengths = np.linalg.norm(np.diff(path, axis=0), axis=1)
    ss = np.concatenate([[0.0], np.cumsum(lengths)])
    ss /= ss[-1]
    spline = toppra.SplineInterpolator(ss, path)
    v = limits.velocity * speed_scale
    a = limits.acceleration * speed_scale
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
    ]
    grid = np.linspace(0.0, 1.0, GRIDPOINTS)
    solver = toppra.algorithm.TOPPRA(
        constraints, spline, gridpoints=grid, parametrizer="ParametrizeConstAccel"
    )
    trajectory = solver.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise ValueError("TOPP-RA found no time law along the path")
    return float(trajectory.duration)
