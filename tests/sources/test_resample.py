"""The uniform clock: no extrapolation, slerp on the short arc, zero-order hold with a timeout."""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.frames import yaw_from_quat
from lfhcp_data.sources.resample import hold, interpolate_linear, is_on_clock, slerp, uniform_clock


def _yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Planar quaternions (N, 4) of headings yaw (N,) rad."""
    return np.column_stack([0 * yaw, 0 * yaw, np.sin(yaw / 2), np.cos(yaw / 2)])


def _yaw_error(quats: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Wrapped heading error (N,) rad of quaternions (N, 4) against headings yaw (N,)."""
    return np.angle(np.exp(1j * (yaw_from_quat(quats) - yaw)))


def test_the_clock_covers_the_stamps_without_extrapolating():
    assert len(uniform_clock(np.array([10.0, 11.0]), 50.0)) == 51
    assert len(uniform_clock(np.array([10.0, 10.999]), 50.0)) == 50
    t = 1_700_000_000.0 + np.arange(100) / 50.0
    clock = uniform_clock(t, 50.0)
    assert is_on_clock(t, clock)
    assert not is_on_clock(t + np.r_[0, 1e-4, np.zeros(98)], clock)


def test_linear_interpolation_is_exact_for_linear_motion():
    t = np.cumsum(np.r_[0.0, np.random.default_rng(0).uniform(0.01, 0.05, 50)])
    values = np.column_stack([2 * t + 1, -t, 0 * t])
    clock = uniform_clock(t, 50.0)
    at = t[0] + clock
    expected = np.column_stack([2 * at + 1, -at, 0 * at])
    np.testing.assert_allclose(interpolate_linear(t, values, clock), expected, atol=1e-12)


def test_slerp_is_exact_at_constant_yaw_rate_and_takes_the_short_arc():
    t = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.05, 0.2, 40)])  # 5 to 20 Hz
    quats = _yaw_quat(1.3 * t)
    quats[1::2] *= -1  # the same rotations, alternate hemispheres
    clock = uniform_clock(t, 50.0)
    out = slerp(t, quats, clock)
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(_yaw_error(out, 1.3 * clock), 0.0, atol=1e-12)
    # Normalised lerp of the same samples (hemispheres aligned) is measurably off between them.
    left = np.clip(np.searchsorted(t, clock, side="right") - 1, 0, len(t) - 2)
    frac = ((clock - t[left]) / (t[left + 1] - t[left]))[:, None]
    q0, q1 = _yaw_quat(1.3 * t[left]), _yaw_quat(1.3 * t[left + 1])
    nlerp = (1 - frac) * q0 + frac * q1
    assert np.abs(_yaw_error(nlerp / np.linalg.norm(nlerp, axis=1, keepdims=True), 1.3 * clock)).max() > 1e-5


def test_slerp_of_identical_quaternions_is_that_quaternion():
    t = np.array([0.0, 0.1])
    q = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(slerp(t, q, uniform_clock(t, 50.0)), np.tile([0.0, 0, 0, 1], (6, 1)))


def test_hold_keeps_the_latest_command_zero_before_and_after_timeout():
    cmd_t = np.array([0.05, 0.05, 0.2])
    values = np.array([1.0, 2.0, 3.0])  # of the two at 0.05 s the later wins
    clock = np.arange(20) / 50.0
    held = hold(cmd_t, values, 0.0, clock, timeout_s=0.1)
    expected = np.zeros(20)
    expected[3:8] = 2.0  # 0.06 .. 0.14 s; 0.16 s is 0.11 s after the command: timed out
    expected[10:16] = 3.0  # 0.20 .. 0.30 s
    np.testing.assert_array_equal(held, expected)
    np.testing.assert_array_equal(hold(cmd_t, values, 0.0, clock, timeout_s=None)[10:], 3.0)
    np.testing.assert_array_equal(hold(np.zeros(0), np.zeros(0), 0.0, clock, timeout_s=None), 0.0)
