"""The simulator's LiDAR: circles byte-identical to the render kernel, walls by exact ray-box
intersection, and the loader's metres."""

from __future__ import annotations

import math

import numpy as np

from lfhcp_data.kernels.raycast import beam_angles, quantise_mm, render_scans_mm
from lfhcp_data.kernels.sim.lidar import render_scene_mm, scan_metres, wall_ranges


def random_scene(seed: int, n_scans: int = 40, k: int = 15):
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-5, 5, (n_scans, 2)), rng.uniform(-math.pi, math.pi, n_scans)])
    centres = poses[:, None, :2] + rng.uniform(-6, 6, (n_scans, k, 2))
    centres[rng.random((n_scans, k)) < 0.1] = np.nan
    return poses, centres, rng.uniform(0.2, 0.7, k)


def test_circles_alone_give_the_render_kernels_bytes():
    poses, centres, radii = random_scene(1)
    expected = render_scans_mm(poses, centres, radii)
    for walls in (None, np.zeros((0, 4)), np.full((2, 4), np.nan)):
        out = render_scene_mm(poses, centres, radii, walls)
        assert out.dtype == np.uint16 and out.tobytes() == expected.tobytes()


def test_a_wall_ahead_reads_its_distance_over_the_beam_cosine():
    pose = np.array([[0.0, 0.0, 0.0]])
    ranges = wall_ranges(pose, np.array([[3.0, -50.0, 3.5, 50.0]]))[0]
    angles = beam_angles()
    ahead = np.abs(angles) < math.acos(3.0 / 5.0) - 1e-9  # beams that reach x = 3 within 5 m
    np.testing.assert_allclose(ranges[ahead], 3.0 / np.cos(angles[ahead]), rtol=1e-12)
    assert (ranges[~ahead] == 5.0).all()


def test_walls_and_circles_combine_beam_by_beam_as_one_scene():
    poses, centres, radii = random_scene(2)
    walls = np.array([[-10.25, -10.0, -9.75, 10.0], [-10.0, 9.75, 10.0, 10.25], [2.0, -1.0, 3.0, 1.0]])
    out = render_scene_mm(poses, centres, radii, walls)
    circles = render_scans_mm(poses, centres, radii)
    boxes = quantise_mm(wall_ranges(poses, walls).astype(np.float32))
    np.testing.assert_array_equal(out, np.minimum(circles, boxes))
    assert (out < circles).any()  # the walls are seen


def test_sensor_inside_a_wall_reads_zero_and_a_beam_along_a_face_grazes_it():
    assert (wall_ranges(np.array([[0.0, 0.0, 1.0]]), np.array([[-1.0, -1.0, 1.0, 1.0]])) == 0).all()
    # 721 beams over 270 deg: the middle beam points exactly along +x, on the wall's lower face.
    ranges = wall_ranges(np.array([[0.0, 0.0, 0.0]]), np.array([[2.0, 0.0, 3.0, 1.0]]), n_beams=721)[0]
    assert ranges[360] == 2.0


def test_behind_and_out_of_range_walls_are_not_seen():
    poses = np.array([[0.0, 0.0, 0.0]])
    assert (
        wall_ranges(poses, np.array([[-4.0, -0.1, -3.0, 0.1]])) < 5.0
    ).sum() == 0  # in the 90 deg blind spot
    assert (wall_ranges(poses, np.array([[6.0, -1.0, 7.0, 1.0]])) == 5.0).all()


def test_metres_are_the_loaders_conversion():
    mm = np.array([[0, 1, 999, 1234, 5000]], dtype=np.uint16)
    metres = scan_metres(mm)
    expected = mm.astype(np.float32)
    expected /= np.float32(1000.0)  # lfhcp_data/loader.py: scans /= np.float32(MM_PER_M)
    assert metres.dtype == np.float32 and metres.tobytes() == expected.tobytes()
