"""The synthetic robot: deterministic for a seed, within Jackal limits, and shaped like real driving."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view

from lfhcp_data.config.ingest import IngestConfig, SyntheticConfig
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.frames import yaw_from_quat
from lfhcp_data.sources import read_source

PLAN_STEPS = 233  # docs/method.md section 2: the plan a window's mean speed is taken over


def _synthetic(**changes) -> tuple:
    """The synthetic recording and its config, with ingest.synthetic fields changed."""
    config = IngestConfig(synthetic=SyntheticConfig(**changes))
    return read_source("synthetic", config), config.synthetic


@pytest.fixture(scope="module")
def long_run():
    """Ten minutes of driving: enough legs for the statistics to be stable."""
    return _synthetic(duration_s=600.0, seed=3)


def _speed(odom) -> np.ndarray:
    return np.linalg.norm(odom.vel[:, :2], axis=1)


def test_the_same_seed_gives_the_same_recording_and_another_seed_another():
    first, _ = _synthetic(seed=11)
    again, _ = _synthetic(seed=11)
    other, _ = _synthetic(seed=12)
    for name in ("t", "pos", "ori", "vel", "ang_vel", "cmd_v", "cmd_w"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    assert not np.allclose(first.pos, other.pos)


def test_the_default_recording_gives_thousands_of_windows(config):
    odom = read_source("synthetic", config)
    assert len(odom.t) == 6000
    np.testing.assert_allclose(odom.t, np.arange(6000) / 50.0, atol=0)
    assert len(odom.t) - 249 + 1 > 5000


@pytest.mark.parametrize(
    "limits",
    [
        {},
        {"max_speed": 1.0, "cruise_speed_min": 0.3, "cruise_speed_max": 1.0, "max_accel": 0.5},
        {"max_yaw_rate": 0.8, "max_yaw_accel": 1.0, "max_turn": 3.0, "heading_gain": 5.0},
    ],
    ids=["default", "slow", "sluggish-turns"],
)
def test_speed_yaw_rate_and_accelerations_stay_within_the_limits(limits):
    odom, robot = _synthetic(duration_s=300.0, seed=5, **limits)
    speed, yaw_rate = _speed(odom), odom.ang_vel[:, 2]
    assert speed.max() <= robot.max_speed + 1e-12
    assert np.abs(yaw_rate).max() <= robot.max_yaw_rate + 1e-12
    assert np.abs(np.diff(speed)).max() * 50 <= robot.max_accel + 1e-9
    assert np.abs(np.diff(yaw_rate)).max() * 50 <= robot.max_yaw_accel + 1e-9
    assert (odom.cmd_v >= 0).all() and odom.cmd_v.max() <= robot.cruise_speed_max + 1e-12
    assert np.abs(odom.cmd_w).max() <= robot.max_yaw_rate + 1e-12


def test_velocity_is_the_world_frame_derivative_of_position(long_run):
    odom, robot = long_run
    error = np.abs(np.gradient(odom.pos, 0.02, axis=0) - odom.vel)[1:-1]
    assert np.median(error) < 1e-9 and error.max() <= robot.max_accel * 0.02
    moving = _speed(odom) > 0.1
    heading = np.arctan2(odom.vel[moving, 1], odom.vel[moving, 0])
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (heading - yaw_from_quat(odom.ori[moving])))), 0, atol=1e-9
    )
    yaw = np.unwrap(yaw_from_quat(odom.ori))
    np.testing.assert_allclose(
        np.gradient(yaw, 0.02)[1:-1], odom.ang_vel[1:-1, 2], atol=robot.max_yaw_accel * 0.02
    )


def test_the_robot_is_planar(long_run):
    odom, _ = long_run
    assert not odom.pos[:, 2].any() and not odom.vel[:, 2].any()
    assert not odom.ori[:, :2].any() and not odom.ang_vel[:, :2].any()
    np.testing.assert_allclose(np.linalg.norm(odom.ori, axis=1), 1.0, atol=1e-15)


def test_it_drives_like_a_real_robot(long_run):
    odom, robot = long_run
    speed = _speed(odom)
    moving = speed > 0.1
    assert ((speed[moving] >= 0.5) & (speed[moving] <= 1.5)).mean() > 0.7  # mostly 0.5 to 1.5 m/s
    stopped = speed < 0.01
    assert 0.01 < stopped.mean() < 0.3  # it stops sometimes...
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, stopped.astype(int), 0])))[::2]
    assert runs.max() >= robot.stop_min_s * 50  # ...and waits
    mean_speed = sliding_window_view(speed, PLAN_STEPS).mean(axis=1)
    assert (mean_speed > 0.9).mean() > 0.05  # open-space windows exist
    assert (mean_speed < 0.7).mean() > 0.05  # so do slow ones
    yaw = np.unwrap(yaw_from_quat(odom.ori))
    heading_change = np.abs(yaw[PLAN_STEPS - 1 :] - yaw[: 1 - PLAN_STEPS])
    assert (heading_change > np.pi / 4).mean() > 0.1  # it turns
    assert np.linalg.norm(odom.pos[:, :2], axis=1).max() <= robot.arena_radius + robot.goal_spacing_max
    # The commands lead the motion through the lag: close to the speed, but not equal to it.
    assert np.corrcoef(odom.cmd_v, speed)[0, 1] > 0.8 and np.abs(odom.cmd_v - speed).max() > 0.05


def test_a_duration_shorter_than_one_window_is_refused():
    with pytest.raises(InputError, match="shorter than one window") as caught:
        _synthetic(duration_s=3.0)
    assert caught.value.file == "synthetic"
