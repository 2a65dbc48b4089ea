"""The DynaBARN-like generator: the paper's Table III tiers under both bounds conventions, DynaBARN's
arena and path procedure (polynomial_fit.py), Gazebo-played obstacles, orders that grow with the
tier, nothing on the robot at t = 0, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.evaluate.dynabarn import (
    PAPER_TIERS,
    DynabarnConfig,
    Tier,
    generate_worlds,
    plugin_keyframes,
    polynomial_path,
    speed_grid,
)
from lfhcp_data.evaluate.world_stats import path_order
from lfhcp_data.evaluate.worlds import worlds_json
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH, box_circle_gaps

ROWS = [(0, 20), (20, 30), (30, 40), (40, 60)]


@pytest.fixture(scope="module")
def worlds():
    return generate_worlds(DynabarnConfig(seed=5)).worlds


def segment_speeds(obstacle) -> np.ndarray:
    """Speeds of the segments of at least 1 s, whose printed times (to 0.01 s) are within 1 %."""
    k = np.array(obstacle.keyframes)
    dt = np.diff(k[:, 0])
    return (np.hypot(*np.diff(k[:, 1:], axis=0).T) / dt)[dt >= 1.0]


def test_rows_follow_table_iii_with_the_public_codes_open_tops(worlds):
    assert len(worlds) == 60
    table = [(5, 10, 0.5, 1.0), (5, 10, 1.0, 2.0), (10, 20, 0.5, 1.0), (10, 20, 1.0, 2.0)]
    assert [t.name for t in PAPER_TIERS] == ["easy", "medium", "medium", "hard"]
    assert [(t.obstacles_min, t.obstacles_max, t.speed_min, t.speed_max) for t in PAPER_TIERS] == table
    for (a, b), tier in zip(ROWS, PAPER_TIERS):
        counts = [len(w.obstacles) for w in worlds[a:b]]
        assert all(w.tier == tier.name for w in worlds[a:b])
        # np.random.randint(min, max) leaves max out (create_plugin_polynomial.py:234)
        assert min(counts) >= tier.obstacles_min and max(counts) <= tier.obstacles_max - 1
        assert len(set(counts)) > 2
        # np.arange(min, max, 0.1) leaves max out (polynomial_fit.py:144); times are printed to 0.01 s
        speeds = np.concatenate([segment_speeds(o) for w in worlds[a:b] for o in w.obstacles])
        assert speeds.min() > tier.speed_min * 0.99 and speeds.max() < (tier.speed_max - 0.1) * 1.01
        for w in worlds[a:b]:
            for o in w.obstacles:
                assert o.loop_s == o.keyframes[-1][0] and o.radius == 0.5 and o.interpolation == "gazebo"
            assert len({id(o) for o in w.obstacles}) == len(w.obstacles)  # distinct library paths


def test_the_speed_grid_of_each_convention():
    tier = PAPER_TIERS[0]
    assert np.allclose(speed_grid(tier, DynabarnConfig()), [0.5, 0.6, 0.7, 0.8, 0.9])
    assert np.allclose(speed_grid(tier, DynabarnConfig(bounds="paper")), [0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    assert len(speed_grid(PAPER_TIERS[1], DynabarnConfig())) == 10  # 1.0 .. 1.9


def test_paper_bounds_reach_the_tops():
    one = Tier(
        name="t",
        worlds=40,
        obstacles_min=1,
        obstacles_max=2,
        speed_min=0.5,
        speed_max=0.7,
        order_min=1,
        order_max=1,
    )
    public = generate_worlds(DynabarnConfig(tiers=(one,), library_size=20)).worlds
    paper = generate_worlds(DynabarnConfig(tiers=(one,), library_size=20, bounds="paper")).worlds
    assert {len(w.obstacles) for w in public} == {1} and {len(w.obstacles) for w in paper} == {1, 2}
    top = max(segment_speeds(o).max(initial=0) for w in paper for o in w.obstacles)
    assert max(segment_speeds(o).max(initial=0) for w in public for o in w.obstacles) < 0.61
    assert top > 0.69
    with pytest.raises(ValueError, match="min must be below its max"):
        DynabarnConfig(tiers=(one.model_copy(update={"obstacles_max": 1}),))


def test_path_orders_grow_with_the_tier(worlds):
    def orders(a: int, b: int) -> np.ndarray:
        return np.array(
            [path_order(np.array(o.keyframes)[:, 1:], 0.05, 8) for w in worlds[a:b] for o in w.obstacles]
        )

    easy, medium_fast, medium_slow, hard = (orders(a, b) for a, b in ROWS)
    # orders 1-2, 2-4, 1-2, 2-5 (PAPER_TIERS); repeated x and random border ends measure higher
    assert np.median(easy) <= 2 and np.median(medium_slow) <= 2 and np.median(hard) >= 4
    assert (easy >= 3).mean() < 0.2 and (medium_slow >= 3).mean() < 0.2
    assert (medium_fast >= 3).mean() > 0.5 and (hard >= 3).mean() > 0.7


def test_a_path_follows_get_random_traj_points():
    rng = np.random.default_rng(3)
    for order in (1, 2, 3, 4, 5):
        for _ in range(30):
            p = polynomial_path(rng, order)
            assert np.abs(p).max() <= 10.0
            for end in (p[0], p[-1]):
                assert (np.abs(end) == 10.0).any()  # both ends on the square's border
            inner = p[1:-1]
            assert not (np.abs(inner) == 10.0).any()  # the other border points are dropped
            xs = inner[:, 0]
            assert (np.diff(xs) >= 0).all() or (np.diff(xs) <= 0).all()  # sorted by x, maybe reversed
    # order 1: a straight path, but for the 1 in 21 draws whose two integer points share x
    lines = [path_order(polynomial_path(rng, 1), 0.01, 4) for _ in range(100)]
    assert lines.count(1) >= 90


def test_keyframes_are_printed_to_a_hundredth_with_strictly_increasing_times():
    points = np.array([[10.0, 1.234], [9.0, 1.0], [8.999, 1.0], [-10.0, -2.0]])
    frames = plugin_keyframes(points, np.array([0.0, 1.006, 1.009, 20.0]))
    assert frames == [(0.0, 10.0, 1.23), (1.01, 9.0, 1.0), (20.0, -10.0, -2.0)]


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
    small = DynabarnConfig(seed=1, tiers=PAPER_TIERS[:1], library_size=30)
    assert worlds_json(generate_worlds(small)) == worlds_json(generate_worlds(small))
    assert worlds_json(generate_worlds(small)) != worlds_json(
        generate_worlds(small.model_copy(update={"seed": 2}))
    )
    linear = generate_worlds(small.model_copy(update={"interpolation": "linear"}))
    assert {o.interpolation for w in linear.worlds for o in w.obstacles} == {"linear"}
