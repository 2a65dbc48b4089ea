"""Plan time axes, polynomial obstacle motion and the plan-relative validity tests.

Shapes: T plan steps (233 for a window), ``...`` any leading batch shape (obstacles, tries).
Everything is in the window frame (robot frame of the base pose; the plan starts at the origin).
"""

from __future__ import annotations

import math

import numpy as np

from lfhcp_data.kernels.bspline import ODOM_HZ, PLAN_STEPS, reference_offsets, reference_times
from lfhcp_data.kernels.trajectories.params import CheckSteps, FovAxis


def odometry_times(plan_steps: int = PLAN_STEPS, odom_hz: int = ODOM_HZ) -> np.ndarray:
    """The odometry clock of the plan steps, ``n / odom_hz`` (s): shape (plan_steps,)."""
    if plan_steps < 2 or odom_hz <= 0:
        raise ValueError(f"need plan_steps >= 2 and odom_hz > 0, got {plan_steps}, {odom_hz}")
    return np.arange(plan_steps, dtype=np.float64) / odom_hz


def reference_clock_times(plan_steps: int = PLAN_STEPS) -> np.ndarray:
    """The public code's time axis of the plan steps (s): shape (plan_steps,).

    ``setup_timesteps_traj`` puts every reference offset (0, 8, 15, 22, 30, ... , 232) at its
    exact reference time (0, 0.15, 0.30, 0.45, ... , 4.65) and interpolates linearly between,
    so an obstacle is exactly at its critical point at step ``round(t_crit * 50)``. It differs
    from ``n / 50`` by at most 0.01 s (at offsets 8, 22, 38, 52, ... where 7.5 k is a half
    and rounds to even) and from the B-spline's ``linspace(0, 4.65, 233)`` by at most 0.018 s.
    """
    offsets = reference_offsets()
    if not 2 <= plan_steps <= offsets[-1] + 1:
        raise ValueError(f"plan_steps must be in [2, {offsets[-1] + 1}], got {plan_steps}")
    return np.interp(np.arange(plan_steps, dtype=np.float64), offsets, reference_times())


def _offsets(times: np.ndarray, t0: np.ndarray) -> np.ndarray:
    """dt = t - t0 as (..., T, 1) for times (T,) and t0 (...)."""
    t0 = np.asarray(t0, dtype=np.float64)[..., None]
    return (np.asarray(times, dtype=np.float64) - t0)[..., None]


def _per_step(vectors: np.ndarray) -> np.ndarray:
    """(..., 2) vectors as (..., 1, 2), to broadcast over the plan steps."""
    return np.asarray(vectors, dtype=np.float64)[..., None, :]


def motion_positions(
    origin: np.ndarray,
    t0: np.ndarray,
    velocity: np.ndarray,
    times: np.ndarray,
    acceleration: np.ndarray | None = None,
    jerk: np.ndarray | None = None,
) -> np.ndarray:
    """Positions (..., T, 2), m, of ``x(t) = S + V dt + A dt^2 / 2 + J dt^3 / 6``, dt = t - t0.

    origin (S, m), velocity (V, m/s), acceleration (A, m/s^2), jerk (J, m/s^3): (..., 2),
    None for a term that is absent; t0: (...) s; times: (T,) s. At dt = 0 the position is S
    bit for bit (every other term is an exact 0).
    """
    dt = _offsets(times, t0)
    rate = _per_step(velocity)
    if acceleration is not None or jerk is not None:
        curve = 0.0 if acceleration is None else _per_step(acceleration) / 2
        if jerk is not None:
            curve = curve + dt * (_per_step(jerk) / 6)
        rate = rate + dt * curve
    return _per_step(origin) + dt * rate


