"""Putting odometry sampled at arbitrary stamps onto a uniform clock (pure numpy, no I/O).

Choices, shared by every reader:

* The clock starts at the first odometry stamp and steps by ``1 / rate_hz`` up to the last
  stamp; nothing is extrapolated.
* Position, linear and angular velocity: linear interpolation between the two neighbouring stamps.
* Orientation: spherical linear interpolation (slerp) on the shorter arc, which is exact for a
  constant angular velocity between the stamps.
* Commands: zero-order hold (the latest command at or before the clock time), 0 before the first
  command and, with a timeout, 0 once the latest command is older than the timeout.
* Stamps within :data:`ON_GRID_TOLERANCE_S` of the clock count as on it, so a recording already
  uniform at the rate (a 50 Hz pickle, a bag stamped every 20 ms) passes through unchanged.
"""

from __future__ import annotations

import numpy as np

ON_GRID_TOLERANCE_S = (
    1e-6  # 1 us: far below any odometry clock's jitter, above float64 rounding of epoch stamps
)
_SLERP_LINEAR_BELOW = 1e-6  # rad: below this arc, slerp and normalised lerp agree to float precision


def uniform_clock(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Times, relative to ``t[0]``, of the uniform clock covering stamps t (T,): shape (N,) s."""
    span = float(t[-1] - t[0])
    steps = int(np.floor((span + ON_GRID_TOLERANCE_S) * rate_hz)) + 1
    return np.arange(steps, dtype=np.float64) / rate_hz


def is_on_clock(t: np.ndarray, clock: np.ndarray) -> bool:
    """Whether stamps t (T,), made relative to ``t[0]``, already are the clock (N,) times."""
    return len(t) == len(clock) and bool(np.all(np.abs((t - t[0]) - clock) <= ON_GRID_TOLERANCE_S))


def interpolate_linear(t: np.ndarray, values: np.ndarray, clock: np.ndarray) -> np.ndarray:
    """Linear interpolation of values (T, D) at stamps t (T,) onto the relative clock (N,): (N, D)."""
    rel = t - t[0]
    return np.column_stack([np.interp(clock, rel, values[:, column]) for column in range(values.shape[1])])


def slerp(t: np.ndarray, quats: np.ndarray, clock: np.ndarray) -> np.ndarray:
    """Slerp of unit quaternions (T, 4) x y z w at stamps t (T,) onto the relative clock (N,): (N, 4).

    Each result lies on the shorter arc between its two neighbouring samples and keeps the sign
    (hemisphere) of the earlier one.
    """
    rel = t - t[0]
    left = np.clip(np.searchsorted(rel, clock, side="right") - 1, 0, len(rel) - 2)
    frac = np.clip((clock - rel[left]) / (rel[left + 1] - rel[left]), 0.0, 1.0)[:, None]
    q0, q1 = quats[left], quats[left + 1]
    dot = np.sum(q0 * q1, axis=1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.minimum(np.abs(dot), 1.0)
    angle = np.arccos(dot)
    sin_angle = np.sin(angle)
    small = angle < _SLERP_LINEAR_BELOW
    safe_sin = np.where(small, 1.0, sin_angle)
    w0 = np.where(small, 1.0 - frac, np.sin((1.0 - frac) * angle) / safe_sin)
    w1 = np.where(small, frac, np.sin(frac * angle) / safe_sin)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def hold(
    cmd_t: np.ndarray, values: np.ndarray, t0: float, clock: np.ndarray, timeout_s: float | None
) -> np.ndarray:
    """Zero-order hold of commands values (C,) stamped cmd_t (C,) s onto ``t0 + clock`` (N,): (N,).

    Stamps must be non-decreasing; of equal stamps the last wins. Before the first command, and
    more than ``timeout_s`` after the latest one (when a timeout is given), the result is 0.
    """
    if len(cmd_t) == 0:
        return np.zeros(len(clock), dtype=np.float64)
    rel = cmd_t - t0
    latest = np.searchsorted(rel, clock + ON_GRID_TOLERANCE_S, side="right") - 1
    valid = latest >= 0
    if timeout_s is not None:
        age = clock - rel[np.maximum(latest, 0)]
        valid &= age <= timeout_s + ON_GRID_TOLERANCE_S
    return np.where(valid, values[np.maximum(latest, 0)], 0.0)
