"""Obstacles moving through keyframes [t, x, y] on a loop, linearly in time or as Gazebo plays them.

A track's keyframes start at t = 0 and are strictly increasing in time; the track repeats every
``loop`` s (``loop`` >= the last keyframe time). A single keyframe is a static obstacle.

``linear``: between keyframes the position is interpolated linearly in time, so every segment is
run at exactly the speed its timing implies. When ``loop`` is later than the last keyframe, the
obstacle moves back to the first keyframe over the remaining time; when it equals the last
keyframe time, it jumps back to the first keyframe.

``gazebo``: what a looping Gazebo 9 ``PoseAnimation`` does, which DynaBARN's obstacles are
(``gazebo/common/Animation.cc`` ``GetKeyFramesAtTime`` and ``PoseAnimation::GetInterpolatedKeyFrame``,
ignition-math ``Spline::RecalcTangents`` and ``Spline::Interpolate``):

- the animation time is the time less whole lengths while it exceeds the length (``while (time >
  length) time -= length``), so it lies in (0, loop] and the obstacle jumps back to its first
  keyframe just after each loop ends;
- between keyframes i and i + 1 the position is a cubic Hermite curve in the keyframe *index*
  parameter u = (t - t_i) / (t_i+1 - t_i): P_i h00(u) + T_i h10(u) + P_i+1 h01(u) + T_i+1 h11(u);
- the tangents are Catmull-Rom with tension 0: T_i = (P_i+1 - P_i-1) / 2, at the ends T_0 =
  (P_1 - P_0) / 2 and T_n = (P_n - P_n-1) / 2; when the first and last keyframes coincide the
  spline is closed, T_0 = T_n = (P_1 - P_n-1) / 2;
- after the last keyframe (when ``loop`` is later) the spline cannot blend to anything, so the
  obstacle holds its last keyframe until the loop ends.

The spline ignores the segments' durations, so a short segment between long ones overshoots and
runs far faster than its timing implies (:func:`peak_speeds` measures it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Points per segment at which :func:`peak_speeds` samples a Gazebo segment's speed.
SPEED_SAMPLES = 65


@dataclass(frozen=True)
class Tracks:
    """N looping keyframe tracks, concatenated without padding (memory follows the keyframes, not
    N times the longest track).

    times (F,) s and points (F, 2) m: track after track, its keyframes, then (for a moving linear
    track whose last keyframe is before ``loop``) the closing keyframe at ``loop`` where it is back
    at its start; tangents (F, 2) m: each keyframe's Catmull-Rom tangent (zero on linear tracks);
    start (N + 1,) int: track k's rows are ``start[k]`` .. ``start[k + 1] - 1``; loop (N,) s;
    gazebo (N,) bool: the track is played as a Gazebo animation.
    """

    times: np.ndarray
    points: np.ndarray
    tangents: np.ndarray
    start: np.ndarray
    loop: np.ndarray
    gazebo: np.ndarray

    def __len__(self) -> int:
        return len(self.loop)

    def positions(self, t: np.ndarray | float) -> np.ndarray:
        """Positions (N, 2) m at time t, a scalar or one time (N,) s per track."""
        when = np.broadcast_to(np.asarray(t, dtype=np.float64), self.loop.shape)
        phase = np.where(self.gazebo, _gazebo_phase(when, self.loop), np.mod(when, self.loop))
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
            u = np.where(t1 > t0, (phase - t0) / (t1 - t0), 0.0)[:, None]
        p0, p1 = self.points[i], self.points[j]
        linear = p0 + u * (p1 - p0)
        hermite = (
            (2 * u**3 - 3 * u**2 + 1) * p0
            + (u**3 - 2 * u**2 + u) * self.tangents[i]
            + (-2 * u**3 + 3 * u**2) * p1
            + (u**3 - u**2) * self.tangents[j]
        )
        return np.where(self.gazebo[:, None], hermite, linear)


def _gazebo_phase(t: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Gazebo's animation time: t less whole loops while it exceeds one, so in (0, loop] for t > 0."""
    return t - loop * np.maximum(np.ceil(t / loop) - 1, 0)


def catmull_rom_tangents(points: np.ndarray) -> np.ndarray:
    """Tangents (M, 2) of keyframe points (M, 2) as ignition-math's spline computes them at tension 0."""
    if len(points) < 2:
        return np.zeros_like(points)
    tangents = np.empty_like(points)
    tangents[1:-1] = (points[2:] - points[:-2]) / 2
    if np.array_equal(points[0], points[-1]):  # a closed spline: the ends share one tangent
        tangents[0] = tangents[-1] = (points[1] - points[-2]) / 2
    else:
        tangents[0] = (points[1] - points[0]) / 2
        tangents[-1] = (points[-1] - points[-2]) / 2
    return tangents


def make_tracks(
    keyframes: Sequence[np.ndarray], loops: Sequence[float], gazebo: Sequence[bool] | None = None
) -> Tracks:
    """Tracks from one keyframe array (M_i, 3) [t, x, y] per obstacle, its loop duration (s) and
    whether Gazebo plays it (default: none does).

    The keyframes must already be valid (first at t = 0, strictly increasing, last <= loop); the
    worlds format checks that where the data comes in.
    """
    loop_s = np.asarray(loops, dtype=np.float64).reshape(-1)
    played = (
        np.zeros(len(loop_s), dtype=bool) if gazebo is None else np.asarray(gazebo, dtype=bool).reshape(-1)
    )
    closed, tangents = [], []
    for given, loop, spline in zip(keyframes, loop_s, played):
        frames = np.asarray(given, dtype=np.float64).reshape(-1, 3)
        if spline:
            tangents.append(catmull_rom_tangents(frames[:, 1:]))
        else:
            if len(frames) > 1 and frames[-1, 0] < loop:
                frames = np.vstack([frames, [loop, frames[0, 1], frames[0, 2]]])
            tangents.append(np.zeros((len(frames), 2)))
        closed.append(frames)
    rows = np.concatenate(closed) if closed else np.zeros((0, 3))
    start = np.concatenate([[0], np.cumsum([len(f) for f in closed], dtype=np.int64)]).astype(np.int64)
    slopes = np.concatenate(tangents) if tangents else np.zeros((0, 2))
    return Tracks(rows[:, 0].copy(), rows[:, 1:].copy(), slopes, start, loop_s, played)


def peak_speeds(tracks: Tracks) -> np.ndarray:
    """The fastest each track moves (N,) m/s over its loop, jumps back to the start left out: a
    linear track's fastest segment, a Gazebo track's fastest point of its Hermite segments (sampled
    at SPEED_SAMPLES points a segment, ends included)."""
    u = np.linspace(0.0, 1.0, SPEED_SAMPLES)[:, None, None]
    peaks = np.zeros(len(tracks))
    for k in range(len(tracks)):
        a, b = tracks.start[k], tracks.start[k + 1]
        if b - a < 2:
            continue
        p, m, t = tracks.points[a:b], tracks.tangents[a:b], tracks.times[a:b]
        span = np.diff(t)
        if tracks.gazebo[k]:  # d/du of the Hermite curve of every segment at every sample, over its duration
            du = (
                (6 * u**2 - 6 * u) * p[:-1]
                + (3 * u**2 - 4 * u + 1) * m[:-1]
                + (-6 * u**2 + 6 * u) * p[1:]
                + (3 * u**2 - 2 * u) * m[1:]
            )
            peaks[k] = float((np.hypot(du[..., 0], du[..., 1]) / span).max())
        else:
            step = np.diff(p, axis=0)
            peaks[k] = float((np.hypot(step[:, 0], step[:, 1]) / span).max())
    return peaks
