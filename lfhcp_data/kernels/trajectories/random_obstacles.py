"""Random dynamic obstacles: noise that is not a critical point (paper "Generating D_train").

Public ``generate_random_dynamic_obs``: the count is drawn from [min, max] inclusive; each
obstacle starts, at plan time 0, at distance U[0, spawn_radius] and bearing U[-135, 135) deg
from the robot, moves at constant velocity (speed U[1, 2], heading U[-pi, pi)), and is kept only
if it stays more than ``random_clearance`` (surface to robot centre) from the plan at every plan
step and is in view at some step (the same test as the critical obstacles). The public code
does not test random obstacles against each other or the critical ones (``random_avoid_obstacles``
adds that) and retries without bound; here ``n * max_tries`` candidates are drawn at once and
the first ``n`` valid ones, in draw order, are kept, so fewer may come back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.kernels.trajectories.motion import (
    check_plan,
    clearance_and_view,
    evaluate_motion,
    motion_positions,
    view_axes,
)
from lfhcp_data.kernels.trajectories.params import TrajectoryParams

_MIN_BLOCK = 32  # candidates tested per pass (at least 2 n); the draws are all made up front


@dataclass(frozen=True)
class RandomSample:
    """The random obstacles of one sample.

    positions: (k, T, 2) centres at the plan steps, m, window frame; velocities: (k, T, 2) m/s
    (constant in time); speed: (k,) m/s; heading: (k,) rad; requested: how many were asked
    for (k = ``count`` <= requested).
    """

    positions: np.ndarray
    velocities: np.ndarray
    speed: np.ndarray
    heading: np.ndarray
    requested: int

    @property
    def count(self) -> int:
        """How many random obstacles came back."""
        return int(self.positions.shape[0])


def _overlaps(a: np.ndarray, b: np.ndarray, min_distance: float) -> np.ndarray:
    """(p, q) bool: trajectories a (p, T, 2), b (q, T, 2) come within min_distance at some step."""
    gap = a[:, None] - b[None]
    return (np.einsum("pqtc,pqtc->pqt", gap, gap) <= min_distance * min_distance).any(axis=-1)


def sample_random_obstacles(
    rng: np.random.Generator,
    n: int | None,
    plan_xy: np.ndarray,
    plan_yaw: np.ndarray,
    times: np.ndarray,
    params: TrajectoryParams = TrajectoryParams(),
    existing: np.ndarray | None = None,
    plan_vel: np.ndarray | None = None,
) -> RandomSample:
    """Draw up to n random obstacles around the plan (n=None: U{random_count_min..max}).

    plan_xy: (T, 2) m; plan_yaw: (T,) rad; times: (T,) s. existing: (K, T, 2) centres of
    obstacles already placed (the critical ones), m; only used with random_avoid_obstacles,
    which then also keeps every kept obstacle more than 2 radius from the earlier kept ones.
    plan_vel: (T, 2) m/s, the recorded velocity, read only by ``fov_axis = "velocity"``.
    Draws, in order: the count (if n is None), then for P = n * max_tries candidates the
    start distance (P,), start bearing (P,), speed (P,) and heading (P,).
    """
    plan_xy, plan_yaw, times = check_plan(plan_xy, plan_yaw, times)
    steps = plan_xy.shape[0]
    existing = np.zeros((0, steps, 2)) if existing is None else np.asarray(existing, dtype=np.float64)
    if existing.ndim != 3 or existing.shape[1:] != (steps, 2):
        raise ValueError(f"existing must have shape (K, {steps}, 2), got {existing.shape}")
    if not np.isfinite(existing).all():
        raise ValueError("existing must be finite (leave empty slots out)")
    if n is None:
        n = int(rng.integers(params.random_count_min, params.random_count_max + 1))
    elif isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative integer or None, got {n!r}")
    n = int(n)

    pool = n * params.max_tries
    half_span = np.radians(params.spawn_span_deg) / 2
    distance = rng.uniform(0.0, params.spawn_radius, pool)
    bearing = rng.uniform(-half_span, half_span, pool) + plan_yaw[0]
    speed = rng.uniform(params.speed_min, params.speed_max, pool)
    heading = rng.uniform(-np.pi, np.pi, pool)
    start = plan_xy[0] + distance[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], axis=-1)
    velocity = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)

    axes = view_axes(plan_xy, plan_yaw, times, params.fov_axis, plan_vel)
    min_distance = params.radius + params.random_clearance
    kept: list[int] = []
    kept_positions = [existing]  # grows only with random_avoid_obstacles
    block_size = max(_MIN_BLOCK, 2 * n)
    for begin in range(0, pool, block_size):
        if len(kept) == n:
            break
        positions = motion_positions(
            start[begin : begin + block_size], times[0], velocity[begin : begin + block_size], times
        )
        clear, visible = clearance_and_view(positions, plan_xy, axes, min_distance, params.fov_deg)
        candidates = np.flatnonzero(clear & visible)
        if not params.random_avoid_obstacles:
            kept.extend((begin + candidates[: n - len(kept)]).tolist())
            continue
        free = ~_overlaps(positions[candidates], np.concatenate(kept_positions), 2 * params.radius).any(
            axis=1
        )
        candidates = candidates[free]
        fresh = positions[candidates]
        hits = _overlaps(fresh, fresh, 2 * params.radius)
        taken: list[int] = []
        for i in range(candidates.size):
            if len(kept) + len(taken) == n:
                break
            if not hits[i, taken].any():
                taken.append(i)
        kept.extend((begin + candidates[taken]).tolist())
        kept_positions.append(fresh[taken])

    idx = np.asarray(kept, dtype=np.int64)
    positions, velocities = evaluate_motion(start[idx], times[0], velocity[idx], times)
    return RandomSample(
        positions=positions,
        velocities=velocities,
        speed=speed[idx],
        heading=heading[idx],
        requested=n,
    )
