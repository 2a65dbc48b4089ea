"""Windowing against hand-computed frames (docs/method.md section 2)."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.kernels.bspline import basis_matrices, knot_vector, reference_offsets, reference_times
from lfhcp_data.kernels.windowing import ENCODER_STEPS, cut_windows, window_bases


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Planar quaternions (x, y, z, w) for headings ``yaw`` (T,)."""
    return np.stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)], axis=1)


def recording(pos_xy: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, ...]:
    t = len(pos_xy)
    pos = np.c_[pos_xy, np.zeros(t)]
    vel = np.gradient(pos, 1 / 50, axis=0)
    return pos, yaw_quat(yaw), vel, np.zeros((t, 2))


def test_reference_offsets_are_the_papers():
    offsets = reference_offsets()
    assert offsets[:12].tolist() == [-8, 0, 8, 15, 22, 30, 38, 45, 52, 60, 68, 75]
    assert offsets[-3:].tolist() == [225, 232, 240]
    assert len(offsets) == 34 and ENCODER_STEPS == 249
    np.testing.assert_allclose(reference_times()[[0, 1, -1]], [-0.15, 0.0, 4.80])
    assert len(knot_vector()) == 38


def test_basis_partition_of_unity_and_derivative():
    b = basis_matrices()
    assert b.position.shape == b.velocity.shape == (233, 34)
    np.testing.assert_allclose(b.position.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(b.velocity.sum(axis=1), 0.0, atol=1e-9)
    np.testing.assert_allclose(b.times[[0, -1]], [0.0, 4.65])
    # control points on a line x = 0.15 (k - 1) reproduce x(t) = t and dx/dt = 1 exactly
    q = (np.arange(34) - 1) * 0.15
    np.testing.assert_allclose(b.position @ q, b.times, atol=1e-12)
    np.testing.assert_allclose(b.velocity @ q, 1.0, atol=1e-9)


def test_window_counts():
    assert len(window_bases(25249, 1)) == 25001
    assert len(window_bases(25249, 4)) == 6251
    assert window_bases(249, 1).tolist() == [8]
    assert len(window_bases(248, 1)) == 0


def test_straight_line_at_one_metre_per_second_gives_plan_x_equal_t():
    t = np.arange(600) / 50
    pos, ori, vel, cmd = recording(np.c_[t, np.zeros_like(t)], np.zeros_like(t))
    w = cut_windows(pos, ori, vel, cmd, np.array([8, 100, 351]))
    plan_t = np.arange(233) / 50
    for i in range(3):
        np.testing.assert_allclose(w.plan_pos[i, :, 0], plan_t, atol=1e-5)
        np.testing.assert_allclose(w.plan_pos[i, :, 1], 0.0, atol=1e-6)
        np.testing.assert_allclose(w.plan_vel[i], np.c_[np.ones(233), np.zeros(233)], atol=1e-4)
        np.testing.assert_allclose(w.encoder[i, :, 0], np.arange(-8, 241) / 50, atol=1e-5)
        np.testing.assert_allclose(w.reference_pts[i, :, 0], reference_offsets() / 50, atol=1e-5)
    np.testing.assert_allclose(w.goal[:, 0], 232 / 50, atol=1e-5)
    np.testing.assert_allclose(w.path_length, 232 / 50, rtol=1e-6)
    np.testing.assert_allclose(w.mean_speed, 1.0, rtol=1e-4)
    assert w.plan_pos[0, 0].tolist() == [0.0, 0.0]


def test_ninety_degree_base_rotates_into_the_robot_frame():
    # heading +90 deg (north), driving north: in the robot frame it drives along +x
    t = np.arange(400) / 50
    pos, ori, vel, cmd = recording(np.c_[np.full_like(t, 3.0), 2.0 + t], np.full_like(t, np.pi / 2))
    w = cut_windows(pos, ori, vel, cmd, np.array([50]))
    np.testing.assert_allclose(w.plan_pos[0, :, 0], np.arange(233) / 50, atol=1e-5)
    np.testing.assert_allclose(w.plan_pos[0, :, 1], 0.0, atol=1e-5)
    np.testing.assert_allclose(w.plan_vel[0, 10], [1.0, 0.0], atol=1e-4)
    np.testing.assert_allclose(w.plan_yaw[0], 0.0, atol=1e-6)
    # the odometry-frame slice keeps world coordinates
    np.testing.assert_allclose(w.odom_pos[0, 0], [3.0, 2.0 + 50 / 50, 0.0], atol=1e-5)


def test_turning_left_shows_positive_y_and_yaw():
    # a left turn on a circle of radius 2 m at 1 m/s, starting heading east
    t = np.arange(500) / 50
    yaw = t / 2.0
    pos, ori, vel, cmd = recording(np.c_[2 * np.sin(yaw), 2 - 2 * np.cos(yaw)], yaw)
    base = 100
    w = cut_windows(pos, ori, vel, cmd, np.array([base]))
    dt = np.arange(233) / 50
    np.testing.assert_allclose(w.plan_pos[0, :, 0], 2 * np.sin(dt / 2), atol=1e-4)
    np.testing.assert_allclose(w.plan_pos[0, :, 1], 2 - 2 * np.cos(dt / 2), atol=1e-4)
    np.testing.assert_allclose(w.plan_yaw[0], dt / 2, atol=1e-5)
    assert w.heading_change[0] == pytest.approx(232 / 50 / 2, abs=1e-5)


def test_bases_outside_the_recording_are_refused():
    pos, ori, vel, cmd = recording(np.zeros((300, 2)), np.zeros(300))
    with pytest.raises(ValueError, match="window bases"):
        cut_windows(pos, ori, vel, cmd, np.array([7]))
    with pytest.raises(ValueError, match="window bases"):
        cut_windows(pos, ori, vel, cmd, np.array([60]))
