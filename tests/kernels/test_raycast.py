"""The LiDAR kernel against analytic cases and against the per-beam loop peer (docs/method.md section 7)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lfhcp_data.kernels.raycast import beam_angles, quantise_mm, render_scans, render_scans_mm
from lfhcp_data.testing.peers.loop_renderer import render_scans_loop

ODD = 721  # with an odd beam count over 270 degrees, the middle beam (360) is exactly 0 rad


def one(centres, radii, pose=(0.0, 0.0, 0.0), **kw) -> np.ndarray:
    """Render a single scan of obstacles centres (K, 2), radii (K,): ranges (n_beams,) float64."""
    scans = render_scans(np.array([pose]), np.array([centres], float), np.array(radii, float), **kw)
    return scans[0].astype(float)


def random_scenes(seed: int, n_scans: int, n_obstacles: int = 27):
    """Poses (S, 3), centres (S, K, 2) 0.7 to 6 m from each sensor, about 5 % NaN slots, radii (K,)."""
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-4, 4, (n_scans, 2)), rng.uniform(-np.pi, np.pi, n_scans)])
    dist = rng.uniform(0.7, 6.0, (n_scans, n_obstacles))
    bearing = rng.uniform(-np.pi, np.pi, (n_scans, n_obstacles))
    centres = poses[:, None, :2] + np.stack([dist * np.cos(bearing), dist * np.sin(bearing)], axis=-1)
    centres[rng.random((n_scans, n_obstacles)) < 0.05] = np.nan
    return poses, centres, rng.uniform(0.2, 0.6, n_obstacles)


def test_beam_angles_span_the_field_of_view_with_both_ends():
    angles = beam_angles()
    assert angles.shape == (720,)
    assert angles[0] == pytest.approx(-3 * np.pi / 4) and angles[-1] == pytest.approx(3 * np.pi / 4)
    np.testing.assert_allclose(np.diff(angles), np.deg2rad(270 / 719))
    assert beam_angles(ODD)[360] == 0.0


def test_circle_straight_ahead_on_the_middle_beam():
    scan = one([[2.0, 0.0]], [0.5], n_beams=ODD)
    assert scan[360] == 1.5 and scan.min() == 1.5


def test_circle_ahead_with_720_beams_hits_the_two_nearest_beams_analytically():
    scan = one([[2.0, 0.0]], [0.5])
    delta = np.deg2rad(270 / 719) / 2  # beams 359 and 360 sit half a step either side of 0
    expected = 2 * np.cos(delta) - np.sqrt(0.5**2 - (2 * np.sin(delta)) ** 2)
    np.testing.assert_allclose(scan[[359, 360]], expected, atol=1e-6)
    assert 1.5 < expected < 1.5 + 1e-4  # a hair beyond the 1.5 m a beam at exactly 0 would see
    assert set(np.argsort(scan)[:2]) == {359, 360}


def test_a_pose_turned_onto_a_beam_sees_the_circle_along_it():
    angles = beam_angles()
    j = 123
    pose = (1.0, -2.0, 0.7)
    direction = pose[2] + angles[j]
    centre = [pose[0] + 2 * np.cos(direction), pose[1] + 2 * np.sin(direction)]
    scan = one([centre], [0.5], pose=pose)
    assert scan[j] == pytest.approx(1.5, abs=1e-6)
    assert scan.argmin() == j


def test_tangent_beam_hits_at_the_edge_and_a_hair_outside_misses():
    # The circle touches the exact 0-rad beam from the left: a tangent hit at the touching point.
    touching = one([[2.0, 0.5]], [0.5], n_beams=ODD)
    assert touching[360] == 2.0
    assert touching[359] == 5.0  # the beam just right of it passes clear
    outside = one([[2.0, 0.5 + 1e-9]], [0.5], n_beams=ODD)
    assert outside[360] == 5.0 and outside[361] < 5.0
    below = one([[2.0, -0.5]], [0.5], n_beams=ODD)
    assert below[360] == 2.0 and below[361] == 5.0


def test_obstacle_behind_the_sensor_is_not_seen():
    assert np.all(one([[-2.0, 0.0]], [0.5]) == 5.0)
    assert np.all(one([[3.0, 0.0]], [0.5], pose=(5.0, 0.0, 0.0)) == 5.0)


def test_wrap_around_at_180_degrees_with_a_full_circle_of_beams():
    # 361 beams over 360 degrees: the first and last beam both point straight back.
    scan = one([[-2.0, 0.0]], [0.5], n_beams=361, fov_deg=360.0)
    assert scan[0] == pytest.approx(1.5) and scan[-1] == pytest.approx(1.5)
    # A circle just left of straight back straddles +-180: it shows at both ends of the scan.
    centres = [[-2.0, 0.3]]
    scan = one(centres, [0.5], n_beams=361, fov_deg=360.0)
    assert scan[:5].max() < 5.0 and scan[-5:].max() < 5.0
    np.testing.assert_allclose(
        scan, render_scans_loop(np.zeros((1, 3)), [centres], [0.5], n_beams=361, fov_deg=360.0)[0], atol=1e-6
    )


def test_wide_obstacle_whose_window_crosses_180_degrees_into_the_field_of_view():
    # Bearing 170 degrees, half-width asin(0.5 / 0.55) = 65 degrees: the window reaches 235 = -125
    # degrees, so the circle shows at the +135 end and again at the -135 end of the scan.
    bearing = np.deg2rad(170)
    centres = [[0.55 * np.cos(bearing), 0.55 * np.sin(bearing)]]
    scan = one(centres, [0.5])
    assert scan[-1] < 5.0 and scan[0] < 5.0
    np.testing.assert_allclose(scan, render_scans_loop(np.zeros((1, 3)), [centres], [0.5])[0], atol=1e-6)


@pytest.mark.parametrize("centre", [[0.1, 0.2], [0.5, 0.0], [0.0, -0.5]])
def test_a_sensor_on_or_inside_an_obstacle_reads_zero_on_every_beam(centre):
    scan = one([centre, [2.0, 0.0]], [0.5, 0.5])
    assert np.all(scan == 0.0)
    assert np.all(render_scans_loop(np.zeros((1, 3)), [[centre]], [0.5]) == 0.0)


def test_only_the_enclosed_scan_reads_zero():
    poses = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    centres = np.array([[[0.2, 0.0]], [[12.0, 0.0]]])
    scans = render_scans(poses, centres, np.array([0.5]))
    assert np.all(scans[0] == 0.0) and scans[1].min() == pytest.approx(1.5, abs=1e-3)


def test_obstacles_beyond_max_range():
    assert np.all(one([[5.6, 0.0]], [0.5], n_beams=ODD) == 5.0)  # nearest point at 5.1 m
    assert one([[5.4, 0.0]], [0.5], n_beams=ODD)[360] == pytest.approx(4.9)
    assert np.all(one([[3.0, 0.0]], [0.5], n_beams=ODD, max_range=2.0) == 2.0)


def test_nan_slots_are_ignored():
    poses, centres, radii = random_scenes(5, 4, 6)
    centres[:, 2] = np.nan
    radii[2] = np.nan
    keep = [0, 1, 3, 4, 5]
    full = render_scans(poses, centres, radii)
    np.testing.assert_array_equal(full, render_scans(poses, centres[:, keep], radii[keep]))
    assert np.all(render_scans(poses, np.full((4, 3, 2), np.nan), np.ones(3)) == 5.0)


def test_no_obstacles_and_no_scans():
    assert np.all(render_scans(np.zeros((2, 3)), np.zeros((2, 0, 2)), np.zeros(0)) == 5.0)
    empty = render_scans(np.zeros((0, 3)), np.zeros((0, 4, 2)), np.ones(4))
    assert empty.shape == (0, 720) and empty.dtype == np.float32


def test_per_scan_radii_match_scan_by_scan_rendering():
    poses, centres, _ = random_scenes(6, 5)
    radii = np.random.default_rng(6).uniform(0.2, 0.6, centres.shape[:2])
    batch = render_scans(poses, centres, radii)
    for i in range(5):
        np.testing.assert_array_equal(
            batch[i], render_scans(poses[i : i + 1], centres[i : i + 1], radii[i])[0]
        )


def test_a_batch_of_several_blocks_equals_scan_by_scan():
    poses, centres, radii = random_scenes(7, 200)  # blocks of 64 scans: 3 full, 1 partial
    batch = render_scans(poses, centres, radii)
    assert batch.shape == (200, 720) and batch.dtype == np.float32
    for i in range(0, 200, 13):
        np.testing.assert_array_equal(batch[i], render_scans(poses[i : i + 1], centres[i : i + 1], radii)[0])


def test_ellipse_with_equal_semi_axes_equals_the_circle():
    poses, centres, radii = random_scenes(8, 30)
    circles = render_scans(poses, centres, radii)
    yaw = np.random.default_rng(8).uniform(-np.pi, np.pi, radii.shape)
    ellipses = render_scans(poses, centres, semi_axes=np.stack([radii, radii], -1), ellipse_yaw=yaw)
    np.testing.assert_allclose(ellipses, circles, atol=1e-6)


@pytest.mark.parametrize(
    ("yaw", "half_width"),
    [(0.0, 1.0), (np.pi / 2, 0.25), (np.pi / 4, 1 / np.sqrt(0.5 / 1.0 + 0.5 / 0.0625)), (np.pi, 1.0)],
)
def test_rotated_ellipse_on_the_middle_beam(yaw, half_width):
    # Semi-axes 1 and 0.25 at (3, 0): along the beam the ellipse reaches 1 / sqrt(cos^2/a^2 + sin^2/b^2).
    scan = render_scans(
        np.zeros((1, 3)),
        np.array([[[3.0, 0.0]]]),
        semi_axes=np.array([[1.0, 0.25]]),
        ellipse_yaw=np.array([yaw]),
        n_beams=ODD,
    )[0]
    assert scan[360] == pytest.approx(3 - half_width, abs=1e-6)


def test_ellipse_yaw_is_in_the_window_frame():
    # The sensor turned by 90 degrees sees the same ellipse end-on: along the window x axis.
    scan = render_scans(
        np.array([[0.0, 0.0, np.pi / 2]]),
        np.array([[[0.0, 3.0]]]),
        semi_axes=np.array([[1.0, 0.25]]),
        ellipse_yaw=np.array([0.0]),
        n_beams=ODD,
    )[0]
    assert scan[360] == pytest.approx(2.75, abs=1e-6)


def test_ellipse_holding_the_sensor_in_its_bounding_circle_but_not_itself():
    # A long thin ellipse whose bounding circle holds the sensor: every beam is tested.
    args = dict(semi_axes=np.array([[2.0, 0.2], [0.3, 0.3]]), ellipse_yaw=np.array([0.3, 0.0]))
    poses, centres = np.zeros((1, 3)), np.array([[[0.0, 0.5], [-1.0, -1.0]]])
    scan = render_scans(poses, centres, **args)[0]
    assert scan.min() > 0 and (scan < 5.0).sum() > 100
    np.testing.assert_allclose(scan, render_scans_loop(poses, centres, **args)[0], atol=1e-6)


def test_agrees_with_the_loop_peer_within_a_millimetre_on_random_scenes():
    poses, centres, radii = random_scenes(11, 12)
    ours = render_scans(poses, centres, radii)
    peer = render_scans_loop(poses, centres, radii)
    assert np.abs(ours - peer).max() < 1e-3
    assert (peer < 5.0).mean() > 0.1  # the scenes are not empty
    np.testing.assert_array_equal(quantise_mm(ours), quantise_mm(peer))


coordinate = st.floats(-6.0, 6.0, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    centres=st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=5),
    radius=st.floats(0.05, 2.0),
    yaw=st.floats(-np.pi, np.pi),
    n_beams=st.integers(2, 60),
    fov_deg=st.floats(5.0, 360.0),
)
def test_culling_never_drops_a_beam_the_loop_peer_hits(centres, radius, yaw, n_beams, fov_deg):
    pose = np.array([[0.3, -0.2, yaw]])
    centres = np.array([centres])
    # Exactly tangent beams and sensors exactly on a surface are decided by rounding: keep clear.
    local = centres[0] - pose[0, :2]
    angles = yaw + np.linspace(-np.deg2rad(fov_deg) / 2, np.deg2rad(fov_deg) / 2, n_beams)
    perp = np.abs(np.cos(angles)[:, None] * local[:, 1] - np.sin(angles)[:, None] * local[:, 0])
    assume(np.abs(perp - radius).min() > 1e-6 and np.abs(np.hypot(*local.T) - radius).min() > 1e-6)
    radii = np.full(len(local), radius)
    kw = dict(n_beams=n_beams, fov_deg=fov_deg)
    ours = render_scans(pose, centres, radii, **kw)
    np.testing.assert_allclose(ours, render_scans_loop(pose, centres, radii, **kw), atol=1e-5)


def test_ellipses_agree_with_the_loop_peer_on_random_scenes():
    poses, centres, _ = random_scenes(12, 6)
    rng = np.random.default_rng(12)
    args = dict(
        semi_axes=rng.uniform(0.1, 0.8, (*centres.shape[:2], 2)),
        ellipse_yaw=rng.uniform(-np.pi, np.pi, centres.shape[:2]),
    )
    ours, peer = render_scans(poses, centres, **args), render_scans_loop(poses, centres, **args)
    assert np.abs(ours - peer).max() < 1e-3


def test_quantise_mm_rounds_and_clips():
    # 0.0625 and 0.1875 m are exact binary fractions: 62.5 and 187.5 mm round half to even.
    ranges = np.array([0.0, 1.2344, 1.2346, 0.0625, 0.1875, 4.9996, 5.0, 7.5, -0.1])
    mm = quantise_mm(ranges)
    assert mm.dtype == np.uint16 and mm.shape == ranges.shape
    np.testing.assert_array_equal(mm, [0, 1234, 1235, 62, 188, 5000, 5000, 5000, 0])
    assert quantise_mm(np.float32(1.5)) == 1500
    assert quantise_mm(np.array([[3.0, 9.0]]), max_range=2.5).tolist() == [[2500, 2500]]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(poses=np.zeros((2, 2))), "poses must have shape"),
        (dict(poses=np.array([[0.0, np.nan, 0.0]] * 2)), "poses must be finite"),
        (dict(centres=np.zeros((3, 1, 2))), "centres must have shape"),
        (dict(centres=np.full((2, 1, 2), np.inf)), "not infinite"),
        (dict(radii=np.ones(2)), "radii must have shape"),
        (dict(radii=np.array([0.0])), "positive and finite"),
        (dict(radii=None), "exactly one of radii"),
        (dict(semi_axes=np.ones((1, 2))), "exactly one of radii"),
        (dict(ellipse_yaw=np.zeros(1)), "ellipse_yaw applies to ellipses"),
        (dict(radii=None, semi_axes=np.ones(2)), "semi_axes must have shape"),
        (dict(radii=None, semi_axes=np.ones((1, 2)), ellipse_yaw=np.array([np.nan])), "finite for every"),
        (dict(n_beams=1), "n_beams"),
        (dict(fov_deg=400.0), "fov_deg"),
        (dict(max_range=0.0), "max_range"),
    ],
)
def test_bad_inputs_raise_value_error(kwargs, message):
    args = dict(poses=np.zeros((2, 3)), centres=np.ones((2, 1, 2)), radii=np.array([0.5]))
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        render_scans(args.pop("poses"), args.pop("centres"), args.pop("radii"), **args)


def test_quantise_mm_rejects_nan_and_ranges_past_uint16():
    with pytest.raises(ValueError, match="NaN"):
        quantise_mm(np.array([np.nan]))
    with pytest.raises(ValueError, match="uint16"):
        quantise_mm(np.array([1.0]), max_range=70.0)


@pytest.mark.parametrize("n_scans", [0, 1, 64, 65, 200])
def test_render_scans_mm_is_quantise_mm_of_render_scans_bit_for_bit(n_scans):
    poses, centres, radii = random_scenes(13, n_scans)
    mm = render_scans_mm(poses, centres, radii)
    assert mm.dtype == np.uint16 and mm.shape == (n_scans, 720)
    np.testing.assert_array_equal(mm, quantise_mm(render_scans(poses, centres, radii)))
    rng = np.random.default_rng(13)
    ellipses = dict(
        semi_axes=rng.uniform(0.1, 0.8, (*centres.shape[:2], 2)),
        ellipse_yaw=rng.uniform(-np.pi, np.pi, centres.shape[:2]),
        n_beams=90,
        fov_deg=360.0,
        max_range=3.0,
    )
    np.testing.assert_array_equal(
        render_scans_mm(poses, centres, **ellipses),
        quantise_mm(render_scans(poses, centres, **ellipses), max_range=3.0),
    )


def test_render_scans_mm_checks_like_render_scans_and_quantise_mm():
    with pytest.raises(ValueError, match="poses must have shape"):
        render_scans_mm(np.zeros((2, 2)), np.ones((2, 1, 2)), np.array([0.5]))
    with pytest.raises(ValueError, match="uint16"):
        render_scans_mm(np.zeros((1, 3)), np.ones((1, 1, 2)), np.array([0.5]), max_range=70.0)
