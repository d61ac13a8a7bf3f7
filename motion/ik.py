"""Damped-least-squares IK of the TCP with joint limits and several seeds, for any grasp pose.

A parallel gripper is symmetric under a half turn about its approach axis, so a grasp and its
half turn are the same grasp; the solver tries both and keeps the solution whose joints (the
wrist's above all) stay nearest the current configuration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.linalg.lapack import dposv

from core.gripper import grasp_frame
from motion.errors import Unreachable
from motion.kinematics import ArmKinematics

FloatArray = npt.NDArray[np.float64]
STALL_WINDOW = 15  # iterations over which a run must cut its error by a tenth ...
STALL_FAR = 0.05  # ... while its error (position [m] and rotation [rad] together) is above this
HALF_TURN = np.diag([-1.0, -1.0, 1.0, 1.0])  # pi about the TCP's approach axis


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
    return grasp_frame(position, yaw)


def _describe(T: FloatArray) -> str:
    p = T[:3, 3]
    yaw = np.arctan2(T[1, 0], T[0, 0])
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, yaw {np.degrees(yaw):.0f} deg"


def _solve_spd(A: FloatArray, b: FloatArray) -> FloatArray:
    """``A^-1 b`` for a symmetric positive-definite ``A`` (the damped ``J J^T``), by Cholesky.

    LAPACK's ``dposv`` directly: ``np.linalg.solve``'s checks cost four times the solve itself
    at this size (6 x 6), and the IK solves once per iteration.
    """
    _, x, info = dposv(A, b)
    return np.asarray(x if info == 0 else np.linalg.solve(A, b), dtype=np.float64)


def solve_from(
    kin: ArmKinematics, T_world_target: FloatArray, seed: FloatArray, params: IKParams
) -> tuple[FloatArray, float, float]:
    """One DLS run from ``seed``; returns (q, position error [m], rotation error [rad]).

    A run stuck against the joint limits (its error not a tenth smaller over ``STALL_WINDOW``
    iterations while still far off) gives up early: another seed will do better.
    """
    target = pin.SE3(kin.T_base_world @ T_world_target)
    q = kin.clip(np.asarray(seed, dtype=float))
    e_pos = e_rot = math.inf
    damping = params.damping * np.eye(6)
    history: list[float] = []
    for i in range(params.max_iterations):
        current, J = kin.pose_and_jacobian(q)
        err = pin.log6(current.actInv(target)).vector
        # Norms as np.linalg.norm takes them (the square root of the dot), without its overhead.
        e_pos, e_rot = math.sqrt(err[:3] @ err[:3]), math.sqrt(err[3:] @ err[3:])
        if e_pos < params.tol_position_m and e_rot < params.tol_rotation_rad:
            break
        size = math.sqrt(err @ err)
        history.append(size)
        if i >= STALL_WINDOW and size > STALL_FAR and size > 0.9 * history[i - STALL_WINDOW]:
            break
        dq = J.T @ _solve_spd(J @ J.T + damping, err)
        biggest = max(dq.max(), -dq.min())  # the largest |dq|, in two cheap reductions
        if biggest > params.step_limit_rad:
            dq *= params.step_limit_rad / biggest
        q = kin.clip(q + dq)
    return q, e_pos, e_rot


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
    given = [np.asarray(q_current, dtype=float), *extra_seeds]
    n_seeds = len(given) + params.random_seeds
    best_err = np.inf
    solutions: list[FloatArray] = []
    for k in range(n_seeds):
        if solutions and (k == 1 or k == len(given)):
            # The current configuration converged (nearest by construction), or one of the
            # given seeds did: random seeds are for poses none of those reach.
            break
        seed = given[k] if k < len(given) else rng.uniform(span_lo, span_hi)  # drawn when needed
        q, e_pos, e_rot = solve_from(kin, T_world_target, seed, params)
        best_err = min(best_err, e_pos)
        if e_pos < params.tol_position_m * 10 and e_rot < params.tol_rotation_rad * 10:
            solutions.append(q)
    if not solutions:
        raise Unreachable(
            _describe(T_world_target),
            f"IK did not converge from {n_seeds} seeds (best position error {best_err:.3f} m)",
        )
    return min(solutions, key=lambda q: float(np.abs(q - q_current).sum()))


def solve_grasp(
    kin: ArmKinematics,
    T_world_tcp: FloatArray,
    q_current: FloatArray,
    extra_seeds: Sequence[FloatArray] = (),
    params: IKParams | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Joints for a grasp pose (any approach direction) or its half turn about the approach axis.

    A parallel gripper is the same grasp turned by pi about its approach (z) axis; both are
    tried and the one whose joints (the last, the wrist's rotation, weighted double) stay
    nearest ``q_current`` is kept.

    Returns:
        The joints [rad] and the TCP pose actually used (4, 4).

    Raises:
        Unreachable: Neither pose is reachable.
    """
    weights = np.ones(kin.n)
    weights[-1] = 2.0
    found: list[tuple[float, FloatArray, FloatArray]] = []
    errors = []
    for T in (T_world_tcp, T_world_tcp @ HALF_TURN):
        try:
            q = solve(kin, T, q_current, extra_seeds, params)
        except Unreachable as exc:
            errors.append(exc.reason)
            continue
        found.append((float((weights * np.abs(q - q_current)).sum()), q, T))
    if not found:
        raise Unreachable(_describe(T_world_tcp), "; ".join(errors))
    _, q, used = min(found, key=lambda f: f[0])
    return q, used


def solve_top_down(
    kin: ArmKinematics,
    position: FloatArray,
    yaw: float,
    q_current: FloatArray,
    extra_seeds: Sequence[FloatArray] = (),
    params: IKParams | None = None,
) -> tuple[FloatArray, float]:
    """Joints for a vertical grasp at ``position`` [m] and ``yaw`` or ``yaw + pi`` [rad]
    (:func:`solve_grasp`); returns the joints and the yaw used, in (-pi, pi].

    Raises:
        Unreachable: Neither yaw is reachable.
    """
    q, used = solve_grasp(kin, top_down(position, yaw), q_current, extra_seeds, params)
    return q, float(np.arctan2(used[1, 0], used[0, 0]))
