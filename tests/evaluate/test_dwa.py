"""The ``dwa`` baseline as move_base's TrajectoryPlanner with BARN's numbers: the window, the samples,
the cost terms on hand-built cases, and the choice in an open field, before a wall and when boxed in."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.planners.base import Observation
from lfhcp_data.evaluate.planners.dwa import (
    PROFILES,
    DwaConfig,
    dwa_planner,
    inflation_cost,
    l1_to_segment,
    local_goal,
    sample_commands,
    velocity_window,
)
from lfhcp_data.kernels.raycast import beam_angles

C = DwaConfig()


def observe(scan, velocity=(0.0, 0.0), goal=(20.0, 0.0), pose=(0.0, 0.0, 0.0)) -> Observation:
    scan = np.atleast_2d(np.asarray(scan, dtype=np.float32))
    n = len(scan)
    return Observation(
        t=0.0,
        scan=scan,
        scan_is_new=True,
        pose=np.tile(np.asarray(pose, float), (n, 1)),
        velocity=np.tile(np.asarray(velocity, float), (n, 1)),
        goal=np.tile(np.asarray(goal, float), (n, 1)),
        active=np.ones(n, bool),
    )


def wall_ahead(distance: float) -> np.ndarray:
    """A scan (720,) of a wall across the robot's path ``distance`` m ahead, open elsewhere."""
    angles = beam_angles(720)
    ranges = np.full(720, 5.0)
    front = np.abs(angles) < math.radians(80)
    ranges[front] = np.minimum(distance / np.cos(angles[front]), 5.0)
    return ranges


def test_velocity_window_follows_the_acceleration_limits_over_one_control_period():
    window = velocity_window(C, np.array([[0.0, 0.0], [2.0, 3.0], [1.0, 0.0]]), np.array([20.0, 20.0, 0.4]))
    np.testing.assert_allclose(
        window,
        [
            [0.1, 0.5, -1.0, 1.0],  # from rest: 10 m/s^2 and 20 rad/s^2 over 0.05 s, at least min_vel_x
            [1.5, 2.0, 2.0, 3.14],  # capped at max_vel_x and max_vel_theta
            [0.5, 0.2, -1.0, 1.0],  # 0.4 m from the goal: at most 0.4 / sim_time (tp.cpp 543-546)
        ],
    )


def test_samples_cover_the_window_as_create_trajectories_does():
    window = np.array([[0.1, 0.5, -1.0, 1.0]])
    forward, in_place, rates = sample_commands(C, window)
    assert forward.shape == (1, C.vx_samples * C.vtheta_samples, 2)
    per_speed = forward[0].reshape(C.vx_samples, C.vtheta_samples, 2)
    np.testing.assert_allclose(per_speed[:, 0, 0], np.linspace(0.1, 0.5, C.vx_samples))
    assert (per_speed[:, 0, 1] == 0).all()  # omega = 0 first at every speed
    np.testing.assert_allclose(per_speed[0, 1:, 1], np.linspace(-1.0, 1.0, C.vtheta_samples)[:-1])
    assert (np.abs(in_place[0, :, 1]) >= C.min_in_place_vel_theta).all() and (in_place[0, :, 0] == 0).all()
    np.testing.assert_allclose(rates[0], np.linspace(-1.0, 1.0, C.vtheta_samples))


def test_inflation_cost_is_lethal_inscribed_then_decays_to_the_inflation_radius():
    inscribed = C.footprint_width / 2 + C.footprint_padding  # 0.265 m
    costs = inflation_cost(C, np.array([0.0, 0.2, inscribed, 0.28, 0.30, 0.31, np.inf]))
    decay = [math.floor(252 * math.exp(-10 * (d - inscribed))) for d in (0.28, 0.30)]
    np.testing.assert_array_equal(costs, [254, 253, 253, decay[0], decay[1], 0, 0])


def test_path_distance_is_the_four_connected_distance_to_the_plan():
    start, end = np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[2.0, 0.0], [2.0, 2.0]])
    points = np.array([[[1.0, 1.0], [3.0, 1.0]], [[2.0, 0.0], [-1.0, -1.0]]])
    np.testing.assert_allclose(l1_to_segment(points, start, end), [[1.0, 2.0], [2.0, 2.0]])


