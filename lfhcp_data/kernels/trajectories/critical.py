"""g(K): obstacle trajectories through the critical points (paper eqn. "instantiate_gen_fn").

Each critical obstacle i gets a speed U[speed_min, speed_max] and heading U[-pi, pi) at its
critical time, optionally an acceleration and a jerk, and moves as

    x_i(t) = S_i + V_i dt + A_i dt^2 / 2 + J_i dt^3 / 6,    dt = t - t_crit_i,

so it is exactly at its critical point S_i at t_crit_i. A candidate is rejected when it comes
within ``plan_clearance`` (surface to robot centre) of the plan at a tested step, or is never
inside the field of view; the tested steps are every plan step or, as the public renderer, the
32 reference steps (``params.check_steps``).

Two rules for how many candidates a window may spend:

- ``sample_critical_obstacles`` (the paper's reading): one sample at a time, ``max_tries``
  candidates per obstacle, the first valid one kept; no valid one drops the window.
- ``sample_critical_batches`` (the public ``generate_obstacle_trajectories``,
  ``LfD_2D/render_demo_2D_mpi.py:483-560``): the window draws batches of ``max_tries`` (public
  ``S_samples`` 100) candidates per obstacle and needs, within one batch, ``n_samples`` valid ones
  for every obstacle (batches are not pooled: :547-553); sample k is the k-th valid draw of each
  obstacle. After ``max_batches`` (public 11) batches short of that, the window is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.kernels.trajectories.motion import (
    check_indices,
    check_plan,
    clearance_and_view,
    evaluate_motion,
    motion_positions,
    view_axes,
)
from lfhcp_data.kernels.trajectories.params import TrajectoryParams

CRITICAL_NO_VALID_TRAJECTORY = "critical_no_valid_trajectory"
CRITICAL_TOO_FEW_IN_BATCH = "critical_too_few_valid_in_batch"
_FIRST_BLOCK = 4  # candidates tested per obstacle in the first pass, doubling after;
# the draws are all made up front, so the blocking never changes the result


@dataclass(frozen=True)
class CriticalSample:
    """One sample of trajectories for the M critical obstacles of a window.

    positions: (M, T, 2) centres at the plan steps, m, window frame.
    velocities: (M, T, 2) m/s, window frame.
    speed: (M,) drawn speed at t_crit, m/s; heading: (M,) drawn heading at t_crit, rad.
    acceleration: (M, 2) m/s^2 and jerk: (M, 2) m/s^3, zero below motion orders 2 and 3.
    tries: (M,) 1-based index of the candidate kept for each obstacle (in its batch's window
    draws, batches counted before it, for ``sample_critical_batches``).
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
    """Too few valid trajectories for some critical obstacle: the caller drops the window.

    reason: a stable string to count (``critical_no_valid_trajectory``, or
    ``critical_too_few_valid_in_batch`` from ``sample_critical_batches``).
    obstacles: indices of the obstacles that failed.
    clearance_rejections, fov_rejections: per failed obstacle, how many of its candidates (of
    the last batch, for batches) came too close to the plan, and how many were never in view (a
    candidate can be both).
    """

    reason: str
    obstacles: tuple[int, ...]
    clearance_rejections: tuple[int, ...]
    fov_rejections: tuple[int, ...]


@dataclass(frozen=True)
class _Draws:
    """Candidate motions of M obstacles, R each: speed, heading (M, R); velocity (M, R, 2); the
    acceleration and jerk (M, R, 2), None below their motion order."""

    speed: np.ndarray
    heading: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray | None
    jerk: np.ndarray | None