def evaluate_motion(
    origin: np.ndarray,
    t0: np.ndarray,
    velocity: np.ndarray,
    times: np.ndarray,
    acceleration: np.ndarray | None = None,
    jerk: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (..., T, 2), m, and velocities (..., T, 2), m/s, of the motion law.

    Arguments as ``motion_positions``; the velocity is ``V + A dt + J dt^2 / 2``.
    """
    positions = motion_positions(origin, t0, velocity, times, acceleration, jerk)
    dt = _offsets(times, t0)
    velocities = np.broadcast_to(_per_step(velocity), positions.shape).copy()
    if acceleration is not None:
        velocities += dt * _per_step(acceleration)
    if jerk is not None:
        velocities += dt * dt * (_per_step(jerk) / 2)
    return positions, velocities


def check_plan(plan_xy: np.ndarray, plan_yaw: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, ...]:
    """Validate a plan: positions (T, 2) m, yaw (T,) rad, strictly increasing times (T,) s, T >= 2.

    Returns the three as float64 arrays; raises ValueError on a bad shape or a non-finite value.
    """
    plan_xy = np.asarray(plan_xy, dtype=np.float64)
    plan_yaw = np.asarray(plan_yaw, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    if plan_xy.ndim != 2 or plan_xy.shape[1] != 2 or plan_xy.shape[0] < 2:
        raise ValueError(f"plan_xy must have shape (T, 2) with T >= 2, got {plan_xy.shape}")
    n = plan_xy.shape[0]
    if plan_yaw.shape != (n,):
        raise ValueError(f"plan_yaw must have shape ({n},), got {plan_yaw.shape}")
    if times.shape != (n,):
        raise ValueError(f"times must have shape ({n},), got {times.shape}")
    for name, arr in (("plan_xy", plan_xy), ("plan_yaw", plan_yaw), ("times", times)):
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite")
    if not (np.diff(times) > 0).all():
        raise ValueError("times must be strictly increasing")
    return plan_xy, plan_yaw, times


def view_axes(
    plan_xy: np.ndarray,
    plan_yaw: np.ndarray,
    times: np.ndarray,
    fov_axis: FovAxis,
    plan_vel: np.ndarray | None = None,
) -> np.ndarray:
    """Unit vectors (T, 2) the field of view is centred on at each plan step.

    "heading": (cos yaw, sin yaw). "velocity": the direction of the robot's velocity, as the public
    ``is_colliding_w_traj`` uses ``arctan2(vy, vx)`` of the recorded odometry velocity
    (``render_demo_2D_mpi.py:740``): ``plan_vel`` (T, 2) m/s when given, else central differences
    of the positions over ``times``; a standing robot gets arctan2(0, 0) = 0, the +x axis, as there.
    """
    if fov_axis not in ("heading", "velocity"):
        raise ValueError(f"fov_axis must be 'heading' or 'velocity', got {fov_axis!r}")
    if fov_axis == "heading":
        angle = plan_yaw
    else:
        vel = (
            np.gradient(plan_xy, times, axis=0)
            if plan_vel is None
            else np.asarray(plan_vel, dtype=np.float64)
        )
        if vel.shape != plan_xy.shape:
            raise ValueError(f"plan_vel must have shape {plan_xy.shape}, got {vel.shape}")
        angle = np.arctan2(vel[:, 1], vel[:, 0])
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def check_indices(n_steps: int, check_steps: CheckSteps) -> np.ndarray:
    """Plan steps (k,) int64 at which critical trajectories are tested.

    "plan": every step 0 ... n_steps - 1. "reference": the reference offsets that fall on the plan,
    0, 8, 15, 22, ..., 232 for the 233-step plan (the public renderer's ``reference_pt_idx[1:-1]``,
    ``render_demo_2D_mpi.py:484-485``, used at :502 and :535-540).
    """
    if check_steps == "plan":
        return np.arange(n_steps, dtype=np.int64)
    if check_steps != "reference":
        raise ValueError(f"check_steps must be 'plan' or 'reference', got {check_steps!r}")
    offsets = np.asarray(reference_offsets(), dtype=np.int64)
    return offsets[(offsets >= 0) & (offsets < n_steps)]


def clearance_and_view(
    positions: np.ndarray,
    plan_xy: np.ndarray,
    axes: np.ndarray,
    min_distance: float,
    fov_deg: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Which obstacle trajectories keep clear of the plan, and which are ever in view.

    positions: (..., T, 2) obstacle centres at the plan steps; plan_xy: (T, 2); axes: (T, 2)
    unit view axes. ``clear`` (...): centre distance > min_distance (= radius + clearance) at
    every step, time-synchronised (obstacle at step n against the robot at step n), the public
    code's ``collision_distance <= clearance`` rejection. ``visible`` (...): at some step the
    centre bearing is within fov_deg / 2 of the axis (strictly, as the public ``angle_diffs <
    135 deg``); range plays no part.
    """
    dx = positions[..., 0] - plan_xy[:, 0]
    dy = positions[..., 1] - plan_xy[:, 1]
    dist2 = dx * dx + dy * dy
    clear = (dist2 > min_distance * min_distance).all(axis=-1)
    if fov_deg >= 360:
        visible = np.ones(clear.shape, dtype=bool)
    else:
        along = dx * axes[:, 0] + dy * axes[:, 1]
        visible = (along > math.cos(math.radians(fov_deg) / 2) * np.sqrt(dist2)).any(axis=-1)
    return clear, visible
