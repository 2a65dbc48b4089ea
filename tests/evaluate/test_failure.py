"""A collision's failure fields against hand-built worlds, their columns, counts and page."""

from __future__ import annotations

import dataclasses
import math

import pytest

from lfhcp_data.evaluate.episode import EpisodeSpec, run_episodes
from lfhcp_data.evaluate.failure import Failure, sector
from lfhcp_data.evaluate.page import evaluation_page
from lfhcp_data.evaluate.planners import PlannerSpec
from lfhcp_data.evaluate.planners.safety import SafetyGuard
from lfhcp_data.evaluate.planners.straight import StraightPlanner
from lfhcp_data.evaluate.results import FAILURE_FIELDS, PlannerResults, episodes_table, summarise
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import failure_counts
from lfhcp_data.evaluate.worlds import WorldsFile
from tests.evaluate.helpers import mover, static, world
from tests.evaluate.test_episode import Constant, Parked

SETTINGS = EvaluationSettings()
HALF_LENGTH = SETTINGS.footprint_length / 2
TOL = 0.015  # s: an end time is resolved to one 0.01 s physics step


def run(w, planner):
    return run_episodes([EpisodeSpec(w, 0, 0, 0.0)], planner, SETTINGS)[0]


def test_an_obstacle_driven_into_the_front_of_a_parked_robot():
    # The robot at x = 3 faces -x. The obstacle (r 0.5) comes from x = -5.05 at 1 m/s: its near
    # surface is 7.55 - t from the sensor, inside the 5 m range from t = 2.55, so the first scan
    # showing it is the one at 2.6 s (scans every 0.1 s); contact when its centre reaches
    # 3 - 0.254 - 0.5 = 2.246, at t = 7.296.
    w = world(obstacles=[mover([(0, -5.05, 0), (20, 14.95, 0)], 40.0)])
    result = run(w, Parked())
    f = result.failure
    assert result.outcome == "collision" and f is not None
    assert result.sim_time_s == pytest.approx(5.05 + 3 - HALF_LENGTH - 0.5, abs=TOL)
    assert (f.hit, f.hit_index, f.approach) == ("obstacle", 0, "front")
    assert f.approach_deg == pytest.approx(0.0, abs=1e-6)
    assert f.robot_v_mps == 0.0 and f.stopped and not f.reversing
    assert f.obstacle_speed_mps == pytest.approx(1.0)
    assert f.first_seen_s == pytest.approx(2.6)
    assert f.warning_s == pytest.approx(result.sim_time_s - 2.6)
    assert not f.intervened and f.last_intervention_s is None


def test_first_seen_waits_until_the_obstacle_leaves_the_shadow_of_another():
    # Obstacle 1 (r 0.3) comes from x = -4.05 behind obstacle 0 (r 0.5 at x = -1, near surface
    # x = -0.5), which hides it whole. It is in range from t = 1.75 (near surface 6.75 - t), but
    # its near surface (x = t - 3.75) is in front of obstacle 0's only from t = 3.25: first seen in
    # the scan at 3.3 s; contact when its centre reaches 3 - 0.254 - 0.3, at t = 6.496.
    w = world(obstacles=[static(-1.0, 0.0), mover([(0, -4.05, 0), (20, 15.95, 0)], 40.0, radius=0.3)])
    result = run(w, Parked())
    f = result.failure
    assert f is not None and (f.hit, f.hit_index) == ("obstacle", 1)
    assert result.sim_time_s == pytest.approx(4.05 + 3 - HALF_LENGTH - 0.3, abs=TOL)
    assert f.first_seen_s == pytest.approx(3.3)


def test_a_wall_hit_while_reversing():
    # Backwards (+x) at 1 m/s into a wall at x = 4: contact when the rear is there, the wall's
    # nearest point straight behind.
    result = run(world(walls=[(4.0, -5.0, 4.3, 5.0)], goal=(-20.0, 0.0)), Constant(-1.0))
    f = result.failure
    assert result.outcome == "collision" and f is not None
    assert result.trajectory[-1, 1] == pytest.approx(4.0 - HALF_LENGTH, abs=0.011)
    assert (f.hit, f.hit_index, f.approach) == ("wall", 0, "rear")
    assert abs(f.approach_deg) == pytest.approx(180.0)
    assert f.robot_v_mps == pytest.approx(-1.0) and f.reversing and not f.stopped
    assert f.obstacle_speed_mps is None and f.first_seen_s is None and f.warning_s is None


def test_a_robot_driving_into_an_obstacle_saw_it_from_the_first_scan():
    result = run(world(obstacles=[static(1.5, 0.0)]), StraightPlanner())
    f = result.failure
    assert f is not None and (f.hit, f.approach, f.first_seen_s) == ("obstacle", "front", 0.0)
    assert f.robot_v_mps == pytest.approx(1.0) and not f.stopped and f.obstacle_speed_mps == 0.0


