"""The sample and render stages' task functions on hand-built windows (no training involved)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.executors import LocalExecutor
from lfhcp_data.kernels.coverage import PAPER_BINS, obstacle_components
from lfhcp_data.kernels.coverage.bins import flat_bins
from lfhcp_data.kernels.scene import goal_vectors, obstacle_states, scan_poses
from lfhcp_data.kernels.trajectories import odometry_times
from lfhcp_data.stages.motion_tables import MOTION_FIELDS
from lfhcp_data.stages.render import STEPS_AT, Scenes, has_return, scans_of
from lfhcp_data.stages.sample import Task, WindowInput, choose_draws, pool_windows, sample_windows


def straight_window(window_id: int, critical: bool = True, speed: float = 1.0) -> WindowInput:
    t = odometry_times()
    plan = np.stack([speed * t, np.zeros_like(t)], axis=1)
    cmd = np.stack([np.full_like(t, speed), np.zeros_like(t)], axis=1)
    xy = np.array([[2.0, 0.9], [3.5, -1.0]]) if critical else np.zeros((0, 2))
    tc = np.array([1.95, 3.3]) if critical else np.zeros(0)
    return WindowInput(
        window_id, critical, xy, tc, plan, np.zeros(233), cmd, speed, np.gradient(plan, t, axis=0)
    )


def run_sample(windows, config, workers=1, per_task=2):
    tasks = [
        Task(i, tuple(windows[a : a + per_task]), config)
        for i, a in enumerate(range(0, len(windows), per_task))
    ]
    out = {}
    with LocalExecutor(workers) as executor:
        executor.run(sample_windows, tasks, lambda task, tables: out.__setitem__(task.index, tables))
    return [out[i] for i in sorted(out)]


def test_sample_makes_s2_sequences_with_critical_obstacles_through_their_points():
    config = SampleConfig(samples_per_window=4, random_count_min=2, random_count_max=3)
    ((seqs, obs, wins),) = run_sample([straight_window(7)], config)
    kinds = seqs.column("kind").to_pylist()
    assert kinds.count("critical") == 4 and set(kinds) <= {"critical", "open_space"}
    assert wins.column("critical_sequences").to_pylist() == [4]
    crit = obs.filter(pa.compute.equal(obs.column("kind"), 1))
    assert crit.num_rows == 8  # 2 critical obstacles x 4 samples
    np.testing.assert_allclose(crit.column("x").to_numpy().reshape(4, 2), [[2.0, 3.5]] * 4)
    np.testing.assert_allclose(crit.column("t0").to_numpy().reshape(4, 2), [[1.95, 3.3]] * 4)
    speed = np.hypot(crit.column("vx").to_numpy(), crit.column("vy").to_numpy())
    assert ((speed >= 1.0) & (speed <= 2.0)).all()
    n_random = seqs.filter(pa.compute.equal(seqs.column("kind"), "critical")).column("n_random").to_numpy()
    assert ((n_random >= 2) & (n_random <= 3)).all()


def test_several_trajectories_per_point_pass_through_every_point_and_keep_the_first_draw():
    one = SampleConfig(samples_per_window=3, random_obstacles=False, open_space=False)
    three = SampleConfig(
        samples_per_window=3, random_obstacles=False, open_space=False, trajectories_per_point=3
    )
    ((_, obs1, _),) = run_sample([straight_window(7)], one)
    ((seqs3, obs3, _),) = run_sample([straight_window(7)], three)
    assert seqs3.column("n_critical").to_pylist() == [6, 6, 6]  # 3 sets x 2 points per sample
    x = obs3.column("x").to_numpy().reshape(3, 3, 2)  # sample, set, point
    t0 = obs3.column("t0").to_numpy().reshape(3, 3, 2)
    np.testing.assert_allclose(x, np.broadcast_to([2.0, 3.5], x.shape))  # every set through the points
    np.testing.assert_allclose(t0, np.broadcast_to([1.95, 3.3], t0.shape))
    v3 = np.stack([obs3.column("vx").to_numpy(), obs3.column("vy").to_numpy()], -1).reshape(3, 3, 2, 2)
    v1 = np.stack([obs1.column("vx").to_numpy(), obs1.column("vy").to_numpy()], -1).reshape(3, 2, 2)
    np.testing.assert_array_equal(v3[:, 0], v1)  # the first set is the one-per-point sample's draw
    assert not np.allclose(v3[:, 1], v3[:, 0]) and not np.allclose(
        v3[:, 2], v3[:, 1]
    )  # the others are new draws
    assert obs3.column("slot").to_pylist() == list(range(6)) * 3


def test_fast_aligned_window_gives_open_space_and_slow_one_does_not():
    config = SampleConfig(samples_per_window=1, random_obstacles=False)
    ((seqs, _, wins),) = run_sample(
        [straight_window(0, critical=False, speed=1.2), straight_window(1, critical=False, speed=0.5)], config
    )
    assert seqs.column("window_id").to_pylist() == [0]
    assert seqs.column("kind").to_pylist() == ["open_space"]
    assert wins.column("reason").to_pylist() == ["not_accepted_by_filter"] * 2


def test_an_impossible_critical_point_drops_the_window_with_its_reason():
    w = straight_window(3)
    blocked = WindowInput(
        3, True, np.array([[1.0, 0.0]]), np.array([1.0]), w.plan_pos, w.plan_yaw, w.cmd, 0.5, w.plan_vel
    )
    ((seqs, obs, wins),) = run_sample([blocked], SampleConfig(samples_per_window=3, max_tries=20))
    assert seqs.num_rows == 0 and obs.num_rows == 0
    assert wins.column("reason").to_pylist() == ["critical_no_valid_trajectory"]


def test_sampling_is_independent_of_workers_and_task_size():
    windows = [straight_window(i) for i in range(4)]
    config = SampleConfig(samples_per_window=3)
    one = run_sample(windows, config, workers=1, per_task=4)
    two = run_sample(windows, config, workers=2, per_task=1)

    def concat(parts, i):
        table = pa.concat_tables([p[i] for p in parts])
        return table.drop_columns([c for c in ("candidate_id",) if c in table.column_names])

    for i in range(3):
        assert concat(one, i).equals(concat(two, i))


def run_coverage(windows, config, workers=1, per_task=2):
    """The stage's three passes over ``windows``: pools in tasks, the choice in window order, samples in tasks."""
    spans = [tuple(windows[a : a + per_task]) for a in range(0, len(windows), per_task)]
    pools = {}
    with LocalExecutor(workers) as executor:
        executor.run(
            pool_windows,
            [Task(i, ws, config) for i, ws in enumerate(spans)],
            lambda task, table: pools.__setitem__(task.index, table),
        )
    selection = choose_draws(pa.concat_tables([pools[i] for i in sorted(pools)]), config.samples_per_window)
    rows = selection.to_pylist()
    draws = {w: tuple(r["draw"] for r in rows if r["window_id"] == w) for w in {r["window_id"] for r in rows}}
    tasks = [
        Task(i, ws, config, draws=tuple(draws.get(w.window_id) for w in ws)) for i, ws in enumerate(spans)
    ]
    out = {}
    with LocalExecutor(workers) as executor:
        executor.run(sample_windows, tasks, lambda task, tables: out.__setitem__(task.index, tables))
    return selection, [out[i] for i in sorted(out)]


