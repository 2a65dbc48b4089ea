"""The DynaBARN-like generator: the paper's Table III tiers, DynaBARN's arena, border-to-border
polynomial paths with tier speeds, nothing on the robot at t = 0, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.evaluate.dynabarn import PAPER_TIERS, DynabarnConfig, generate_worlds
from lfhcp_data.evaluate.worlds import worlds_json
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH, box_circle_gaps


@pytest.fixture(scope="module")
def worlds():
    return generate_worlds(DynabarnConfig(seed=5)).worlds


def test_tiers_follow_table_iii(worlds):
    assert len(worlds) == 60
    rows = [
        (0, 20, 5, 10, 0.5, 1.0),
        (20, 30, 5, 10, 1.0, 2.0),
        (30, 40, 10, 20, 0.5, 1.0),
        (40, 60, 10, 20, 1.0, 2.0),
    ]
    assert [t.name for t in PAPER_TIERS] == ["easy", "medium", "medium", "hard"]
    for (a, b, n_lo, n_hi, s_lo, s_hi), tier in zip(rows, PAPER_TIERS):
        counts = [len(w.obstacles) for w in worlds[a:b]]
        assert all(w.tier == tier.name for w in worlds[a:b])
        assert min(counts) >= n_lo and max(counts) <= n_hi and len(set(counts)) > 2
        for w in worlds[a:b]:
            for o in w.obstacles:
                k = np.array(o.keyframes)
                speed = np.hypot(*np.diff(k[:, 1:], axis=0).T) / np.diff(k[:, 0])
                # keyframe times are rounded to 1 ms, so a short segment's speed is a little off
                assert speed.min() > s_lo * 0.97 and speed.max() < s_hi * 1.03
                assert o.loop_s == o.keyframes[-1][0] and o.radius == 0.5


def test_paths_run_border_to_border_inside_the_square(worlds):
    for w in worlds:
        for o in w.obstacles:
            k = np.array(o.keyframes)[:, 1:]
            assert np.abs(k).max() <= 10.0 + 1e-9
            for end in (k[0], k[-1]):
                assert np.isclose(np.abs(end), 10.0, atol=0.006).any()  # on the border (to 0.01 m rounding)


def test_nothing_is_on_the_robot_at_t0(worlds):
    for w in worlds:
        pose = np.array([[w.start.x, w.start.y, w.start.yaw]])
        centres = w.tracks().positions(0.0)[None]
        assert box_circle_gaps(pose, JACKAL_LENGTH / 2, JACKAL_WIDTH / 2, centres, w.radii()).min() >= 0.5


def test_the_arena_is_dynabarns(worlds):
    w = worlds[0]
    assert (w.start.x, w.start.y, w.goal.x, w.goal.y, w.timeout_s, w.goal_tolerance_m) == (
        11.0,
        0.0,
        -9.0,
        0.0,
        100.0,
        1.0,
    )
    assert w.wall_boxes().tolist() == [
        [-10.25, -10, -9.75, 10],
        [-10, 9.75, 10, 10.25],
        [-10, -10.25, 10, -9.75],
    ]


def test_the_seed_decides_everything():
    small = DynabarnConfig(seed=1, tiers=PAPER_TIERS[:1])
    assert worlds_json(generate_worlds(small)) == worlds_json(generate_worlds(small))
    assert worlds_json(generate_worlds(small)) != worlds_json(
        generate_worlds(small.model_copy(update={"seed": 2}))
    )
