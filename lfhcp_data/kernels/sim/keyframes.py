"""Obstacles moving through keyframes [t, x, y], linearly in time, on a loop.

A track's keyframes start at t = 0 and are strictly increasing in time; the track repeats every
``loop`` s (``loop`` >= the last keyframe time). Between keyframes the position is interpolated
linearly in time, so every segment is run at exactly the speed its timing implies (Gazebo's
PoseAnimation, which DynaBARN uses, draws a spline through the keyframes instead, which overshoots
and ignores the segment timing). When ``loop`` is later than the last keyframe, the obstacle moves
back to the first keyframe over the remaining time; when it equals the last keyframe time, the
obstacle jumps back to the first keyframe, as a looping PoseAnimation does (DynaBARN's obstacles
run border to border and restart). A single keyframe is a static obstacle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tracks:
    """N looping keyframe tracks, concatenated without padding (memory follows the keyframes, not
    N times the longest track).

    times (F,) s and points (F, 2) m: track after track, its keyframes, then (for a moving track
    whose last keyframe is before ``loop``) the closing keyframe at ``loop`` where it is back at its
    start; start (N + 1,) int: track k's rows are ``start[k]`` .. ``start[k + 1] - 1``; loop (N,) s.
    """

    times: np.ndarray
    points: np.ndarray
    start: np.ndarray
    loop: np.ndarray

    def __len__(self) -> int:
        return len(self.loop)

    def positions(self, t: np.ndarray | float) -> np.ndarray:
        """Positions (N, 2) m at time t, a scalar or one time (N,) s per track."""
        phase = np.mod(np.broadcast_to(np.asarray(t, dtype=np.float64), self.loop.shape), self.loop)
        # Bisection in every track at once for its last keyframe at or before the phase: the first
        # keyframe is at t = 0 <= phase, so the answer is in [lo, hi) throughout.
        lo, hi = self.start[:-1], self.start[1:]
        while (unsettled := hi - lo > 1).any():
            mid = (lo + hi) // 2  # inside [lo, hi) for every track
            later = self.times[mid] > phase
            lo, hi = np.where(unsettled & ~later, mid, lo), np.where(unsettled & later, mid, hi)
        i, j = lo, np.minimum(lo + 1, self.start[1:] - 1)
        t0, t1 = self.times[i], self.times[j]
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(t1 > t0, (phase - t0) / (t1 - t0), 0.0)
        p0, p1 = self.points[i], self.points[j]
        return p0 + frac[:, None] * (p1 - p0)


def make_tracks(keyframes: Sequence[np.ndarray], loops: Sequence[float]) -> Tracks:
    """Tracks from one keyframe array (M_i, 3) [t, x, y] per obstacle and its loop duration (s).

    The keyframes must already be valid (first at t = 0, strictly increasing, last <= loop); the
    worlds format checks that where the data comes in.
    """
    loop_s = np.asarray(loops, dtype=np.float64).reshape(-1)
    closed = []
    for given, loop in zip(keyframes, loop_s):
        frames = np.asarray(given, dtype=np.float64).reshape(-1, 3)
        if len(frames) > 1 and frames[-1, 0] < loop:
            frames = np.vstack([frames, [loop, frames[0, 1], frames[0, 2]]])
        closed.append(frames)
    rows = np.concatenate(closed) if closed else np.zeros((0, 3))
    start = np.concatenate([[0], np.cumsum([len(f) for f in closed], dtype=np.int64)]).astype(np.int64)
    return Tracks(rows[:, 0].copy(), rows[:, 1:].copy(), start, loop_s)