def crossing_window(window_id: int) -> WindowInput:
    """A straight window whose critical points lie close beside the path: many draws collide."""
    w = straight_window(window_id)
    return WindowInput(
        window_id,
        True,
        np.array([[2.0, 0.75], [3.0, -0.7]]),
        np.array([1.95, 3.0]),
        w.plan_pos,
        w.plan_yaw,
        w.cmd,
        w.mean_speed,
        w.plan_vel,
    )


COVERAGE = dict(samples_per_window=6, pool_factor=4, random_count_min=2, random_count_max=4, open_space=False)


def critical_bins(windows, seqs, obs):
    """(sequence, union of Table I bins) of each critical sequence, computed from the motion laws as the coverage stage would."""
    scenes = scenes_from(windows, seqs, obs)
    pos, vel, radius = scenes.obstacle_tracks
    out = []
    for i in range(seqs.num_rows):
        crit = scenes.kind[i] == 1
        comps = np.stack(
            obstacle_components(scenes.poses[i], pos[i, crit], vel[i, crit], radius[i, crit][:, None]),
            axis=-1,
        )
        binned = flat_bins(comps.reshape(-1, 4), PAPER_BINS)
        out.append(set(binned.flat[binned.kept].tolist()))
    return out


def test_coverage_guided_samples_obey_every_rule_of_g_and_keep_the_random_selections_windows():
    windows = [
        crossing_window(0),
        straight_window(1),
        WindowInput(
            2,
            True,
            np.array([[1.0, 0.0]]),
            np.array([1.0]),
            *[
                getattr(straight_window(2), f)
                for f in ("plan_pos", "plan_yaw", "cmd", "mean_speed", "plan_vel")
            ],
        ),
    ]
    config = SampleConfig(selection="coverage", **COVERAGE)
    selection, parts = run_coverage(windows, config, per_task=3)  # one task: candidate ids are rows
    seqs, obs, wins = (pa.concat_tables([p[i] for p in parts]) for i in range(3))
    random_wins = pa.concat_tables([p[2] for p in run_sample(windows, SampleConfig(**COVERAGE))])
    assert (
        wins.column("reason").to_pylist()
        == random_wins.column("reason").to_pylist()
        == [None, None, "critical_no_valid_trajectory"]
    )
    assert sorted(set(selection.column("window_id").to_pylist())) == [0, 1]
    assert selection.column("draw").to_numpy().max() >= 6  # some picks come from beyond the first S2 draws
    crit = obs.filter(pa.compute.equal(obs.column("kind"), 1))
    owner = crit.column("candidate_id").to_numpy()
    f = {name: crit.column(name).to_numpy() for name in MOTION_FIELDS}
    velocity = np.stack([f["vx"], f["vy"]], axis=-1)
    speed = np.linalg.norm(velocity, axis=-1)
    assert ((speed >= 1.0 - 1e-12) & (speed <= 2.0 + 1e-12)).all()
    pos, _ = obstacle_states(
        np.stack([f["x"], f["y"]], -1),
        f["t0"],
        velocity,
        np.zeros_like(velocity),
        np.zeros_like(velocity),
        np.arange(233),
    )
    plan = np.stack([w.plan_pos for w in windows])[seqs.column("window_id").to_numpy()[owner]]
    gap = np.linalg.norm(pos - plan, axis=-1)
    assert (gap > 0.5 + 0.15).all()  # clear of the plan at every step
    ahead = pos[..., 0] - plan[..., 0]
    assert ((ahead > np.cos(np.radians(135)) * gap).any(axis=-1)).all()  # in the 270 degree view at some step
    expected = {0: [[2.0, 0.75], [3.0, -0.7]], 1: [[2.0, 0.9], [3.5, -1.0]]}
    for row in seqs.to_pylist():
        mine = owner == row["candidate_id"]
        np.testing.assert_allclose(
            np.stack([f["x"][mine], f["y"][mine]], -1), expected[row["window_id"]]
        )  # through the points