def test_local_goal_is_where_the_plan_leaves_the_rolling_window():
    position = np.zeros((3, 2))
    goal = np.array([[20.0, 0.0], [3.0, 4.0], [10.0, 10.0]])
    np.testing.assert_allclose(local_goal(position, goal, 5.0), [[5.0, 0.0], [3.0, 4.0], [5.0, 5.0]])


def test_open_field_drives_at_max_vel_x_towards_the_goal():
    planner = dwa_planner()
    planner.reset(2)
    observation = observe(np.full((2, 720), 5.0), velocity=(2.0, 0.0))
    np.testing.assert_allclose(planner.act(observation), [[2.0, 0.0], [2.0, 0.0]])
    planner.reset(1)
    np.testing.assert_allclose(planner.act(observe(np.full(720, 5.0))), [[0.5, 0.0]])  # from rest: the window


def test_a_goal_to_the_left_is_faced_by_an_in_place_turn_to_the_left():
    planner = dwa_planner()
    planner.reset(1)
    command = planner.act(observe(np.full(720, 5.0), velocity=(1.0, 0.0), goal=(0.0, 10.0)))
    # Staying put costs gdist 5; the best arc ends 4.78 m (L1) from the local goal and 0.46 m off
    # the plan (5.13), so the in-place turn whose look-ahead point is nearest the goal wins.
    assert command[0, 0] == 0.0 and command[0, 1] > 0


def test_a_wall_straight_ahead_makes_it_turn_in_place():
    planner = dwa_planner()
    planner.reset(1)
    command = planner.act(observe(wall_ahead(0.5)))
    assert command[0, 0] == 0.0 and abs(command[0, 1]) >= C.min_in_place_vel_theta


def test_a_wall_ahead_slows_it_down():
    planner = dwa_planner()
    planner.reset(1)
    command = planner.act(observe(wall_ahead(1.5), velocity=(2.0, 0.0)))
    assert command[0, 0] < 2.0 or command[0, 1] != 0.0  # the full-speed straight rollout hits the wall


def test_boxed_in_it_backs_up_at_escape_vel_then_only_turns_until_it_has_moved():
    planner = dwa_planner()
    planner.reset(1)
    boxed = observe(np.full(720, 0.36))
    np.testing.assert_allclose(planner.act(boxed), [[C.escape_vel, 0.0]])
    open_field = observe(np.full(720, 5.0), pose=(-0.05, 0.0, 0.0))
    assert planner.act(open_field)[0, 0] == 0.0  # escaping: no forward samples within 0.1 m
    moved = observe(np.full(720, 5.0), pose=(-0.2, 0.0, 0.0))
    assert planner.act(moved)[0, 0] == 0.0  # the escape ends after this step's choice (tp.cpp 743-747)
    assert planner.act(moved)[0, 0] > 0.0
    stopper = dwa_planner(escape_vel=0.0)
    stopper.reset(1)
    np.testing.assert_allclose(stopper.act(boxed), [[0.0, 0.0]])


def test_commands_stay_within_the_limits():
    rng = np.random.default_rng(0)
    planner = dwa_planner()
    planner.reset(16)
    scans = rng.uniform(0.3, 5.0, (16, 720))
    velocity = np.column_stack([rng.uniform(0, 2, 16), rng.uniform(-3.14, 3.14, 16)])
    observation = observe(scans)
    observation = Observation(**{**observation.__dict__, "velocity": velocity})
    command = planner.act(observation)
    v, w = command[:, 0], command[:, 1]
    forward = v > 0
    assert (v[forward] >= C.min_vel_x - 1e-9).all() and (v <= C.max_vel_x + 1e-9).all()
    assert ((v == 0) | (v == C.escape_vel) | forward).all()
    assert (np.abs(w) <= C.max_vel_theta + 1e-9).all()
    assert (np.abs(w[v == 0]) >= C.min_in_place_vel_theta).all()


def test_profiles_and_options():
    assert dwa_planner(profile="barn").c == PROFILES["barn"]
    assert PROFILES["barn"].max_vel_x == 0.5 and PROFILES["dynabarn"].max_vel_x == 2.0
    assert dwa_planner(max_vel_x=1.0).c.max_vel_x == 1.0
    with pytest.raises(InputError, match="profile"):
        dwa_planner(profile="fast")
    with pytest.raises(TypeError, match="max_speed"):
        dwa_planner(max_speed=2)
