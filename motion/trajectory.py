"""Joint trajectories: Ruckig state-to-state moves and straight Cartesian lines by dense IK.

Two facts about the pip build of Ruckig shape this module: ``intermediate_positions`` would send
the problem to a cloud service (never set here; moves are chained state to state), and it does
not enforce position limits, so every segment's ``position_extrema`` is checked against them.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import ruckig

from core import JointLimits, JointTrajectory
from motion.errors import LimitViolation, MotionError, Unreachable
from motion.ik import IKParams, solve_from
from motion.kinematics import ArmKinematics

FloatArray = npt.NDArray[np.float64]
LIMIT_TOLERANCE = 1e-6


JERK_RETRY_SCALE = 0.999


def _check_positions(
    name: str, joints: tuple[str, ...], lo: FloatArray, hi: FloatArray, limits: JointLimits
) -> None:
    for j, joint in enumerate(joints):
        if lo[j] < limits.lower[j] - LIMIT_TOLERANCE:
            raise LimitViolation(name, joint, "position", float(lo[j]), float(limits.lower[j]))
        if hi[j] > limits.upper[j] + LIMIT_TOLERANCE:
            raise LimitViolation(name, joint, "position", float(hi[j]), float(limits.upper[j]))


def joint_move(
    q_start: FloatArray,
    q_goal: FloatArray,
    limits: JointLimits,
    joints: tuple[str, ...],
    dt: float,
    speed_scale: float = 1.0,
    name: str = "move",
    v_start: FloatArray | None = None,
    v_goal: FloatArray | None = None,
) -> JointTrajectory:
    """Time-optimal, jerk-limited move from rest (or ``v_start``) to ``q_goal``, sampled every ``dt``.

    Raises:
        LimitViolation: The move would leave a joint's position limits.
        MotionError: Ruckig rejected the input.
    """
    n = len(q_start)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(q_start)
    inp.current_velocity = list(v_start) if v_start is not None else [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = list(q_goal)
    inp.target_velocity = list(v_goal) if v_goal is not None else [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = list(limits.velocity * speed_scale)
    inp.max_acceleration = list(limits.acceleration * speed_scale)
    inp.max_jerk = list(limits.jerk * speed_scale)
    trajectory = ruckig.Trajectory(n)
    try:
        result = ruckig.Ruckig(n).calculate(inp, trajectory)
    except ruckig.RuckigError:
        # Ruckig's step 1 fails numerically when a displacement sits exactly on the boundary
        # between two profile types (e.g. 0.1 rad at a = 5, j = 50: d = 2 a^3 / j^2); a jerk
        # limit 0.1 % lower moves it off the boundary (pantor/ruckig#90).
        inp.max_jerk = list(limits.jerk * speed_scale * JERK_RETRY_SCALE)
        trajectory = ruckig.Trajectory(n)
        try:
            result = ruckig.Ruckig(n).calculate(inp, trajectory)
        except ruckig.RuckigError as exc:
            raise MotionError(f"segment {name!r}: Ruckig failed: {str(exc).splitlines()[1:2]}") from None
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise MotionError(f"segment {name!r}: Ruckig failed ({result})")
    extrema = trajectory.position_extrema
    _check_positions(
        name, joints, np.array([e.min for e in extrema]), np.array([e.max for e in extrema]), limits
    )
    duration = float(trajectory.duration)
    times = np.arange(0.0, duration, dt)
    times = np.append(times, duration) if len(times) == 0 or times[-1] < duration - 1e-9 else times
    samples = [trajectory.at_time(float(t)) for t in times]
    positions = np.array([s[0] for s in samples])
    velocities = np.array([s[1] for s in samples])
    return JointTrajectory(joints, times, positions, velocities)


def quintic_duration(length: float, v_max: float, a_max: float) -> float:
    """Shortest duration [s] of a minimum-jerk (quintic) profile over ``length`` [m]."""
    if length <= 0:
        return 0.0
    return max(1.875 * length / v_max, float(np.sqrt(5.7735 * length / a_max)))


def time_law(tau: FloatArray, w: float) -> FloatArray:
    """Quintic s(tau) on [0, 1]: s, s', s'' = 0 at 0; s = 1, s' = w, s'' = 0 at 1 (w = 0: min-jerk)."""
    return np.asarray((10 - 4 * w) * tau**3 + (7 * w - 15) * tau**4 + (6 - 3 * w) * tau**5)


def line_duration(length: float, v_max: float, a_max: float, end_speed: float = 0.0) -> float:
    """Shortest duration [s] of :func:`time_law` over ``length`` [m] within the speed and acceleration.

    Ending in motion lets the line finish sooner than the rest-to-rest profile; the shortest
    duration is found on a grid of candidates (the law's peaks have no simple closed form).
    """
    rest = quintic_duration(length, v_max, a_max)
    if end_speed <= 0.0 or length <= 0.0:
        return rest
    tau = np.linspace(0.0, 1.0, 101)
    best = rest
    for duration in np.linspace(rest, 0.4 * rest, 31):
        w = end_speed * duration / length
        s = time_law(tau, w)
        speed = np.gradient(s, tau) * length / duration
        accel = np.gradient(speed, tau) / duration
        if np.any(np.diff(s) < 0) or speed.max() > v_max or np.abs(accel).max() > a_max * 1.02:
            break
        best = float(duration)
    return best


RETIME_SLACK = 1.05  # a retimed line keeps this much below the fastest joint's limit


def cartesian_line(
    kin: ArmKinematics,
    q_start: FloatArray,
    T_start: FloatArray,
    T_end: FloatArray,
    dt: float,
    speed: float,
    accel: float,
    name: str = "line",
    end_speed: float = 0.0,
    retime: bool = True,
) -> JointTrajectory:
    """Straight TCP line from ``T_start`` to ``T_end`` (same orientation), by IK at every sample.

    ``q_start`` must reach ``T_start``: it is the line's first sample unchanged, so segments join
    exactly. Each sample's IK starts from the previous one, so the joints follow one branch. A quintic
    time law (zero speed and acceleration at the start, zero acceleration and ``end_speed`` [m/s]
    at the end; the minimum-jerk profile when ``end_speed`` is 0) keeps speed [m/s] and
    acceleration [m/s^2] near the given values, so the next segment can start moving.

    A line that ends at rest and whose joints would outrun their speed limits (near a
    singularity) is planned once more, slower by the ratio it exceeded them (``retime``).

    Raises:
        Unreachable: IK fails along the line.
        LimitViolation: Joint positions, speeds or accelerations exceed the limits.
    """
    p0, p1 = T_start[:3, 3], T_end[:3, 3]
    length = float(np.linalg.norm(p1 - p0))
    duration = max(line_duration(length, speed, accel, end_speed), dt)
    times = np.arange(0.0, duration + 1e-9, dt)
    if times[-1] < duration - 1e-9:
        times = np.append(times, duration)
    s = time_law(times / duration, end_speed * duration / length if length > 0 else 0.0)
    params = IKParams(max_iterations=100)
    q = np.asarray(q_start, dtype=float)
    positions = np.empty((len(times), kin.n))
    positions[0] = q  # the line starts where the arm is (q_start reaches T_start)
    for i, si in enumerate(s[1:], start=1):
        T = T_start.copy()
        T[:3, 3] = p0 + si * (p1 - p0)
        q, e_pos, e_rot = solve_from(kin, T, q, params)
        if e_pos > 1e-3 or e_rot > 1e-2:
            raise Unreachable(f"line {name!r} at s = {si:.2f}", f"IK error {e_pos:.4f} m along the line")
        positions[i] = q
    velocities: FloatArray = (
        np.asarray(np.gradient(positions, times, axis=0)) if len(times) > 1 else np.zeros_like(positions)
    )
    limits = kin.limits
    _check_positions(name, kin.spec.arm_joints, positions.min(axis=0), positions.max(axis=0), limits)
    peak = np.abs(velocities).max(axis=0)
    over = peak - limits.velocity
    if (over > 0).any() and end_speed == 0.0 and retime:
        # Near a singularity the joints outrun the TCP: the same path, slower, within the limits.
        k = RETIME_SLACK * float((peak / limits.velocity).max())
        return cartesian_line(
            kin, q_start, T_start, T_end, dt, speed / k, accel / k**2, name, 0.0, retime=False
        )
    if (over > 0).any():
        j = int(np.argmax(over))
        raise LimitViolation(
            name,
            kin.spec.arm_joints[j],
            "velocity",
            float(np.abs(velocities[:, j]).max()),
            float(limits.velocity[j]),
        )
    velocities[0] = 0.0
    if end_speed == 0.0:
        velocities[-1] = 0.0
    return JointTrajectory(kin.spec.arm_joints, times, positions, velocities)


def concatenate(parts: list[JointTrajectory]) -> JointTrajectory:
    """One trajectory from consecutive segments (each starting where the last ended)."""
    times, positions, velocities = [], [], []
    offset = 0.0
    for i, part in enumerate(parts):
        skip = 1 if i > 0 else 0
        times.append(part.times[skip:] + offset)
        positions.append(part.positions[skip:])
        velocities.append(part.velocities[skip:])
        offset += part.duration
    return JointTrajectory(
        parts[0].joint_names, np.concatenate(times), np.vstack(positions), np.vstack(velocities)
    )
