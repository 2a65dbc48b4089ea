"""g(K): obstacle trajectories through the critical points (paper eqn. "instantiate_gen_fn").

Each critical obstacle i gets a speed U[speed_min, speed_max] and heading U[-pi, pi) at its
critical time, optionally an acceleration and a jerk, and moves as

    x_i(t) = S_i + V_i dt + A_i dt^2 / 2 + J_i dt^3 / 6,    dt = t - t_crit_i,

so it is exactly at its critical point S_i at t_crit_i. A candidate is rejected when it comes
within ``plan_clearance`` (surface to robot centre) of the plan at any plan step or is never
inside the field of view; ``max_tries`` candidates per obstacle are drawn at once and the first
valid one is kept. The public code instead draws 100 candidates per round and needs at least 20
valid ones per obstacle within 11 rounds, checking only the 32 reference steps; here the check
covers every plan step and one valid candidate in ``max_tries`` suffices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .motion import check_plan, clearance_and_view, evaluate_motion, motion_positions, view_axes
from .params import TrajectoryParams

CRITICAL_NO_VALID_TRAJECTORY = "critical_no_valid_trajectory"
_FIRST_BLOCK = 4  # candidates tested per obstacle in the first pass, doubling after;
# the draws are all made up front, so the blocking never changes the result


@dataclass(frozen=True)
class CriticalSample:
    """One sample of trajectories for the M critical obstacles of a window.

    positions: (M, T, 2) centres at the plan steps, m, window frame.
    velocities: (M, T, 2) m/s, window frame.
    speed: (M,) drawn speed at t_crit, m/s; heading: (M,) drawn heading at t_crit, rad.
    acceleration: (M, 2) m/s^2 and jerk: (M, 2) m/s^3, zero below motion orders 2 and 3.
    tries: (M,) 1-based index of the candidate kept for each obstacle.
    """

    positions: np.ndarray
    velocities: np.ndarray
    speed: np.ndarray
    heading: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    tries: np.ndarray


@dataclass(frozen=True)
class CriticalFailure:
    """No valid trajectory for some critical obstacle within max_tries: the caller drops the window.

    reason: a stable string to count (``critical_no_valid_trajectory``).
    obstacles: indices of the obstacles that failed.
    clearance_rejections, fov_rejections: per failed obstacle, how many of its max_tries
    candidates came too close to the plan, and how many were never in view (a candidate
    can be both).
    """

    reason: str
    obstacles: tuple[int, ...]
    clearance_rejections: tuple[int, ...]
    fov_rejections: tuple[int, ...]


def _polar(rng: np.random.Generator, low: float, high: float, shape: tuple[int, ...]) -> np.ndarray:
    """Vectors (*shape, 2) with magnitude U[low, high] and direction U[-pi, pi)."""
    magnitude = rng.uniform(low, high, shape)
    angle = rng.uniform(-np.pi, np.pi, shape)
    return magnitude[..., None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def sample_critical_obstacles(
    rng: np.random.Generator,
    critical_xy: np.ndarray,
    t_crit_s: np.ndarray,
    plan_xy: np.ndarray,
    plan_yaw: np.ndarray,
    times: np.ndarray,
    params: TrajectoryParams = TrajectoryParams(),
) -> CriticalSample | CriticalFailure:
    """Draw one valid trajectory per critical obstacle, or say which obstacle has none.

    critical_xy: (M, 2) critical points, m, window frame; t_crit_s: (M,) their times, s, on
    the same clock as ``times``. plan_xy: (T, 2) m; plan_yaw: (T,) rad; times: (T,) s of the
    plan steps (``odometry_times()`` or the public code's ``reference_clock_times()``).

    The draws, in this order, are speed (M, R), heading (M, R), then for motion_order >= 2
    acceleration magnitude and direction, for 3 jerk magnitude and direction (R = max_tries),
    all made before any test, so the result depends only on the generator's state.
    """
    plan_xy, plan_yaw, times = check_plan(plan_xy, plan_yaw, times)
    critical_xy = np.asarray(critical_xy, dtype=np.float64)
    t_crit_s = np.asarray(t_crit_s, dtype=np.float64)
    if critical_xy.ndim != 2 or critical_xy.shape[1] != 2:
        raise ValueError(f"critical_xy must have shape (M, 2), got {critical_xy.shape}")
    m = critical_xy.shape[0]
    if t_crit_s.shape != (m,):
        raise ValueError(f"t_crit_s must have shape ({m},), got {t_crit_s.shape}")
    if not (np.isfinite(critical_xy).all() and np.isfinite(t_crit_s).all()):
        raise ValueError("critical_xy and t_crit_s must be finite")

    tries = params.max_tries
    speed = rng.uniform(params.speed_min, params.speed_max, (m, tries))
    heading = rng.uniform(-np.pi, np.pi, (m, tries))
    velocity = speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    acceleration = (
        _polar(rng, 0.0, params.accel_max, (m, tries)) if params.motion_order >= 2 else None
    )
    jerk = _polar(rng, 0.0, params.jerk_max, (m, tries)) if params.motion_order >= 3 else None

    axes = view_axes(plan_xy, plan_yaw, times, params.fov_axis)
    min_distance = params.radius + params.plan_clearance
    chosen = np.full(m, -1)
    clearance_rejections = np.zeros(m, dtype=np.int64)
    fov_rejections = np.zeros(m, dtype=np.int64)
    start, size = 0, _FIRST_BLOCK
    while start < tries and (chosen < 0).any():
        todo = np.flatnonzero(chosen < 0)
        block = (todo, slice(start, start + size))
        positions = motion_positions(
            critical_xy[todo, None],
            t_crit_s[todo, None],
            velocity[block],
            times,
            None if acceleration is None else acceleration[block],
            None if jerk is None else jerk[block],
        )
        clear, visible = clearance_and_view(positions, plan_xy, axes, min_distance, params.fov_deg)
        valid = clear & visible
        found = valid.any(axis=1)
        chosen[todo[found]] = start + valid.argmax(axis=1)[found]
        clearance_rejections[todo] += (~clear).sum(axis=1)
        fov_rejections[todo] += (~visible).sum(axis=1)
        start, size = start + size, 2 * size

    failed = np.flatnonzero(chosen < 0)
    if failed.size:
        return CriticalFailure(
            reason=CRITICAL_NO_VALID_TRAJECTORY,
            obstacles=tuple(int(i) for i in failed),
            clearance_rejections=tuple(int(clearance_rejections[i]) for i in failed),
            fov_rejections=tuple(int(fov_rejections[i]) for i in failed),
        )
    pick = (np.arange(m), chosen)
    kept_acceleration = None if acceleration is None else acceleration[pick]
    kept_jerk = None if jerk is None else jerk[pick]
    positions, velocities = evaluate_motion(
        critical_xy, t_crit_s, velocity[pick], times, kept_acceleration, kept_jerk
    )
    zeros = np.zeros((m, 2))
    return CriticalSample(
        positions=positions,
        velocities=velocities,
        speed=speed[pick],
        heading=heading[pick],
        acceleration=zeros if kept_acceleration is None else kept_acceleration,
        jerk=zeros if kept_jerk is None else kept_jerk,
        tries=chosen + 1,
    )
