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
    """N looping keyframe tracks as padded arrays.

    times (N, M) s: the keyframe times, then the closing keyframe at ``loop`` where the track
    returns to its start, then ``inf`` padding; points (N, M, 2) m: the keyframe positions,
    padding repeats the last one; loop (N,) s.
    """

    times: np.ndarray
    points: np.ndarray
    loop: np.ndarray

    def __len__(self) -> int:
        return len(self.loop)

    def positions(self, t: np.ndarray | float) -> np.ndarray:
        """Positions (N, 2) m at time t, a scalar or one time (N,) s per track."""
        phase = np.mod(np.broadcast_to(np.asarray(t, dtype=np.float64), self.loop.shape), self.loop)
        rows = np.arange(len(self.loop))
        i = (self.times <= phase[:, None]).sum(axis=1) - 1
        j = np.minimum(i + 1, self.times.shape[1] - 1)
        t0, t1 = self.times[rows, i], self.times[rows, j]
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(np.isfinite(t1) & (t1 > t0), (phase - t0) / (t1 - t0), 0.0)
        p0, p1 = self.points[rows, i], self.points[rows, j]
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
    width = max((len(f) for f in closed), default=1)
    times = np.full((len(closed), width), np.inf)
    points = np.zeros((len(closed), width, 2))
    for k, frames in enumerate(closed):
        times[k, : len(frames)] = frames[:, 0]
        points[k, : len(frames)] = frames[:, 1:]
        points[k, len(frames) :] = frames[-1, 1:]
    return Tracks(times, points, loop_s)
