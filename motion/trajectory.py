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
    accel_scale: float = 1.0,
) -> JointTrajectory:
    """Time-optimal, jerk-limited move from rest (or ``v_start``) to ``q_goal``, sampled every ``dt``.

    ``speed_scale`` scales every limit; ``accel_scale`` the acceleration and jerk limits once more
    (a gentler move at full speed: carrying an object).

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
    inp.max_acceleration = list(limits.acceleration * speed_scale * accel_scale)
    inp.max_jerk = list(limits.jerk * speed_scale * accel_scale)
    trajectory = ruckig.Trajectory(n)
    try:
        result = ruckig.Ruckig(n).calculate(inp, trajectory)
    except ruckig.RuckigError:
        # Ruckig's step 1 fails numerically when a displacement sits exactly on the boundary
        # between two profile types (e.g. 0.1 rad at a = 5, j = 50: d = 2 a^3 / j^2); a jerk
        # limit 0.1 % lower moves it off the boundary (pantor/ruckig#90).
        inp.max_jerk = list(limits.jerk * speed_scale * accel_scale * JERK_RETRY_SCALE)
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


def time_law(tau: FloatArray, w1: float, w0: float = 0.0) -> FloatArray:
    """Quintic s(tau) on [0, 1]: s = 0, s' = w0, s'' = 0 at 0; s = 1, s' = w1, s'' = 0 at 1.

    ``w0 = w1 = 0`` is the minimum-jerk profile; a non-zero ``w0`` enters the line moving (a
    blend from the joint move before it), a non-zero ``w1`` leaves it moving.
    """
    # s = w0 tau + a3 tau^3 + a4 tau^4 + a5 tau^5 with the three end conditions at tau = 1.
    a3, a4, a5 = np.linalg.solve(
        np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]]),
        np.array([1.0 - w0, w1 - w0, 0.0]),
    )
    return np.asarray(w0 * tau + a3 * tau**3 + a4 * tau**4 + a5 * tau**5)


def line_duration(
    length: float, v_max: float, a_max: float, end_speed: float = 0.0, start_speed: float = 0.0
) -> float:
    """Shortest duration [s] of :func:`time_law` over ``length`` [m] within the speed and acceleration.

    Entering or leaving in motion lets the line finish sooner than the rest-to-rest profile; the
    shortest duration is found on a grid of candidates (the law's peaks have no simple closed
    form), the time law staying monotonic.

    Raises:
        MotionError: The line is too short to take that speed at its ends.
    """
    rest = quintic_duration(length, v_max, a_max)
    if (end_speed <= 0.0 and start_speed <= 0.0) or length <= 0.0:
        return rest
    tau = np.linspace(0.0, 1.0, 101)
    if not _law_within(tau, length, rest, v_max, a_max, end_speed, start_speed):
        # Too short for that speed at its end: the law would run backwards or overshoot the line.
        raise MotionError(
            f"a {length:.3f} m line cannot start at {start_speed:.2f} m/s or end at {end_speed:.2f} m/s"
        )
    best = rest
    for duration in np.linspace(rest, 0.2 * rest, 41):
        if not _law_within(tau, length, float(duration), v_max, a_max, end_speed, start_speed):
            break
        best = float(duration)
    return best


def _law_within(
    tau: FloatArray,
    length: float,
    duration: float,
    v_max: float,
    a_max: float,
    end_speed: float,
    start_speed: float,
) -> bool:
    s = time_law(tau, end_speed * duration / length, start_speed * duration / length)
    speed = np.gradient(s, tau) * length / duration
    accel = np.gradient(speed, tau) / duration
    return not (np.any(np.diff(s) < 0) or speed.max() > v_max * 1.001 or np.abs(accel).max() > a_max * 1.02)


# IK along straight lines, tight: residuals that differ sample to sample would be joint jitter
# (1 mrad at 120 Hz reads as 14 rad/s^2 of acceleration); warm-started, they cost an iteration or
# two. A line's first joints must meet it too (``refine``), or the first step jumps.
LINE_IK = IKParams(tol_position_m=1e-6, tol_rotation_rad=1e-5, max_iterations=100)


def refine(kin: ArmKinematics, q: FloatArray, T: FloatArray) -> FloatArray:
    """``q`` moved onto ``T`` within the line tolerances (a solve to the usual ones is near it)."""
    refined, e_pos, e_rot = solve_from(kin, T, q, LINE_IK)
    return refined if e_pos < 1e-4 and e_rot < 1e-3 else np.asarray(q, dtype=float)


RETIME_SLACK = 1.05  # a retimed line keeps this much below the fastest joint's limit
# A smooth path's accelerations fall with the square of a retime's slow-down; a path with a kink
# (a joint clipped at its limit, a redundant arm's null space turning on a sample) keeps a jump in
# joint velocity whose acceleration falls only as fast as the speed. A retimed line whose
# acceleration excess fell by less than the slow-down to this power is such a path: it is retimed
# again by its acceleration excess itself (what that takes, if the acceleration falls as the
# speed), but never to more than MAX_KINK_SLOWDOWN times slower than the speed first asked; past
# that it is refused, for another grasp or branch, instead of crawling (its ever denser IK samples
# cost seconds of planning).
KINK_EXPONENT = 1.5
MAX_KINK_SLOWDOWN = 4.0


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
    retimes: int = 3,
    start_speed: float = 0.0,
    accel_bound: float = np.inf,
    slowdown: float = 1.0,
) -> JointTrajectory:
    """Straight TCP line from ``T_start`` to ``T_end`` (same orientation), by IK at every sample.

    ``q_start`` must reach ``T_start``: it is the line's first sample unchanged, so segments join
    exactly. Each sample's IK starts from the previous one, so the joints follow one branch. A quintic
    time law (zero acceleration at both ends, ``start_speed`` and ``end_speed`` [m/s] there; the
    minimum-jerk profile when both are 0) keeps speed [m/s] and acceleration [m/s^2] near the
    given values, so the segment before may hand over in motion and the next may start moving.
    The velocities at a moving end are read off the samples (the joint move before or after
    hands over at exactly those).

    A line whose joints would outrun their speed or acceleration limits (near a singularity, or a
    fast line the wrist cannot follow) is planned once more, slower by the ratio it exceeded them
    (its end speeds too, so the hand-overs stay), up to ``retimes`` times (finite differences of
    the IK samples do not scale exactly with the time law). A retimed line whose accelerations
    did not fall as a smooth path's do (``accel_bound``: the most its acceleration ratio may keep)
    has a kink: it is retimed by its acceleration ratio, while the whole slow-down (``slowdown``:
    how many times slower than first asked this line is) stays within
    :data:`MAX_KINK_SLOWDOWN`; see :data:`KINK_EXPONENT`.

    Raises:
        Unreachable: IK fails along the line.
        LimitViolation: Joint positions, speeds or accelerations exceed the limits.
    """
    p0, p1 = T_start[:3, 3], T_end[:3, 3]
    length = float(np.linalg.norm(p1 - p0))
    # A whole number of control periods (never shorter than the time law allows): even samples,
    # so the speeds and accelerations checked below are those a controller will see.
    steps = max(1, int(np.ceil(line_duration(length, speed, accel, end_speed, start_speed) / dt - 1e-9)))
    duration = steps * dt
    times: FloatArray = np.arange(steps + 1, dtype=float) * dt
    w = (end_speed * duration / length, start_speed * duration / length) if length > 0 else (0.0, 0.0)
    s = time_law(times / duration, *w)
    params = LINE_IK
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
    # Velocities from the samples themselves (second order at the ends too): a redundant arm's IK
    # picks its own null-space motion, which the Jacobian's pseudo-inverse would not match.
    velocities: FloatArray = (
        np.asarray(np.gradient(positions, times, axis=0, edge_order=2))
        if len(times) > 2
        else np.zeros_like(positions)
    )
    if not start_speed:
        velocities[0] = 0.0
    if not end_speed:
        velocities[-1] = 0.0
    limits = kin.limits
    _check_positions(name, kin.spec.arm_joints, positions.min(axis=0), positions.max(axis=0), limits)
    secants, accelerations = secant_rates(positions, dt, velocities[0], velocities[-1])
    velocity_ratio = float((np.abs(secants).max(axis=0) / limits.velocity).max())
    accel_ratio = float((np.abs(accelerations).max(axis=0) / limits.acceleration).max())
    # Near a singularity the joints outrun the TCP: the same path, slower, within the limits.
    kinked = accel_ratio > max(1.0, accel_bound)
    k = RETIME_SLACK * max(velocity_ratio, accel_ratio if kinked else float(np.sqrt(accel_ratio)))
    if (
        max(velocity_ratio, accel_ratio) > 1.0
        and retimes > 0
        and (not kinked or slowdown * k <= MAX_KINK_SLOWDOWN)
    ):
        return cartesian_line(
            kin,
            q_start,
            T_start,
            T_end,
            dt,
            speed / k,
            accel / k**2,
            name,
            end_speed / k,
            retimes=retimes - 1,
            start_speed=start_speed / k,
            accel_bound=accel_ratio / k**KINK_EXPONENT,
            slowdown=slowdown * k,
        )
    checks = [("velocity", secants, limits.velocity), ("acceleration", accelerations, limits.acceleration)]
    if kinked:  # what refused it
        checks = [("acceleration (a kink in the joint path)", accelerations, limits.acceleration)]
    for kind, values, limit in checks:
        over = np.abs(values).max(axis=0) - limit
        if (over > 0).any():
            j = int(np.argmax(over))
            raise LimitViolation(
                name, kin.spec.arm_joints[j], kind, float(np.abs(values[:, j]).max()), float(limit[j])
            )
    return JointTrajectory(kin.spec.arm_joints, times, positions, velocities)


def secant_rates(
    positions: FloatArray, dt: float, v_start: FloatArray, v_end: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Speeds and accelerations of evenly sampled ``positions`` (n, joints) as a controller sees
    them: the secants between samples (with the end velocities ``v_start``, ``v_end`` [rad/s]), and
    how fast those change (half a period from each end to its first secant)."""
    secants = np.vstack([v_start, np.diff(positions, axis=0) / dt, v_end])
    spacing = np.full(len(secants) - 1, dt)
    spacing[[0, -1]] = dt / 2
    return secants, np.diff(secants, axis=0) / spacing[:, None]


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
