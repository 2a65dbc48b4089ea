"""worlds stats' numbers on hand-computed cases: path order, played speed, corridor, per-tier rows."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.evaluate.world_stats import (
    StatsSettings,
    path_order,
    played_path,
    tier_table,
    world_arrays,
)
from lfhcp_data.evaluate.worlds import Obstacle
from lfhcp_data.kernels.sim.keyframes import make_tracks
from tests.evaluate.helpers import world


def moving(frames, interpolation="linear", loop=None) -> Obstacle:
    return Obstacle(radius=0.5, loop_s=loop or frames[-1][0], interpolation=interpolation, keyframes=frames)


def test_path_order_of_a_line_a_parabola_a_cubic_and_a_zigzag():
    x = np.linspace(-10, 10, 9)
    assert path_order(np.column_stack([x, 0.3 * x - 2]), 0.05, 8) == 1
    assert path_order(np.column_stack([np.full(5, 3.0), np.arange(5.0)]), 0.05, 8) == 1  # vertical: x(y)
    assert path_order(np.column_stack([x, 0.1 * x**2]), 0.05, 8) == 2
    assert path_order(np.column_stack([x, 0.01 * x**3 - x]), 0.05, 8) == 3
    assert path_order(np.round(np.column_stack([x, 0.01 * x**3 - x]), 2), 0.05, 8) == 3  # printed to 0.01
    zigzag = np.array([[0, 0], [1, 1], [1, -1], [2, 0], [2, 2], [0, 2]], dtype=float)
    assert path_order(zigzag, 0.05, 4) == 5  # a function of neither x nor y
    assert path_order(np.array([[1.0, 2.0], [1.0, 2.0]]), 0.05, 8) == 0


def test_played_path_is_the_simulators_curve_and_its_speed():
    frames = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [3.0, 5.0, 0.0], [4.0, 5.0, 3.0]])
    for gazebo in (False, True):
        tracks = make_tracks([frames], [5.0], [gazebo])
        points, speeds = played_path(tracks, 0, 0.1)
        phases = (np.arange(50) + 0.5) * 0.1
        expected = np.array([tracks.positions(t)[0] for t in phases])
        assert points.shape == (50, 2) and np.allclose(points, expected)
        h = 1e-5  # no phase is within h of a keyframe time or of the loop's end
        ahead = np.array([tracks.positions(t + h)[0] for t in phases])
        behind = np.array([tracks.positions(t - h)[0] for t in phases])
        assert np.allclose(speeds, np.hypot(*(ahead - behind).T) / (2 * h), rtol=1e-4)
    linear = played_path(make_tracks([frames], [4.0], [False]), 0, 0.5)[1]
    assert np.allclose(linear, [1, 1, 2, 2, 2, 2, 3, 3])  # 1 m in 1 s, 4 m in 2 s, 3 m in 1 s
    held = played_path(make_tracks([frames], [6.0], [True]), 0, 0.5)[1]
    assert (held[8:] == 0).all() and (held[:8] > 0).all()  # Gazebo holds the last keyframe till 6 s


def test_speed_percentiles_and_the_corridor_on_a_hand_built_tier():
    # 1 m/s for 1 s, then 3 m/s for 1 s: p50 between the halves, p95 = 3
    two_speeds = moving([(0.0, 0.0, 4.0), (1.0, 1.0, 4.0), (2.0, 4.0, 4.0)])
    crossing = moving([(0.0, 0.0, -5.0), (10.0, 0.0, 5.0)])  # crosses y = 0 at x = 0, at 1 m/s
    beside = moving([(0.0, 0.0, 1.0), (10.0, -5.0, 1.0)])  # 1.0 from the line, disc reaches 0.5: out
    grazing = moving([(0.0, 2.0, 0.7), (10.0, -2.0, 0.7)])  # 0.7 < 0.5 + 0.215: in throughout
    behind = moving([(0.0, 13.0, -5.0), (10.0, 13.0, 5.0)])  # 2 m beyond the start (11, 0): out
    a = world("a", obstacles=[two_speeds, crossing], start=(11.0, 0.0, np.pi), goal=(-9.0, 0.0))
    b = world("b", obstacles=[beside, grazing, behind], start=(11.0, 0.0, np.pi), goal=(-9.0, 0.0))
    (row,) = tier_table([world_arrays(a), world_arrays(b)], StatsSettings(dt_s=0.01))
    assert (row.worlds, row.obstacles_min, row.obstacles_max, row.obstacles_mean) == (2, 2, 3, 2.5)
    assert row.interpolation == "linear"
    # segments: 1, 3, 1, 0.5 (beside: 5 m in 10 s), 0.4, 1
    assert row.segment_speed_p50 == pytest.approx(1.0) and row.segment_speed_p95 == pytest.approx(2.5)
    assert row.spline_speed_max == pytest.approx(3.0)
    assert row.corridor_entering == pytest.approx((1 + 1) / 2)
    # crossing: |y| < 0.715 for 1.43 s of its 10 s loop (a linear track returns over no time: loop = last)
    assert row.corridor_occupancy == pytest.approx((0.143 + 1.0) / 2, abs=0.002)
    assert row.order_p50 == 1.0 and row.order_mean == 1.0 and row.order_3_plus == 0.0
    wide = tier_table([world_arrays(b)], StatsSettings(corridor_half_width_m=0.6))[0]
    assert wide.corridor_entering == 2.0  # beside is 1.0 from the line, within 0.6 + 0.5


def test_tiers_come_in_order_then_all():
    easy = world("e", obstacles=[moving([(0.0, 0.0, 4.0), (1.0, 1.0, 4.0)], "gazebo")], tier="easy")
    hard = world("h", obstacles=[moving([(0.0, 0.0, 4.0), (1.0, 1.0, 4.0)])], tier="hard")
    rows = tier_table([world_arrays(w) for w in (easy, hard, easy)])
    assert [(r.tier, r.worlds, r.interpolation) for r in rows] == [
        ("easy", 2, "gazebo"),
        ("hard", 1, "linear"),
        ("all", 3, "mixed"),
    ]
