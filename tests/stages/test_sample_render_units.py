"""The sample and render stages' task functions on hand-built windows (no training involved)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.kernels.scene import goal_vectors, scan_poses
from lfhcp_data.kernels.trajectories import odometry_times
from lfhcp_data.executors import LocalExecutor
from lfhcp_data.stages.render import STEPS_AT, Scenes, has_return, scans_of
from lfhcp_data.stages.sample import MOTION_FIELDS, Task, WindowInput, sample_windows


def straight_window(window_id: int, critical: bool = True, speed: float = 1.0) -> WindowInput:
    t = odometry_times()
    plan = np.stack([speed * t, np.zeros_like(t)], axis=1)
    cmd = np.stack([np.full_like(t, speed), np.zeros_like(t)], axis=1)
    xy = np.array([[2.0, 0.9], [3.5, -1.0]]) if critical else np.zeros((0, 2))
    tc = np.array([1.95, 3.3]) if critical else np.zeros(0)
    return WindowInput(window_id, critical, xy, tc, plan, np.zeros(233), cmd, speed)


def run_sample(windows, config, workers=1, per_task=2):
    tasks = [Task(i, tuple(windows[a : a + per_task]), config) for i, a in enumerate(range(0, len(windows), per_task))]
    out = {}
    with LocalExecutor(workers) as executor:
        executor.run(sample_windows, tasks, lambda task, tables: out.__setitem__(task.index, tables))
    return [out[i] for i in sorted(out)]


def test_sample_makes_s2_sequences_with_critical_obstacles_through_their_points():
    config = SampleConfig(samples_per_window=4, random_count_min=2, random_count_max=3)
    (seqs, obs, wins), = run_sample([straight_window(7)], config)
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


def test_fast_aligned_window_gives_open_space_and_slow_one_does_not():
    config = SampleConfig(samples_per_window=1, random_obstacles=False)
    (seqs, _, wins), = run_sample([straight_window(0, critical=False, speed=1.2), straight_window(1, critical=False, speed=0.5)], config)
    assert seqs.column("window_id").to_pylist() == [0]
    assert seqs.column("kind").to_pylist() == ["open_space"]
    assert wins.column("reason").to_pylist() == ["not_accepted_by_filter"] * 2


def test_an_impossible_critical_point_drops_the_window_with_its_reason():
    w = straight_window(3)
    blocked = WindowInput(3, True, np.array([[1.0, 0.0]]), np.array([1.0]), w.plan_pos, w.plan_yaw, w.cmd, 0.5)
    (seqs, obs, wins), = run_sample([blocked], SampleConfig(samples_per_window=3, max_tries=20))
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
    (seqs, obs, _), = run_sample(windows, SampleConfig(samples_per_window=5, random_obstacles=False, open_space=False))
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
