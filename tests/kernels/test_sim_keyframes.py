"""Keyframe tracks: linear in time between keyframes, looping by a jump or by a return leg."""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.sim.keyframes import catmull_rom_tangents, make_tracks, peak_speeds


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


def hermite(p0, p1, m0, m1, u):
    """The cubic Hermite curve between p0 and p1 with tangents m0, m1 at u in [0, 1], written out."""
    return (
        (2 * u**3 - 3 * u**2 + 1) * p0
        + (u**3 - 2 * u**2 + u) * m0
        + (-2 * u**3 + 3 * u**2) * p1
        + (u**3 - u**2) * m1
    )


def test_gazebo_plays_a_catmull_rom_spline_in_the_keyframe_index_with_hand_computed_values():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [3.0, 1.0]])
    times = np.array([0.0, 1.0, 1.2, 5.0])  # a short middle segment: the spline ignores the timing
    tracks = make_tracks([np.column_stack([times, points])], [5.0], [True])
    # Catmull-Rom, tension 0: (P1 - P0) / 2 at the start, (P[i+1] - P[i-1]) / 2 inside, (Pn - Pn-1) / 2 at the end
    m = np.array([[0.5, 0.0], [0.5, 0.5], [1.0, 0.5], [1.0, 0.0]])
    for t, i in [(0.25, 0), (0.5, 0), (1.1, 1), (3.0, 2), (4.9, 2)]:
        u = (t - times[i]) / (times[i + 1] - times[i])
        np.testing.assert_allclose(
            tracks.positions(t), [hermite(points[i], points[i + 1], m[i], m[i + 1], u)], atol=1e-12
        )
    np.testing.assert_allclose(tracks.positions(1.0), [[1.0, 0.0]])  # through every keyframe
    np.testing.assert_allclose(tracks.positions(1.2), [[1.0, 1.0]], atol=1e-12)
    # the 1 m middle segment takes 0.2 s: at its middle the spline runs ~6 m/s where the timing says 5
    assert peak_speeds(tracks)[0] > 6.0


def test_gazebo_holds_the_last_keyframe_then_jumps_back_at_the_loop():
    tracks = make_tracks([np.array([[0, 0, 0], [2, 4, 0]])], [6.0], [True])
    np.testing.assert_allclose(
        tracks.positions(3.0), [[4.0, 0.0]]
    )  # no segment after the last keyframe: it holds
    np.testing.assert_allclose(tracks.positions(6.0), [[4.0, 0.0]])  # Gazebo's time stays in (0, length]
    np.testing.assert_allclose(tracks.positions(6.0 + 1e-9), [[0.0, 0.0]], atol=1e-6)  # then the jump
    np.testing.assert_allclose(tracks.positions(7.0), tracks.positions(1.0))
    # two keyframes: the straight path, but eased (Catmull-Rom ends: speed 0.5 x, 1.25 x the segment's at its middle)
    np.testing.assert_allclose(tracks.positions(1.0), [[2.0, 0.0]])
    np.testing.assert_allclose(peak_speeds(tracks), [1.25 * 2.0], rtol=1e-3)


def test_a_closed_gazebo_spline_shares_its_end_tangent():
    square = np.array([[0, 0, 0], [1, 1, 0], [2, 1, 1], [3, 0, 1], [4, 0, 0]], dtype=float)
    tangents = catmull_rom_tangents(square[:, 1:])
    np.testing.assert_allclose(tangents[0], (square[1, 1:] - square[3, 1:]) / 2)
    np.testing.assert_allclose(tangents[-1], tangents[0])
    open_path = catmull_rom_tangents(square[:-1, 1:])
    np.testing.assert_allclose(open_path[0], (square[1, 1:] - square[0, 1:]) / 2)


def test_linear_tracks_are_unchanged_beside_gazebo_ones():
    frames = [np.array([[0, 0, 0], [1, 2, 0], [4, 2, 1]]), np.array([[0, 0, 0], [1, 1, 0], [2, 1, 1]])]
    mixed = make_tracks(frames, [4.0, 2.0], [False, True])
    alone = make_tracks(frames[:1], [4.0])
    for t in (0.3, 1.7, 3.9, 5.2):
        np.testing.assert_array_equal(mixed.positions(t)[0], alone.positions(t)[0])
    np.testing.assert_allclose(peak_speeds(alone), [2.0])  # the fastest segment: 2 m in 1 s
