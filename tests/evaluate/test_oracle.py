"""The oracle references: the MPC avoids what straight runs into, oracle-sensed sees only what a
scan could (range, field of view, constant-velocity prediction), and both say they are privileged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lfhcp_data.evaluate.episode import EpisodeSpec, run_episodes
from lfhcp_data.evaluate.planners import PLANNERS
from lfhcp_data.evaluate.planners.base import Observation, WorldView
from lfhcp_data.evaluate.planners.oracle import OracleParameters, oracle, oracle_sensed
from lfhcp_data.evaluate.planners.straight import StraightPlanner
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.kernels.sim.kinematics import JACKAL
from tests.evaluate.helpers import mover, static, world

SETTINGS = EvaluationSettings()


def run(w, planner):
    return run_episodes([EpisodeSpec(w, 0, 0, 0.0)], planner, SETTINGS)[0]


def test_both_are_registered_and_privileged():
    assert PLANNERS.load("oracle") is oracle and PLANNERS.load("oracle-sensed") is oracle_sensed
    assert oracle().privileged and oracle_sensed().privileged


def test_the_oracle_passes_a_crossing_obstacle_that_straight_drives_into():
    # The robot starts 6 m from its goal facing it; a 0.5 m disc sweeps across its line at x = 3
    # from y = -4 to y = 4 and back (8 s each way): straight at 1 m/s meets it there.
    crossing = mover([(0, 3.0, -4.0), (4, 3.0, 0.0), (8, 3.0, 4.0), (12, 3.0, 0.0)], 16.0)
    w = world(start=(6.0, 0.0, math.pi), obstacles=[crossing], timeout=40.0)
    assert run(w, StraightPlanner()).outcome == "collision"
    result = run(w, oracle())
    assert result.outcome == "success"
    assert result.min_clearance_m > 0


def test_the_oracle_keeps_off_a_wall_beside_its_line():
    # A wall 0.3 m beside the line, and an obstacle that pushes the robot towards it.
    w = world(
        start=(6.0, 0.0, math.pi),
        walls=[(0.0, -0.8, 6.0, -0.5)],
        obstacles=[mover([(0, 3.0, 3.0), (4, 3.0, 0.2), (8, 3.0, 3.0)], 8.0)],
        timeout=40.0,
    )
    result = run(w, oracle())
    assert result.outcome == "success" and result.min_clearance_m > 0


def _observation(pose, t=1.0):
    return Observation(
        t=t,
        scan=np.zeros((1, 720), np.float32),
        scan_is_new=True,
        pose=np.asarray([pose], float),
        velocity=np.zeros((1, 2)),
        goal=np.asarray([[0.0, 0.0]]),
        active=np.ones(1, bool),
    )


def test_oracle_sensed_predicts_seen_obstacles_at_their_velocity_and_drops_the_unseen():
    # Robot at the origin facing +x. Obstacle 0 ahead moving +y at 0.5 m/s; obstacle 1 behind
    # (outside the 270 degree field of view); obstacle 2 ahead but 6 m away (beyond 5 m).
    def centres(t):
        return np.asarray([[[2.0, 0.5 * t], [-2.0, 0.0], [6.6, 0.0]]])

    view = WorldView(centres=centres, radii=np.full((1, 3), 0.5), walls=np.zeros((1, 0, 4)))
    planner = oracle_sensed()
    times = np.asarray([1.5, 3.0])
    seen = planner._obstacles(_observation((0.0, 0.0, 0.0)), view, np.asarray([0]), times)
    assert seen.shape == (2, 1, 3, 2)
    np.testing.assert_allclose(seen[:, 0, 0], [[2.0, 0.5 + 0.5 * 0.5], [2.0, 0.5 + 0.5 * 2.0]])
    assert np.isnan(seen[:, 0, 1:]).all()
    # The privileged oracle sees all three, at their true future positions.
    truth = oracle()._obstacles(_observation((0.0, 0.0, 0.0)), view, np.asarray([0]), times)
    np.testing.assert_allclose(truth[1, 0], centres(3.0)[0])


def test_commands_stay_within_the_drive_limits_and_parameters_are_checked():
    commands = OracleParameters(speeds=(-9.0, 0.0, 9.0), yaw_rates=(-99.0, 99.0)).commands
    assert np.abs(commands[:, 0]).max() <= JACKAL.max_speed
    assert np.abs(commands[:, 1]).max() <= JACKAL.max_yaw_rate
    with pytest.raises(ValueError, match="step_s"):
        OracleParameters(horizon_s=0.05, step_s=0.1)
    with pytest.raises(ValueError, match="margin_m"):
        OracleParameters(margin_m=-0.1)


def test_an_oracle_given_no_world_says_why():
    planner = oracle()
    planner.reset(1)
    with pytest.raises(ValueError, match="read the worlds"):
        planner.act(_observation((3.0, 0.0, math.pi)))


def test_a_static_obstacle_off_the_line_changes_nothing():
    w = world(obstacles=[static(1.5, 3.0)])
    assert run(w, oracle()).outcome == "success"
