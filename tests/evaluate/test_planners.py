"""The planners: the DWA baseline on easy cases, and the learned planner deployed as
run_policy.py deploys it (buffers, executed action, local goal, safety check)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lfhcp_data.evaluate.episode import EpisodeSpec, run_episodes
from lfhcp_data.evaluate.planners import PlannerSpec, open_planner
from lfhcp_data.evaluate.planners.base import Observation, goal_direction
from lfhcp_data.evaluate.planners.dwa import DwaPlanner
from lfhcp_data.evaluate.planners.learned import LearnedPlanner
from lfhcp_data.evaluate.planners.safety import SafetyGuard
from lfhcp_data.evaluate.planners.straight import StraightPlanner
from lfhcp_data.evaluate.settings import EvaluationSettings
from tests.evaluate.helpers import Recorder, StubPolicy, goal_seeker, static, world

SETTINGS = EvaluationSettings()


def observe(
    scan: np.ndarray, *, new: bool = True, pose=(0.0, 0.0, 0.0), goal=(5.0, 0.0), active=None
) -> Observation:
    scan = np.atleast_2d(np.asarray(scan, dtype=np.float32))
    n = len(scan)
    return Observation(
        t=0.0,
        scan=scan,
        scan_is_new=new,
        pose=np.tile(np.asarray(pose, float), (n, 1)),
        velocity=np.zeros((n, 2)),
        goal=np.tile(np.asarray(goal, float), (n, 1)),
        active=np.ones(n, bool) if active is None else np.asarray(active),
    )


def one(planner, w):
    return run_episodes([EpisodeSpec(w, 0, 0, 0.0)], planner, SETTINGS)[0]


def test_goal_direction_is_the_unit_vector_to_the_goal_in_the_robot_frame():
    pose = np.array([[1.0, 1.0, math.pi / 2], [0.0, 0.0, 0.0], [2.0, 2.0, 0.3]])
    goal = np.array([[1.0, 6.0], [0.0, -3.0], [2.0, 2.0]])
    np.testing.assert_allclose(goal_direction(pose, goal), [[1, 0], [0, -1], [1, 0]], atol=1e-7)
    assert goal_direction(pose, goal).dtype == np.float32


def test_dwa_reaches_the_goal_of_an_empty_world():
    result = one(DwaPlanner(), world())
    assert result.outcome == "success"
    assert result.path_length_m == pytest.approx(2.0, abs=0.05)  # a straight run at up to 0.5 m/s


def test_dwa_goes_around_a_static_obstacle_that_straight_hits():
    w = world(obstacles=[static(3.0, 0.0)], start=(6.0, 0.0, math.pi), timeout=60.0)
    assert one(StraightPlanner(), w).outcome == "collision"
    result = one(DwaPlanner(), w)
    assert result.outcome == "success"
    assert 0.0 < result.min_clearance_m < 1.0  # it passed the obstacle, not far out
    assert np.abs(result.trajectory[:, 2]).max() > 0.5  # sideways around it


def test_learned_buffers_executed_action_and_goal_follow_run_policy():
    recorder = Recorder(history=3, horizon=2)
    planner = LearnedPlanner(StubPolicy(recorder, 3, 2))
    planner.reset(1)
    a, b = np.full(720, 1.0), np.full(720, 2.0)
    first = planner.act(observe(a, pose=(0.0, 0.0, math.pi / 2), goal=(0.0, 4.0)))
    second = planner.act(observe(a, new=False))
    third = planner.act(observe(b, goal=(0.0, -4.0)))
    np.testing.assert_allclose(
        [first[0], second[0], third[0]], [[1, -1], [2, -2], [3, -3]]
    )  # output[:, -1, 0]
    (s1, p1, g1), (s2, _, _), (s3, p3, g3) = recorder.calls
    assert (s1.numpy() == 1.0).all() and (
        s2.numpy() == 1.0
    ).all()  # L copies of the first scan; no new scan, no shift
    np.testing.assert_array_equal(s3.numpy()[0, :, 0], [1.0, 1.0, 2.0])
    np.testing.assert_array_equal(p1.numpy()[0], np.zeros((3, 2)))  # past actions start as zeros...
    np.testing.assert_array_equal(
        p3.numpy()[0], [[0, 0], [1, -1], [2, -2]]
    )  # ...and take every call's output
    np.testing.assert_allclose(g1.numpy()[0], [1, 0], atol=1e-7)
    np.testing.assert_allclose(g3.numpy()[0], [0, -1], atol=1e-7)


def test_learned_runs_the_policy_on_active_episodes_only():
    recorder = Recorder(history=2, horizon=1)
    planner = LearnedPlanner(StubPolicy(recorder, 2, 1))
    planner.reset(3)
    out = planner.act(observe(np.ones((3, 720)), active=[True, False, True]))
    assert recorder.calls[0][0].shape == (2, 2, 720)
    np.testing.assert_allclose(out, [[1, -1], [0, 0], [1, -1]])


def test_safety_check_stops_then_backs_up_and_the_buffer_keeps_the_policy_output():
    recorder = Recorder(history=2, horizon=1)
    guard = SafetyGuard(LearnedPlanner(StubPolicy(recorder, 2, 1)), backup_speed=-0.2)
    guard.reset(3)
    scans = np.full((3, 720), 5.0)
    scans[1, 330:390] = 0.6  # 0.6 m ahead: clear of the box rolled out at 1 m/s, not at 2 m/s
    scans[2, 330:390] = 0.15  # inside the box even at rest (its front is 0.21 m ahead)
    np.testing.assert_allclose(guard.act(observe(scans)), [[1, -1], [1, -1], [-0.2, 0.0]])  # call 1: v = 1
    np.testing.assert_allclose(
        guard.act(observe(scans, new=False)), [[2, -2], [0, 0], [-0.2, 0.0]]
    )  # call 2: stop
    np.testing.assert_array_equal(guard.interventions(), [0, 1, 2])
    np.testing.assert_array_equal(
        recorder.calls[1][1].numpy()[1], [[0, 0], [1, -1]]
    )  # outputs, not the stops


def test_open_planner_wraps_learned_planners_in_the_safety_check_when_asked():
    for safety, kind in ((True, SafetyGuard), (False, LearnedPlanner)):
        with open_planner(
            PlannerSpec("stub", "learned", policy=goal_seeker, safety=safety), SETTINGS
        ) as planner:
            assert isinstance(planner, kind)
