"""Episodes against hand-computed outcomes: success, contact with obstacles and walls, timeouts,
the clock start, the BARN score, and scans bit-identical to the render kernel's."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.dynabarn import DynabarnConfig, generate_worlds
from lfhcp_data.evaluate.episode import EpisodeSpec, barn_score, run_episodes
from lfhcp_data.evaluate.planners.base import Observation
from lfhcp_data.evaluate.planners.straight import StraightPlanner
from lfhcp_data.evaluate.run import simulated
from lfhcp_data.evaluate.settings import EvaluationSettings, settings_from
from lfhcp_data.evaluate.worlds import Obstacle, WorldsFile
from lfhcp_data.kernels.raycast import render_scans_mm
from lfhcp_data.kernels.sim.keyframes import peak_speeds
from lfhcp_data.kernels.sim.lidar import scan_metres
from tests.evaluate.helpers import mover, static, world

SETTINGS = EvaluationSettings()
HALF_LENGTH = SETTINGS.footprint_length / 2
SUB = 0.01  # s: one physics step, the resolution of every end time (1 cm of travel at 1 m/s)
TOL = 1.5 * SUB  # an event exactly on a step edge may land on either side of it


class Parked:
    """A planner that never moves and keeps every observation."""

    def __init__(self):
        self.seen: list[Observation] = []

    def reset(self, n_episodes: int) -> None:
        self.n = n_episodes

    def act(self, observation: Observation) -> np.ndarray:
        self.seen.append(observation)
        return np.zeros((len(observation.pose), 2))

    def interventions(self) -> np.ndarray:
        return np.zeros(self.n, dtype=np.int64)


def run(w, planner=None, offset: float = 0.0, settings: EvaluationSettings = SETTINGS):
    return run_episodes([EpisodeSpec(w, 0, 0, offset)], planner or StraightPlanner(), settings)[0]


def test_straight_reaches_the_goal_of_an_empty_world():
    result = run(world())
    assert result.outcome == "success"
    # 1 m/s after a 0.05 s ramp (20 m/s^2): 2 m to come within 1 m of the goal, the clock started
    # once 0.1 m was driven (at 0.12 s).
    assert result.path_length_m == pytest.approx(2.0, abs=TOL)
    assert result.sim_time_s == pytest.approx(2.02, abs=TOL)
    assert result.time_s == pytest.approx(1.90, abs=2 * TOL)
    assert result.min_clearance_m == np.inf
    assert result.score == pytest.approx(0.5)  # T = 1.9 s is under 2 T_opt = 3 s: the best score


def test_straight_collides_with_an_obstacle_on_its_line():
    # The obstacle's surface is at x = 2; the footprint's front touches it when the centre is at
    # x = 2 + half length, 0.746 m from the start.
    result = run(world(obstacles=[static(1.5, 0.0)]))
    assert result.outcome == "collision" and result.score == 0.0
    assert result.min_clearance_m == 0.0
    travelled = 3.0 - 2.0 - HALF_LENGTH
    assert result.path_length_m == pytest.approx(travelled, abs=TOL)
    assert result.sim_time_s == pytest.approx(0.05 + travelled - 0.03, abs=TOL)
    assert result.trajectory[-1, 1] == pytest.approx(2.0 + HALF_LENGTH, abs=TOL)


def test_driving_into_a_wall_is_a_collision():
    result = run(world(walls=[(1.5, -5.0, 1.8, 5.0)]))
    assert result.outcome == "collision"
    assert result.trajectory[-1, 1] == pytest.approx(1.8 + HALF_LENGTH, abs=TOL)


def test_a_robot_that_never_moves_times_out_from_the_start_wait():
    settings = SETTINGS.model_copy(update={"start_wait_s": 1.0})
    result = run(world(timeout=2.0), Parked(), settings=settings)
    assert result.outcome == "timeout"
    assert result.sim_time_s == pytest.approx(3.0, abs=TOL) and result.time_s == pytest.approx(2.0, abs=TOL)
    assert result.path_length_m == 0.0 and result.score == 0.0


def test_an_obstacle_hits_a_parked_robot_before_the_clock_starts():
    # From x = 6 towards the robot at 1 m/s: contact when its centre is at 3 + half length + 0.5.
    w = world(obstacles=[mover([(0, 6, 0), (3, 3, 0)], 10.0)])
    result = run(w, Parked())
    assert result.outcome == "collision" and result.time_s == 0.0
    assert result.sim_time_s == pytest.approx(6 - (3 + HALF_LENGTH + 0.5), abs=TOL)
    # The same world started 1 s later in the obstacles' loop: the hit comes 1 s earlier.
    assert run(w, Parked(), offset=1.0).sim_time_s == pytest.approx(result.sim_time_s - 1.0, abs=TOL)


def test_trajectory_rows_are_the_control_steps_then_the_end():
    result = run(world())
    t = result.trajectory[:, 0]
    np.testing.assert_allclose(t[:-1], np.arange(len(t) - 1) * 0.05, atol=1e-12)
    assert t[-1] == pytest.approx(result.sim_time_s)
    assert result.trajectory[0, 1:4].tolist() == [3.0, 0.0, pytest.approx(np.pi)]
    assert result.trajectory[5, 4] == pytest.approx(1.0)  # v held at the cruise speed


def test_the_planner_gets_scans_bit_identical_to_the_render_kernel_every_second_step():
    obstacles = [static(1.0, 1.5, 0.4), mover([(0, -2, -2), (4, 2, -2)], 4.0)]
    parked = Parked()
    w = world(obstacles=obstacles, timeout=0.5)
    run(w, parked, offset=1.3, settings=SETTINGS.model_copy(update={"start_wait_s": 0.1}))
    first, second, third = parked.seen[:3]
    assert first.scan_is_new and not second.scan_is_new and third.scan_is_new
    centres = w.tracks().positions(1.3)[None]
    np.testing.assert_allclose(
        centres, [[[1.0, 1.5], [-0.7, -2.0]]], atol=1e-12
    )  # the mover 1.3 s along at 1 m/s
    expected = scan_metres(render_scans_mm(first.pose, centres, np.array([0.4, 0.5])))
    assert first.scan.dtype == np.float32 and first.scan.tobytes() == expected.tobytes()
    assert second.scan.tobytes() == first.scan.tobytes()


def test_observations_carry_no_obstacle_state_but_for_a_privileged_planner():
    assert [f.name for f in dataclasses.fields(Observation)] == [
        "t",
        "scan",
        "scan_is_new",
        "pose",
        "velocity",
        "goal",
        "active",
        "world",
    ]
    w = world(obstacles=[mover([(0, 6, 0), (3, 3, 0)], 10.0)])
    plain = Parked()
    run(w, plain)
    assert all(o.world is None for o in plain.seen)

    class Privileged(Parked):
        privileged = True

    seeing = Privileged()
    run(w, seeing)
    view = seeing.seen[0].world
    assert view is not None and view.radii.shape == (1, 1)
    np.testing.assert_allclose(view.centres(2.0), [[[4.0, 0.0]]])  # any time, the future included


def test_lockstep_episodes_match_the_same_episodes_alone():
    worlds = [
        world("a"),
        world("b", obstacles=[static(1.5, 0.0)]),
        world("c", obstacles=[mover([(0, 0, 3), (5, 0, -3)], 5.0)]),
    ]
    together = run_episodes(
        [EpisodeSpec(w, i, 0, 0.3) for i, w in enumerate(worlds)], StraightPlanner(), SETTINGS
    )
    for i, w in enumerate(worlds):
        alone = run_episodes([EpisodeSpec(w, i, 0, 0.3)], StraightPlanner(), SETTINGS)[0]
        assert alone.outcome == together[i].outcome
        np.testing.assert_array_equal(alone.trajectory, together[i].trajectory)


@pytest.mark.parametrize(
    ("success", "time_s", "path_m", "score"),
    [
        (True, 25.0, 20.0, 10 / 25),
        (True, 10.0, 20.0, 0.5),
        (True, 100.0, 20.0, 10 / 80),
        (False, 25.0, 20.0, 0.0),
        (True, 6.0, 4.0, 2 / 6),
    ],
)
def test_barn_score_hand_cases(success, time_s, path_m, score):
    assert barn_score(success, time_s, path_m) == pytest.approx(score)


def test_the_simulator_and_the_baselines_never_import_torch():
    code = (
        "import sys; from lfhcp_data.evaluate.task import run_task, EpisodeTask; "
        "from lfhcp_data.evaluate.planners import planner_spec; from lfhcp_data.evaluate.settings import EvaluationSettings; "
        "from lfhcp_data.evaluate.worlds import World; "
        "w = World(name='w', start={'x': 2.0, 'y': 0.0, 'yaw': 3.14159}, goal={'x': 0.0, 'y': 0.0}, timeout_s=2.0); "
        "[run_task(EpisodeTask(0, planner_spec(n, safety=True), ((w, 0, 0),), 0, EvaluationSettings())) for n in ('straight', 'dwa')]; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_an_obstacle_crossing_the_footprint_between_two_fixed_substeps_is_a_collision():
    """At 100 m/s a 0.1 m obstacle moves 1 m per fixed 0.01 s physics step and lands either side of
    the parked robot's 0.63 m wide contact band; the worlds' fastest motion sets the steps instead."""
    fast = Obstacle(radius=0.1, loop_s=1.0, keyframes=[(0.0, 3.0, -50.5), (1.0, 3.0, 49.5)])
    w = world(obstacles=[fast], timeout=2.0, start=(3.0, 0.0, 0.0), goal=(-20.0, 0.0))
    worlds = WorldsFile(source="test", worlds=[w])
    assert run(w, Parked()).outcome != "collision"  # what fixed substeps missed
    derived = simulated(worlds, SETTINGS)
    assert derived.substeps == math.ceil(
        (SETTINGS.max_speed + 100.0) / SETTINGS.control_hz / SETTINGS.contact_step_m
    )
    hit = run(w, Parked(), settings=derived)
    assert hit.outcome == "collision" and hit.sim_time_s == pytest.approx(
        (50.5 - 0.315) / 100, abs=0.05 / derived.substeps
    )


def test_the_default_worlds_substeps_follow_their_peak_speed_and_a_world_too_fast_to_simulate_is_refused():
    # linear: segments below 2 m/s need no more than the default 5 steps; gazebo (the default since issue
    # 24 part 3, as DynaBARN plays them): the spline's overshoot on short segments peaks near 58 m/s
    assert (
        simulated(generate_worlds(DynabarnConfig(interpolation="linear")), SETTINGS).substeps
        == SETTINGS.substeps
    )
    peak = max(float(peak_speeds(w.tracks()).max()) for w in generate_worlds().worlds)
    assert simulated(generate_worlds(), SETTINGS).substeps == SETTINGS.physics_substeps(peak) > 50
    absurd = Obstacle(radius=0.5, loop_s=1.0, keyframes=[(0.0, 0.0, -5000.0), (1.0, 0.0, 5000.0)])
    with pytest.raises(InputError, match=r"worlds\[0\]\.obstacles.*peaks at 10,000.0 m/s"):
        simulated(WorldsFile(source="test", worlds=[world(obstacles=[absurd])]), SETTINGS)


class Constant:
    """A planner that commands (v, omega) at every step."""

    def __init__(self, v: float, omega: float = 0.0):
        self.command = (v, omega)

    def reset(self, n_episodes: int) -> None:
        self.n = n_episodes

    def act(self, observation: Observation) -> np.ndarray:
        return np.tile(self.command, (len(observation.pose), 1))

    def interventions(self) -> np.ndarray:
        return np.zeros(self.n, dtype=np.int64)


class Counting(Constant):
    """Commands v = 0.1 (k + 1) m/s at its k-th call (from 0), no turn."""

    def __init__(self):
        super().__init__(0.0)
        self.calls = 0

    def act(self, observation: Observation) -> np.ndarray:
        self.calls += 1
        return np.tile((0.1 * self.calls, 0.0), (len(observation.pose), 1))


# A drive that reaches any command within one 0.01 s physics step: rows show the commands that acted.
INSTANT = SETTINGS.model_copy(update={"max_accel": 1000.0, "max_yaw_accel": 1000.0})


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_a_command_acts_latency_steps_after_its_observation_the_first_ones_holding_a_stop(latency):
    far = world(goal=(-20.0, 0.0), timeout=0.5)
    settings = INSTANT.model_copy(update={"latency_steps": latency})
    v = run(far, Counting(), settings=settings).trajectory[:12, 4]
    # Row k + 1 holds the velocity of control step k: the command of call k - latency, 0 before.
    expected = [0.0] + [0.1 * (k - latency + 1) if k >= latency else 0.0 for k in range(11)]
    np.testing.assert_allclose(v, expected, atol=1e-12)


def test_the_acceleration_limits_bound_the_velocity_change_per_second():
    # 2 m/s^2 and 4 rad/s^2 towards (1 m/s, 4 rad/s): per 0.05 s control step, +0.1 m/s and +0.2
    # rad/s, the speed reaching 1 m/s at 0.5 s and the yaw rate 4 rad/s at 1 s.
    slow = SETTINGS.model_copy(update={"max_accel": 2.0, "max_yaw_accel": 4.0})
    rows = run(world(goal=(-20.0, 0.0), timeout=1.5), Constant(1.0, 4.0), settings=slow).trajectory
    k = np.arange(25)
    np.testing.assert_allclose(rows[k, 4], np.minimum(1.0, 0.1 * k), atol=1e-12)
    np.testing.assert_allclose(rows[k, 5], np.minimum(4.0, 0.2 * k), atol=1e-12)
    # Without a turn, the 50 physics steps of the first 0.5 s drive sum(0.02 i x 0.01 s) = 0.255 m.
    straight = run(world(goal=(-20.0, 0.0), timeout=1.5), Constant(1.0), settings=slow).trajectory
    assert straight[10, 1] == pytest.approx(3.0 - 0.255, abs=1e-12)


def test_latency_and_acceleration_settings_are_checked_and_recorded():
    for bad in ({"latency_steps": -1}, {"latency_steps": 101}, {"max_accel": 0}, {"max_yaw_accel": 1e4}):
        with pytest.raises(InputError, match=next(iter(bad))):
            settings_from(bad)
    chosen = settings_from({"latency_steps": 1, "max_accel": 2, "max_yaw_accel": 4})
    assert chosen.limits().max_accel == 2.0 and chosen.limits().max_yaw_accel == 4.0
    assert chosen.model_dump(mode="json")["latency_steps"] == 1
    assert SETTINGS.latency_steps == 0 and (SETTINGS.max_accel, SETTINGS.max_yaw_accel) == (20.0, 25.0)