def _polar(rng: np.random.Generator, low: float, high: float, shape: tuple[int, ...]) -> np.ndarray:
    """Vectors (*shape, 2) with magnitude U[low, high] and direction U[-pi, pi)."""
    magnitude = rng.uniform(low, high, shape)
    angle = rng.uniform(-np.pi, np.pi, shape)
    return magnitude[..., None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def _draw(rng: np.random.Generator, m: int, count: int, params: TrajectoryParams) -> _Draws:
    """``count`` candidates for each of ``m`` obstacles, in the order speed (m, count), heading,
    then for motion_order >= 2 acceleration magnitude and direction, for 3 jerk magnitude and direction."""
    speed = rng.uniform(params.speed_min, params.speed_max, (m, count))
    heading = rng.uniform(-np.pi, np.pi, (m, count))
    velocity = speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    acceleration = _polar(rng, 0.0, params.accel_max, (m, count)) if params.motion_order >= 2 else None
    jerk = _polar(rng, 0.0, params.jerk_max, (m, count)) if params.motion_order >= 3 else None
    return _Draws(speed, heading, velocity, acceleration, jerk)


def _checked_points(critical_xy: np.ndarray, t_crit_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """critical_xy (M, 2) m and t_crit_s (M,) s as finite float64 arrays, or a ValueError."""
    critical_xy = np.asarray(critical_xy, dtype=np.float64)
    t_crit_s = np.asarray(t_crit_s, dtype=np.float64)
    if critical_xy.ndim != 2 or critical_xy.shape[1] != 2:
        raise ValueError(f"critical_xy must have shape (M, 2), got {critical_xy.shape}")
    m = critical_xy.shape[0]
    if t_crit_s.shape != (m,):
        raise ValueError(f"t_crit_s must have shape ({m},), got {t_crit_s.shape}")
    if not (np.isfinite(critical_xy).all() and np.isfinite(t_crit_s).all()):
        raise ValueError("critical_xy and t_crit_s must be finite")
    return critical_xy, t_crit_s


class _Tester:
    """The validity test of candidates against one plan, at the tested steps (``check_steps``)."""

    def __init__(
        self,
        critical_xy: np.ndarray,
        t_crit_s: np.ndarray,
        plan_xy: np.ndarray,
        plan_yaw: np.ndarray,
        times: np.ndarray,
        params: TrajectoryParams,
        plan_vel: np.ndarray | None,
    ):
        steps = check_indices(len(times), params.check_steps)
        self.critical_xy, self.t_crit_s = critical_xy, t_crit_s
        self.times, self.plan_xy = times[steps], plan_xy[steps]
        self.axes = view_axes(plan_xy, plan_yaw, times, params.fov_axis, plan_vel)[steps]
        self.min_distance = params.radius + params.plan_clearance
        self.fov_deg = params.fov_deg

    def __call__(self, obstacles: np.ndarray, draws: _Draws, block: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(clear, visible) bool (k, r) of candidates ``draws[block]`` of ``obstacles`` (k,)."""
        positions = motion_positions(
            self.critical_xy[obstacles, None],
            self.t_crit_s[obstacles, None],
            draws.velocity[block],
            self.times,
            None if draws.acceleration is None else draws.acceleration[block],
            None if draws.jerk is None else draws.jerk[block],
        )
        return clearance_and_view(positions, self.plan_xy, self.axes, self.min_distance, self.fov_deg)


def _sample(
    critical_xy: np.ndarray,
    t_crit_s: np.ndarray,
    draws: _Draws,
    pick: tuple[np.ndarray, np.ndarray],
    times: np.ndarray,
    tries: np.ndarray,
) -> CriticalSample:
    """The sample made of candidates ``pick`` (obstacle indices (M,), candidate indices (M,)) of ``draws``."""
    acceleration = None if draws.acceleration is None else draws.acceleration[pick]
    jerk = None if draws.jerk is None else draws.jerk[pick]
    positions, velocities = evaluate_motion(
        critical_xy, t_crit_s, draws.velocity[pick], times, acceleration, jerk
    )
    zeros = np.zeros((len(critical_xy), 2))
    return CriticalSample(
        positions=positions,
        velocities=velocities,
        speed=draws.speed[pick],
        heading=draws.heading[pick],
        acceleration=zeros if acceleration is None else acceleration,
        jerk=zeros if jerk is None else jerk,
        tries=tries,
    )


def sample_critical_obstacles(
    rng: np.random.Generator,
    critical_xy: np.ndarray,
    t_crit_s: np.ndarray,
    plan_xy: np.ndarray,
    plan_yaw: np.ndarray,
    times: np.ndarray,
    params: TrajectoryParams = TrajectoryParams(),
    plan_vel: np.ndarray | None = None,
) -> CriticalSample | CriticalFailure:
    """Draw one valid trajectory per critical obstacle, or say which obstacle has none.

    critical_xy: (M, 2) critical points, m, window frame; t_crit_s: (M,) their times, s, on
    the same clock as ``times``. plan_xy: (T, 2) m; plan_yaw: (T,) rad; times: (T,) s of the
    plan steps (``odometry_times()`` or the public code's ``reference_clock_times()``);
    plan_vel: (T, 2) m/s, the recorded velocity, read only by ``fov_axis = "velocity"``.

    The draws, in this order, are speed (M, R), heading (M, R), then for motion_order >= 2
    acceleration magnitude and direction, for 3 jerk magnitude and direction (R = max_tries),
    all made before any test, so the result depends only on the generator's state.
    """
    plan_xy, plan_yaw, times = check_plan(plan_xy, plan_yaw, times)
    critical_xy, t_crit_s = _checked_points(critical_xy, t_crit_s)
    m, tries = critical_xy.shape[0], params.max_tries
    draws = _draw(rng, m, tries, params)
    test = _Tester(critical_xy, t_crit_s, plan_xy, plan_yaw, times, params, plan_vel)
    chosen = np.full(m, -1)
    clearance_rejections = np.zeros(m, dtype=np.int64)
    fov_rejections = np.zeros(m, dtype=np.int64)
    start, size = 0, _FIRST_BLOCK
    while start < tries and (chosen < 0).any():
        todo = np.flatnonzero(chosen < 0)
        clear, visible = test(todo, draws, (todo, slice(start, start + size)))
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
    return _sample(critical_xy, t_crit_s, draws, (np.arange(m), chosen), times, chosen + 1)


def sample_critical_batches(
    rng: np.random.Generator,
    critical_xy: np.ndarray,
    t_crit_s: np.ndarray,
    plan_xy: np.ndarray,
    plan_yaw: np.ndarray,
    times: np.ndarray,
    n_samples: int,
    params: TrajectoryParams = TrajectoryParams(),
    plan_vel: np.ndarray | None = None,
) -> tuple[CriticalSample, ...] | CriticalFailure:
    """``n_samples`` samples of a window by the public renderer's batch rule (module docstring).

    Arguments as ``sample_critical_obstacles``; ``rng`` is the window's (``window_rng``). Each
    batch draws R = max_tries candidates per obstacle in ``sample_critical_obstacles``' order;
    sample k takes, for every obstacle, its k-th valid candidate of the first batch in which every
    obstacle has ``n_samples`` valid ones. Returns the samples in order, or a failure naming the
    obstacles short of ``n_samples`` in the last of ``max_batches`` batches.
    """
    plan_xy, plan_yaw, times = check_plan(plan_xy, plan_yaw, times)
    critical_xy, t_crit_s = _checked_points(critical_xy, t_crit_s)
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    m, size = critical_xy.shape[0], params.max_tries
    test = _Tester(critical_xy, t_crit_s, plan_xy, plan_yaw, times, params, plan_vel)
    every = np.arange(m)
    for batch in range(params.max_batches):
        draws = _draw(rng, m, size, params)
        clear, visible = test(every, draws, (slice(None), slice(None)))
        valid = clear & visible
        counts = valid.sum(axis=1)
        if (counts >= n_samples).all():
            # column k of `ranked` is each obstacle's k-th valid candidate (stable: in draw order)
            ranked = np.argsort(~valid, axis=1, kind="stable")[:, :n_samples]
            return tuple(
                _sample(
                    critical_xy,
                    t_crit_s,
                    draws,
                    (every, ranked[:, k]),
                    times,
                    batch * size + ranked[:, k] + 1,
                )
                for k in range(n_samples)
            )
    short = np.flatnonzero(counts < n_samples)
    return CriticalFailure(
        reason=CRITICAL_TOO_FEW_IN_BATCH,
        obstacles=tuple(int(i) for i in short),
        clearance_rejections=tuple(int((~clear[i]).sum()) for i in short),
        fov_rejections=tuple(int((~visible[i]).sum()) for i in short),
    )
