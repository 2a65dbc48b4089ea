"""Keyframe tracks: linear in time between keyframes, looping by a jump or by a return leg."""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.sim.keyframes import make_tracks


def test_linear_in_time_between_keyframes_with_uneven_timing():
    # 2 m in the first 1 s, then 1 m in the next 3 s: no spline, so the speed follows the timing.
    tracks = make_tracks([np.array([[0, 0, 0], [1, 2, 0], [4, 2, 1]])], [4.0])
    np.testing.assert_allclose(tracks.positions(0.5), [[1.0, 0.0]])
    np.testing.assert_allclose(tracks.positions(1.0), [[2.0, 0.0]])
    np.testing.assert_allclose(tracks.positions(2.5), [[2.0, 0.5]])


def test_loop_equal_to_the_last_keyframe_jumps_back_to_the_start():
    tracks = make_tracks([np.array([[0, -10, 0], [10, 10, 0]])], [10.0])
    np.testing.assert_allclose(tracks.positions(9.9), [[9.8, 0.0]], atol=1e-12)
    np.testing.assert_allclose(tracks.positions(10.0), [[-10.0, 0.0]])  # a new loop starts
    np.testing.assert_allclose(tracks.positions(25.0), [[0.0, 0.0]], atol=1e-12)


def test_a_longer_loop_returns_linearly_to_the_first_keyframe():
    tracks = make_tracks([np.array([[0, 0, 0], [2, 4, 0]])], [6.0])
    np.testing.assert_allclose(tracks.positions(4.0), [[2.0, 0.0]])  # half of the 4 s way back
    np.testing.assert_allclose(tracks.positions(6.0), [[0.0, 0.0]])
    np.testing.assert_allclose(tracks.positions(7.0), [[2.0, 0.0]])


def test_static_obstacles_and_one_time_per_track():
    tracks = make_tracks(
        [
            np.array([[0, 3, 4]]),
            np.array([[0, 0, 0], [1, 1, 0]]),
            np.array([[0, 0, 0], [2, 0, 2], [3, 0, 0]]),
        ],
        [5.0, 1.0, 3.0],
    )
    assert len(tracks) == 3
    at = tracks.positions(np.array([2.7, 0.25, 1.0]))
    np.testing.assert_allclose(at, [[3, 4], [0.25, 0], [0, 1]], atol=1e-12)


def test_no_obstacles():
    tracks = make_tracks([], [])
    assert len(tracks) == 0 and tracks.positions(1.0).shape == (0, 2)


def test_tracks_take_memory_for_their_keyframes_only_and_agree_with_each_track_alone():
    """1,000 static tracks and one of 10,000 keyframes: 11,001 rows, not 1,001 x 10,001 padded slots,
    and every track moves as it would alone."""
    rng = np.random.default_rng(0)
    long = np.column_stack([np.arange(10_000.0), rng.normal(size=(10_000, 2))])
    frames = [np.array([[0.0, i, -i]]) for i in range(1_000)] + [long]
    loops = [1.0] * 1_000 + [10_000.0]
    tracks = make_tracks(frames, loops)
    assert tracks.times.shape == (11_001,) and tracks.points.shape == (11_001, 2)  # + the closing keyframe
    times = rng.uniform(0, 20_000, len(frames))
    together = tracks.positions(times)
    for k in (0, 999, 1_000):
        alone = make_tracks([frames[k]], [loops[k]]).positions(times[k : k + 1])
        np.testing.assert_array_equal(together[k : k + 1], alone)
    i = int(times[-1] % 10_000)
    frac = times[-1] % 10_000 - i
    np.testing.assert_allclose(together[-1], long[i, 1:] + frac * (long[(i + 1) % 10_000, 1:] - long[i, 1:]))
