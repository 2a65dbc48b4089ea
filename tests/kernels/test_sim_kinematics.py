"""Differential-drive kinematics against hand-computed arcs, and the Jackal's limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lfhcp_data.kernels.sim.kinematics import (
    JACKAL,
    DriveLimits,
    advance_pose,
    clip_command,
    ramp_velocity,
    wrap_angle,
)


def test_straight_line_along_the_heading():
    pose = advance_pose(np.array([1.0, 2.0, math.pi / 6]), np.array([2.0, 0.0]), 1.5)
    np.testing.assert_allclose(
        pose, [1.0 + 3.0 * math.cos(math.pi / 6), 2.0 + 3.0 * math.sin(math.pi / 6), math.pi / 6], atol=1e-12
    )


def test_pure_rotation_stays_in_place():
    pose = advance_pose(np.array([-3.0, 4.0, 0.5]), np.array([0.0, 1.0]), 2.0)
    np.testing.assert_allclose(pose, [-3.0, 4.0, 2.5], atol=1e-12)


def test_quarter_circle_ends_on_the_arc():
    # v = 1 m/s, omega = pi/2 rad/s for 1 s from the origin facing +x: radius 2/pi, a quarter turn
    # to the left ends at (R, R), heading +y.
    radius = 2 / math.pi
    pose = advance_pose(np.array([0.0, 0.0, 0.0]), np.array([1.0, math.pi / 2]), 1.0)
    np.testing.assert_allclose(pose, [radius, radius, math.pi / 2], atol=1e-12)


def test_constant_arc_to_the_right_from_a_turned_pose():
    # Centre of the turn: to the robot's right at distance R = v / |omega|.
    v, w, t, yaw = 1.5, -0.75, 1.7, 2.0
    radius = v / abs(w)
    centre = np.array([math.sin(yaw), -math.cos(yaw)]) * radius
    angle = yaw + math.pi / 2 + w * t  # the robot's bearing from the centre
    expected = centre + radius * np.array([math.cos(angle), math.sin(angle)])
    pose = advance_pose(np.array([0.0, 0.0, yaw]), np.array([v, w]), t)
    np.testing.assert_allclose(pose[:2], expected, atol=1e-12)
    assert pose[2] == pytest.approx(yaw + w * t)


def test_steps_compose_and_the_tiny_turn_limit_is_a_straight_line():
    rng = np.random.default_rng(3)
    pose = np.column_stack([rng.normal(size=(50, 2)), rng.uniform(-3, 3, 50)])
    vel = np.column_stack([rng.uniform(-2, 2, 50), rng.uniform(-4, 4, 50)])
    once = advance_pose(pose, vel, 0.1)
    twice = advance_pose(advance_pose(pose, vel, 0.05), vel, 0.05)
    np.testing.assert_allclose(once[:, :2], twice[:, :2], atol=1e-12)
    np.testing.assert_allclose(wrap_angle(once[:, 2] - twice[:, 2]), 0, atol=1e-12)
    nearly = advance_pose(np.zeros(3), np.array([1.0, 1e-12]), 1.0)
    np.testing.assert_allclose(nearly, [1.0, 5e-13, 1e-12], atol=1e-15)


def test_yaw_is_wrapped():
    pose = advance_pose(np.array([0.0, 0.0, 3.0]), np.array([0.0, 1.0]), 1.0)
    assert pose[2] == pytest.approx(4.0 - 2 * math.pi)
    assert -math.pi <= pose[2] < math.pi


def test_commands_are_clipped_to_the_jackal_limits_and_nan_stops():
    out = clip_command(np.array([[3.0, -9.0], [-2.5, 1.0], [np.nan, np.inf]]))
    np.testing.assert_array_equal(out, [[2.0, -4.0], [-2.0, 1.0], [0.0, 0.0]])
    assert (JACKAL.max_speed, JACKAL.max_yaw_rate, JACKAL.max_accel, JACKAL.max_yaw_accel) == (
        2.0,
        4.0,
        20.0,
        25.0,
    )


def test_velocity_ramps_at_most_the_acceleration_times_the_step():
    limits = DriveLimits(max_accel=1.0, max_yaw_accel=2.0)
    v = ramp_velocity(np.array([0.0, 0.0]), np.array([2.0, -1.0]), 0.1, limits)
    np.testing.assert_allclose(v, [0.1, -0.2])
    v = ramp_velocity(np.array([0.95, 0.0]), np.array([1.0, 0.05]), 0.1, limits)
    np.testing.assert_allclose(v, [1.0, 0.05])  # within one step: the command itself
