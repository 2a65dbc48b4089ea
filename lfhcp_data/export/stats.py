"""Per-episode statistics and their aggregate, with LeRobot's keys, shapes and merge rule.

LeRobot (huggingface/lerobot ``src/lerobot/datasets/compute_stats.py``: ``compute_episode_stats``,
``RunningQuantileStats.update`` line 62, ``aggregate_feature_stats`` line 581) gives every numeric
feature of an episode ``min``, ``max``, ``mean``, ``std`` (population), ``count`` (frames) and the
quantiles ``q01 q10 q50 q90 q99``, each reduced over every axis but the last (a (720,) feature gets
(720,) statistics, a (K, 2) one (2,), a scalar (1,)). ``meta/stats.json`` merges them over episodes:
the min of the minima, the max of the maxima, the frame-weighted mean, the pooled standard deviation
and frame-weighted means of the quantiles. The quantiles here are exact (numpy's linear
interpolation), where LeRobot estimates them from 5000-bin histograms.
"""

from __future__ import annotations

from typing import Any

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = ("q01", "q10", "q50", "q90", "q99")
STAT_KEYS = ("min", "max", "mean", "std", "count", *QUANTILE_KEYS)


def episode_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """One feature's statistics in E episodes: values (E, T, *shape) -> key -> (E, D).

    D is the last axis of ``shape`` (1 for a scalar feature); ``min`` and ``max`` keep the values'
    dtype, ``count`` is int64 T, the rest float64.
    """
    episodes, frames = values.shape[:2]
    per = values.reshape(episodes, -1, values.shape[-1] if values.ndim > 2 else 1)
    x = per.astype(np.float64)
    stats = {
        "min": per.min(axis=1),
        "max": per.max(axis=1),
        "mean": x.mean(axis=1),
        "std": x.std(axis=1),
        "count": np.full((episodes, 1), frames, dtype=np.int64),
    }
    stats.update(zip(QUANTILE_KEYS, np.quantile(x, QUANTILES, axis=1)))
    return stats


class StatsAggregate:
    """``meta/stats.json``'s statistics of one feature, merged batch by batch of episodes."""

    def __init__(self) -> None:
        self.count = 0
        self.low: np.ndarray | None = None
        self.high: np.ndarray | None = None
        self.mean: np.ndarray | None = None
        self.m2: np.ndarray | None = None  # sum over frames of squared deviations from the mean
        self.quantile_sums: dict[str, np.ndarray] = {}

    def update(self, stats: dict[str, np.ndarray]) -> None:
        """Merge the statistics of E episodes (key -> (E, D), as ``episode_stats`` gives)."""
        counts = stats["count"][:, :1].astype(np.float64)  # (E, 1)
        n = float(counts.sum())
        if n == 0:
            return
        mean = (counts * stats["mean"]).sum(axis=0) / n
        m2 = (counts * (stats["std"] ** 2 + (stats["mean"] - mean) ** 2)).sum(axis=0)
        low, high = stats["min"].min(axis=0), stats["max"].max(axis=0)
        if self.mean is None or self.m2 is None or self.low is None or self.high is None:  # the first batch
            self.low, self.high, self.mean, self.m2 = low, high, mean, m2
        else:
            total = self.count + n
            delta = mean - self.mean
            self.m2 = self.m2 + m2 + delta**2 * (self.count * n / total)
            self.mean = self.mean + delta * (n / total)
            self.low, self.high = np.minimum(self.low, low), np.maximum(self.high, high)
        for key in QUANTILE_KEYS:
            self.quantile_sums[key] = self.quantile_sums.get(key, 0.0) + (counts * stats[key]).sum(axis=0)
        self.count += int(n)

    def to_json(self) -> dict[str, Any]:
        """The feature's entry of ``meta/stats.json`` (lists, count as ``[frames]``)."""
        if self.mean is None or self.m2 is None or self.low is None or self.high is None:
            raise ValueError("no episodes were aggregated")
        out: dict[str, Any] = {
            "min": self.low.tolist(),
            "max": self.high.tolist(),
            "mean": self.mean.tolist(),
            "std": np.sqrt(self.m2 / self.count).tolist(),
            "count": [self.count],
        }
        out.update({key: (self.quantile_sums[key] / self.count).tolist() for key in QUANTILE_KEYS})
        return out
