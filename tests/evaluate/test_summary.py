"""The 95 % intervals of summary.json against hand-computed values."""

from __future__ import annotations

import math

import pytest

from lfhcp_data.evaluate.summary import group_summary, t_mean, wilson


def test_wilson_interval_hand_cases():
    # 3 of 10: centre (0.3 + z^2/20) / (1 + z^2/10), half-width z / (1 + z^2/10) sqrt(0.021 + z^2/400).
    z = 1.959963984540054
    centre = (0.3 + z * z / 20) / (1 + z * z / 10)
    half = z / (1 + z * z / 10) * math.sqrt(0.3 * 0.7 / 10 + z * z / 400)
    rate = wilson(3, 10)
    assert (rate.rate, rate.low, rate.high) == (
        0.3,
        pytest.approx(centre - half),
        pytest.approx(centre + half),
    )
    assert rate.low == pytest.approx(0.1078, abs=1e-4) and rate.high == pytest.approx(0.6032, abs=1e-4)
    none, every = wilson(0, 10), wilson(10, 10)
    assert (none.low, every.high) == (0.0, 1.0) and none.high == pytest.approx(z * z / (10 + z * z))
    assert wilson(0, 0).high == 1.0


def test_student_t_interval_and_its_clipping():
    m = t_mean([1.0, 2.0, 3.0, 4.0])
    half = 3.182446305284263 * math.sqrt(5 / 3) / 2  # t(0.975, 3) s / sqrt(n)
    assert (m.n, m.mean, m.low, m.high) == (4, 2.5, pytest.approx(2.5 - half), pytest.approx(2.5 + half))
    clipped = t_mean([0.0, 0.5], low=0.0, high=0.5)
    assert (clipped.low, clipped.high) == (0.0, 0.5)
    assert t_mean([]).mean is None and t_mean([2.0]).low is None


def test_group_rows_count_outcomes_and_time_only_successes():
    g = group_summary(
        "easy",
        ["success", "collision", "success", "timeout"],
        [10.0, 3.0, 30.0, 100.0],
        [0.5, 0.0, 1 / 3, 0.0],
    )
    assert (g.episodes, g.success.count, g.collision.count, g.timeout.count) == (4, 2, 1, 1)
    assert g.time_s.mean == 20.0 and g.time_s.n == 2
    assert g.score.mean == pytest.approx((0.5 + 1 / 3) / 4)
