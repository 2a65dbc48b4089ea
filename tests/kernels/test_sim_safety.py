"""The public deployment's safety check (run_policy.py bch_safety_check) against hand cases."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.kernels.sim.safety import box_boundary, command_unsafe, rollout_pose


def scan_with(ranges_at: dict[int, float]) -> np.ndarray:
    scan = np.full((1, 720), 5.0)
    for beam, r in ranges_at.items():
        scan[0, beam] = r
    return scan


def test_the_box_has_ten_points_a_side_corner_to_corner():
    points = box_boundary()
    assert points.shape == (40, 2)
    np.testing.assert_allclose(points[:10, 1], 0.165)
    np.testing.assert_allclose(points[30:, 0], 0.21)
    np.testing.assert_allclose(points[[0, 9]], [[-0.21, 0.165], [0.21, 0.165]])


def test_rollout_is_twenty_euler_steps_of_ten_milliseconds():
    np.testing.assert_allclose(rollout_pose(np.array([1.0, 0.0])), [0.2, 0.0, 0.0], atol=1e-12)
    # Turning: position first with the old heading, as the public code does.
    v, w = 1.0, 2.0
    x = y = yaw = 0.0
    for _ in range(20):
        x, y, yaw = x + v * np.cos(yaw) * 0.01, y + v * np.sin(yaw) * 0.01, yaw + w * 0.01
    np.testing.assert_allclose(rollout_pose(np.array([v, w])), [x, y, yaw], atol=1e-15)
    assert yaw == pytest.approx(0.4)


def test_an_obstacle_ahead_fails_the_check_only_within_the_rolled_out_box():
    # Straight at 1 m/s: the box front ends at 0.2 + 0.21 = 0.41 m; beams 359 and 360 look ahead.
    for reading, unsafe in ((0.40, True), (0.42, False)):
        scan = np.full((1, 720), 5.0)
        scan[0, 330:390] = reading
        assert command_unsafe(scan, np.array([[1.0, 0.0]]))[0] == unsafe


def test_points_behind_the_field_of_view_are_not_checked():
    # Backing up 1 m (-5 m/s for 0.2 s) puts the whole box behind the robot, bearings beyond
    # +-135 deg where no beam looks: it passes even if every beam reads 1 cm.
    scan = np.full((1, 720), 0.01)
    assert not command_unsafe(scan, np.array([[-5.0, 0.0]]))[0]
    assert command_unsafe(scan, np.array([[-1.0, 0.0]]))[0]  # 0.2 m back: its front face is still seen


def test_l1_distance_of_the_public_code_is_more_cautious_off_axis():
    # The front-left corner at rest: (0.21, 0.165), Euclidean 0.267 m, |x| + |y| 0.375 m.
    da = np.deg2rad(270) / 719
    beam = int(np.floor((np.arctan2(0.165, 0.21) + np.deg2rad(135)) / da))
    scan = np.full((1, 720), 5.0)
    scan[0, beam] = 0.30
    stop = np.zeros((1, 2))
    assert not command_unsafe(scan, stop, metric="euclidean")[0]
    assert command_unsafe(scan, stop, metric="l1")[0]
