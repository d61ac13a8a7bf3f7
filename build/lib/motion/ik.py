"""Damped-least-squares IK of the TCP with joint limits, several seeds, top-down grasps.

A parallel gripper is symmetric under a half turn about its approach axis, so a top-down grasp
at yaw and at yaw + pi are the same grasp; the solver tries both and keeps the solution whose
joints (the wrist's above all) stay nearest the current configuration.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from motion.errors import Unreachable
from motion.kinematics import ArmKinematics

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class IKParams:
    tol_position_m: float = 1e-4
    tol_rotation_rad: float = 1e-3
    max_iterations: int = 150
    damping: float = 1e-4
    step_limit_rad: float = 0.3  # largest joint step per iteration
    random_seeds: int = 6


def top_down(position: FloatArray, yaw: float) -> FloatArray:
    """(4, 4) TCP pose with the approach axis (z) down and the closing axis (x) at ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, 0] = (c, s, 0.0)
    T[:3, 1] = (s, -c, 0.0)
    T[:3, 2] = (0.0, 0.0, -1.0)
    T[:3, 3] = position
    return T


def _describe(T: FloatArray) -> str:
    p = T[:3, 3]
    yaw = np.arctan2(T[1, 0], T[0, 0])
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, yaw {np.degrees(yaw):.0f} deg"


def solve_from(
    kin: ArmKinematics, T_world_target: FloatArray, seed: FloatArray, params: IKParams
) -> tuple[FloatArray, float, float]:
    """One DLS run from ``seed``; returns (q, position error [m], rotation error [rad])."""
    target = pin.SE3(kin.T_base_world @ T_world_target)
    q = kin.clip(np.asarray(seed, dtype=float))
    err = np.full(6, np.inf)
    for _ in range(params.max_iterations):
        current = kin.fk_se3(q)
        err = pin.log6(current.actInv(target)).vector
        if (
            np.linalg.norm(err[:3]) < params.tol_position_m
            and np.linalg.norm(err[3:]) < params.tol_rotation_rad
        ):
            break
        J = kin.local_jacobian(q)
        dq = J.T @ np.linalg.solve(J @ J.T + params.damping * np.eye(6), err)
        biggest = np.abs(dq).max()
        if biggest > params.step_limit_rad:
            dq *= params.step_limit_rad / biggest
        q = kin.clip(q + dq)
    return q, float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))


def solve(
    kin: ArmKinematics,
    T_world_target: FloatArray,
    q_current: FloatArray,
    extra_seeds: Sequence[FloatArray] = (),
    params: IKParams | None = None,
    rng: np.random.Generator | None = None,
) -> FloatArray:
    """Joints reaching ``T_world_target``, nearest ``q_current`` among the converged seeds.

    Raises:
        Unreachable: No seed converged within the joint limits.
    """
    params = params or IKParams()
    rng = rng or np.random.default_rng(0)
    lo, hi = kin.limits.lower, kin.limits.upper
    span_lo, span_hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    seeds = [np.asarray(q_current, dtype=float), *extra_seeds]
    seeds += [rng.uniform(span_lo, span_hi) for _ in range(params.random_seeds)]
    best_err = np.inf
    solutions = []
    for seed in seeds:
        q, e_pos, e_rot = solve_from(kin, T_world_target, seed, params)
        best_err = min(best_err, e_pos)
        if e_pos < params.tol_position_m * 10 and e_rot < params.tol_rotation_rad * 10:
            solutions.append(q)
            if seed is seeds[0]:
                break  # the current configuration converged: nearest by construction
    if not solutions:
        raise Unreachable(
            _describe(T_world_target),
            f"IK did not converge from {len(seeds)} seeds (best position error {best_err:.3f} m)",
        )
    return min(solutions, key=lambda q: float(np.abs(q - q_current).sum()))


def solve_top_down(
    kin: ArmKinematics,
    position: FloatArray,
    yaw: float,
    q_current: FloatArray,
    extra_seeds: Sequence[FloatArray] = (),
    params: IKParams | None = None,
) -> tuple[FloatArray, float]:
    """Joints for a top-down grasp at ``position`` [m] and ``yaw`` or ``yaw + pi`` [rad].

    Returns the joints and the yaw actually used, whichever keeps the joints (the last, the
    wrist's rotation, weighted double) nearest ``q_current``.

    Raises:
        Unreachable: Neither yaw is reachable.
    """
    weights = np.ones(kin.n)
    weights[-1] = 2.0
    found: list[tuple[float, FloatArray, float]] = []
    errors = []
    for candidate in (yaw, yaw + np.pi):
        try:
            q = solve(kin, top_down(position, candidate), q_current, extra_seeds, params)
        except Unreachable as exc:
            errors.append(exc.reason)
            continue
        found.append((float((weights * np.abs(q - q_current)).sum()), q, candidate))
    if not found:
        raise Unreachable(_describe(top_down(position, yaw)), "; ".join(errors))
    _, q, used = min(found, key=lambda f: f[0])
    return q, float(np.arctan2(np.sin(used), np.cos(used)))