def test_coverage_guided_choice_is_independent_of_workers_and_tasks_and_of_random_obstacles():
    windows = [crossing_window(i) if i % 2 else straight_window(i) for i in range(5)]
    config = SampleConfig(selection="coverage", **COVERAGE)
    one_sel, one = run_coverage(windows, config, workers=1, per_task=5)
    two_sel, two = run_coverage(windows, config, workers=2, per_task=2)
    assert one_sel.equals(two_sel)
    for i in range(
        3
    ):  # candidate ids are local to a task (the stage renumbers them), so compare without them
        a, b = (pa.concat_tables([p[i] for p in parts]) for parts in (one, two))
        assert a.drop_columns([c for c in ("candidate_id",) if c in a.column_names]).equals(
            b.drop_columns([c for c in ("candidate_id",) if c in b.column_names])
        )
    quiet, _ = run_coverage(
        windows, SampleConfig(selection="coverage", **{**COVERAGE, "random_obstacles": False})
    )
    assert quiet.equals(one_sel)  # random obstacles never enter the choice


def test_coverage_guided_samples_cover_at_least_the_bins_of_the_first_draws():
    windows = [crossing_window(i) if i % 2 else straight_window(i) for i in range(6)]
    guided_sel, guided = run_coverage(
        windows, SampleConfig(selection="coverage", **COVERAGE), per_task=6
    )  # one task: ids as rows
    plain = run_sample(windows, SampleConfig(**COVERAGE), per_task=6)
    covered = {}
    for name, parts in (("guided", guided), ("random", plain)):
        seqs, obs = (pa.concat_tables([p[i] for p in parts]) for i in range(2))
        covered[name] = set().union(*critical_bins(windows, seqs, obs))
    assert len(covered["guided"]) > len(covered["random"])
    assert guided_sel.column("sample_id").to_pylist() == list(range(6)) * 6  # sample id = pick order


def scenes_from(windows, seqs, obs, k=27) -> Scenes:
    wid = seqs.column("window_id").to_numpy()
    plan = np.stack([w.plan_pos for w in windows])[wid]
    yaw = np.stack([w.plan_yaw for w in windows])[wid]
    motion = np.full((seqs.num_rows, k, len(MOTION_FIELDS)), np.nan)
    kind = np.zeros((seqs.num_rows, k), np.int8)
    rows, slots = obs.column("candidate_id").to_numpy(), obs.column("slot").to_numpy()
    motion[rows, slots] = np.stack([obs.column(f).to_numpy() for f in MOTION_FIELDS], axis=-1)
    kind[rows, slots] = obs.column("kind").to_numpy()
    cmd = np.stack([w.cmd for w in windows])[wid][:, STEPS_AT].astype(np.float32)
    return Scenes(scan_poses(plan, yaw, STEPS_AT), goal_vectors(plan, yaw, STEPS_AT), cmd, motion, kind)


def test_rendered_scans_see_the_critical_obstacle_and_has_return_is_exact():
    windows = [straight_window(0)]
    ((seqs, obs, _),) = run_sample(
        windows, SampleConfig(samples_per_window=5, random_obstacles=False, open_space=False)
    )
    scenes = scenes_from(windows, seqs, obs)
    scans = scans_of(scenes)
    assert scans.shape == (5, 47, 720) and scans.dtype == np.uint16
    truth = (scans < 5000).any(axis=(1, 2))
    np.testing.assert_array_equal(has_return(scenes, block=2), truth)
    # an obstacle far behind the robot for the whole plan is never seen
    far = Scenes(scenes.poses[:1], scenes.goal[:1], scenes.cmd[:1], scenes.motion[:1].copy(), scenes.kind[:1])
    far.motion[0, :, :] = np.nan
    far.motion[0, 0] = [-30.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5]
    far.kind[0, 1:] = 0
    assert not has_return(far)[0]
    assert (scans_of(far) == 5000).all()


@pytest.mark.parametrize("steps", [STEPS_AT])
def test_scan_steps_are_the_formats(steps):
    assert len(steps) == 47 and steps[-1] == 230
