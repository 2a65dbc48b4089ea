"""Approach coverage: closing speeds by hand, and the grid scoring only obstacles that close in."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.kernels.coverage.approach import ApproachCoverageAccumulator, closing_speeds


def poses(x0: float, vx: float, steps: int = 3, dt: float = 0.1) -> np.ndarray:
    """(steps, 3) a robot on the x axis at constant speed, yaw 0."""
    t = np.arange(steps) * dt
    return np.stack([x0 + vx * t, np.zeros(steps), np.zeros(steps)], axis=-1)


def test_closing_speeds_by_hand():
    # head on: robot +1 m/s, obstacle 3 m ahead at -1 m/s: 2 m/s at every step
    robot = poses(0.0, 1.0)
    ahead = np.array([3.0, 0.0]) + np.outer(np.arange(3) * 0.1, [-1.0, 0.0])
    np.testing.assert_allclose(closing_speeds(robot, ahead, np.tile([-1.0, 0.0], (3, 1)), 0.1), [2.0] * 3)
    # a still robot, an obstacle at (3, 4) moving -x at 1 m/s: -(3 * -1) / 5 = 0.6 at the first step
    still = poses(0.0, 0.0)
    first = closing_speeds(still, np.array([[3.0, 4.0]] * 3), np.tile([-1.0, 0.0], (3, 1)), 0.1)[0]
    assert first == pytest.approx(0.6)
    # moving apart is negative; coincident centres are NaN
    away = closing_speeds(still, np.array([[1.0, 0.0]] * 3), np.tile([1.0, 0.0], (3, 1)), 0.1)
    np.testing.assert_allclose(away, [-1.0] * 3)
    assert np.isnan(closing_speeds(still, np.zeros((3, 2)), np.ones((3, 2)), 0.1)).all()
    # obstacles broadcast against the robot: (K, T, 2) with (T, 3)
    many = closing_speeds(
        still[None], np.array([[[1.0, 0.0]] * 3, [[0.0, 2.0]] * 3]), np.zeros((2, 3, 2)), 0.1
    )
    np.testing.assert_allclose(many, 0.0)
    with pytest.raises(ValueError, match="T >= 2"):
        closing_speeds(still[:1], np.zeros((1, 2)), np.zeros((1, 2)), 0.1)


def test_the_grid_counts_only_steps_that_close_in_within_bounds():
    grid = ApproachCoverageAccumulator()
    assert grid.shape == (19, 72, 16)
    points = np.array(
        [
            [1.0, 0.0, 1.0],  # counted
            [1.0, 0.0, 1.1],  # the same bin (0.25 m/s bins)
            [1.0, 90.0, 3.9],  # another bin
            [1.0, 0.0, -0.5],  # moving apart: out of bounds
            [1.0, 0.0, np.nan],  # missing
        ]
    )
    grid.update(points, np.array([0, 1, 3, 0, 0]))
    assert grid.dcs() == pytest.approx(100 * 2 / (19 * 72 * 16))
    assert grid.curve([1, 4]) == [
        (1, pytest.approx(100 / (19 * 72 * 16))),
        (4, pytest.approx(200 / (19 * 72 * 16))),
    ]
    assert grid.points()["out_of_bounds"] == 1 and grid.points()["missing"] == 1