def test_a_safety_check_that_had_intervened_is_recorded_with_its_last_step():
    # Forward at 1 m/s towards an obstacle coming at 1 m/s: the check stops the robot, which the
    # obstacle then hits, the check replacing the command at every step until then.
    w = world(obstacles=[mover([(0, -3.0, 0), (20, 17.0, 0)], 40.0)], goal=(-20.0, 0.0))
    result = run(w, SafetyGuard(Constant(1.0)))
    f = result.failure
    assert result.outcome == "collision" and result.interventions > 0 and f is not None
    assert f.intervened and f.stopped and f.approach == "front"
    assert f.last_intervention_s == pytest.approx(result.trajectory[-2, 0])  # the last control step


@pytest.mark.parametrize(
    ("bearing", "name"),
    [
        (0.0, "front"),
        (45.0, "front"),
        (-45.1, "side"),
        (90.0, "side"),
        (134.9, "side"),
        (-135.0, "rear"),
        (180.0, "rear"),
    ],
)
def test_approach_sectors(bearing, name):
    assert sector(bearing) == name


def test_failure_columns_are_null_but_for_collisions_and_counted_per_tier():
    worlds = WorldsFile(
        source="test",
        worlds=[
            world("free", tier="easy"),
            world("pillar", obstacles=[static(1.5, 0.0)], tier="easy"),
            world("wall", walls=[(1.5, -5.0, 1.8, 5.0)], tier="hard"),
        ],
    )
    episodes = run_episodes(
        [EpisodeSpec(w, i, 0, 0.0) for i, w in enumerate(worlds.worlds)], StraightPlanner(), SETTINGS
    )
    results = [PlannerResults(PlannerSpec("straight", "straight"), episodes)]
    rows = episodes_table(results, worlds).to_pylist()
    assert [r["outcome"] for r in rows] == ["success", "collision", "collision"]
    assert all(rows[0][f.name] is None for f in FAILURE_FIELDS)
    assert [(r["hit"], r["approach"], r["stopped"]) for r in rows[1:]] == [
        ("obstacle", "front", False),
        ("wall", "front", False),
    ]
    assert [f.name for f in FAILURE_FIELDS] == [f.name for f in dataclasses.fields(Failure)]
    groups = summarise(results, worlds, 1, 0, SETTINGS).planners[0].groups
    easy, hard, every = (g.failures for g in groups)
    assert easy is not None and hard is not None and every is not None
    assert (easy.collisions, easy.obstacle, easy.wall, easy.front) == (1, 1, 0, 1)
    assert (hard.collisions, hard.obstacle, hard.wall, hard.unseen) == (1, 0, 1, 0)
    assert (every.collisions, every.front, every.side, every.rear) == (2, 2, 0, 0)
    assert every.warning_s.n == 1 and every.warning_s.mean == pytest.approx(episodes[1].sim_time_s)

    page = evaluation_page(results, worlds, summarise(results, worlds, 1, 0, SETTINGS))
    assert '<h3 id="strip-0-1-0">' in page and '<a href="#strip-0-1-0">pillar</a>' in page
    assert "wall 0" in page and "obstacle 0" in page  # the rows of the collisions section


def test_counts_of_hand_made_failures():
    def failure(**fields):
        base = dict(
            hit="obstacle",
            hit_index=0,
            approach="side",
            approach_deg=90.0,
            robot_v_mps=0.0,
            robot_omega_rps=0.0,
            stopped=True,
            reversing=False,
            obstacle_speed_mps=1.0,
            first_seen_s=1.0,
            warning_s=2.0,
            intervened=False,
            last_intervention_s=None,
        )
        return Failure(**{**base, **fields})

    counts = failure_counts(
        [
            failure(),
            failure(first_seen_s=None, warning_s=None, approach="rear", stopped=False, reversing=True),
            failure(hit="wall", obstacle_speed_mps=None, first_seen_s=None, warning_s=None, intervened=True),
            failure(warning_s=4.0, approach="front"),
        ]
    )
    assert (counts.collisions, counts.obstacle, counts.wall) == (4, 3, 1)
    assert (counts.front, counts.side, counts.rear) == (1, 2, 1)
    assert (counts.stopped, counts.reversing, counts.intervened, counts.unseen) == (3, 1, 1, 1)
    assert counts.warning_s.n == 2 and counts.warning_s.mean == pytest.approx(3.0)
    assert math.isclose(counts.warning_s.low, 0.0) or counts.warning_s.low > 0
