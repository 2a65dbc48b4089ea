"""Scan poses, goal vectors, obstacle motion at scan steps and the no-ray visibility test."""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.raycast import beam_angles, quantise_mm, render_scans
from lfhcp_data.kernels.scene import goal_vectors, obstacle_states, scan_poses, scan_steps, surely_seen


def straight_plan(speed: float = 1.0, yaw: float = 0.0):
    t = np.arange(233) / 50
    pos = np.stack([speed * t * np.cos(yaw), speed * t * np.sin(yaw)], axis=1)
    return pos, np.full(233, yaw)


def test_scan_steps_are_ten_hertz():
    steps = scan_steps()
    assert len(steps) == 47 and steps[0] == 0 and steps[-1] == 230 and set(np.diff(steps)) == {5}


def test_poses_and_goals_on_a_straight_plan():
    pos, yaw = straight_plan(yaw=np.pi / 2)
    poses = scan_poses(pos, yaw, scan_steps())
    np.testing.assert_allclose(poses[10], [0.0, 50 / 50, np.pi / 2], atol=1e-12)
    goal = goal_vectors(pos, yaw, scan_steps())
    # the end lies straight ahead in the robot frame at every step, even heading north
    np.testing.assert_allclose(goal, np.tile([1.0, 0.0], (47, 1)), atol=1e-9)


def test_goal_to_the_left_and_at_the_end():
    pos = np.zeros((233, 2))
    pos[-1] = [0.0, 2.0]
    goal = goal_vectors(pos, np.zeros(233), np.array([0, 232]))
    np.testing.assert_allclose(goal, [[0.0, 1.0], [1.0, 0.0]], atol=1e-12)


def test_obstacle_states_pass_through_origin_at_t0():
    steps = np.array([0, 50, 100])
    pos, vel = obstacle_states(
        np.array([[1.0, 2.0]]),
        np.array([1.0]),
        np.array([[1.0, 0.0]]),
        np.array([[0.0, 2.0]]),
        np.zeros((1, 2)),
        steps,
    )
    np.testing.assert_allclose(pos[0, 1], [1.0, 2.0])  # step 50 is t = 1 s = t0
    np.testing.assert_allclose(pos[0, 0], [0.0, 2.0 + 1.0])  # dt = -1: x - 1, y + a/2
    np.testing.assert_allclose(vel[0, 2], [1.0, 2.0])
    nan_pos, _ = obstacle_states(
        np.full((1, 2), np.nan),
        np.array([np.nan]),
        np.full((1, 2), np.nan),
        np.full((1, 2), np.nan),
        np.full((1, 2), np.nan),
        steps,
    )
    assert np.isnan(nan_pos).all()


def test_surely_seen_agrees_with_rendering_when_it_says_yes():
    rng = np.random.default_rng(0)
    n, k, s = 200, 3, 5
    poses = np.zeros((n, s, 3))
    poses[..., 2] = rng.uniform(-np.pi, np.pi, (n, s))
    centres = rng.uniform(-8, 8, (n, k, s, 2))
    radii = np.full((n, k), 0.5)
    sure = surely_seen(poses, centres, radii, 270.0, 5.0)
    scans = quantise_mm(
        render_scans(
            poses.reshape(n * s, 3),
            centres.transpose(0, 2, 1, 3).reshape(n * s, k, 2),
            np.repeat(radii, s, axis=0),
        )
    )
    truth = (scans.reshape(n, s, -1) < 5000).any(axis=(1, 2))
    assert sure.any() and not sure.all()
    assert not (sure & ~truth).any()  # never claims a return that rendering does not find


def test_an_obstacle_behind_or_far_is_not_surely_seen():
    poses = np.zeros((2, 1, 3))
    centres = np.array([[[[-2.0, 0.0]]], [[[6.0, 0.0]]]])
    assert not surely_seen(poses, centres, np.full((2, 1), 0.5), 270.0, 5.0).any()
    ahead = np.array([[[[2.0, 0.0]]]])
    assert surely_seen(poses[:1], ahead, np.full((1, 1), 0.5), 270.0, 5.0).all()


def test_a_small_obstacle_between_two_beams_is_not_surely_seen():
    # 1 cm at 4.9 m straight ahead: with 720 beams over 270 degrees the nearest beams are half a
    # step (0.19 degrees) off the centre direction and pass 1.6 cm from the centre, so every beam
    # reads max range.
    assert np.isclose(beam_angles()[360], -beam_angles()[359])
    poses, centres, radii = np.zeros((1, 1, 3)), np.array([[[[4.9, 0.0]]]]), np.full((1, 1), 0.01)
    assert (quantise_mm(render_scans(poses[0], centres[:, :, 0], radii[0])) == 5000).all()
    assert not surely_seen(poses, centres, radii, 270.0, 5.0).any()
    # The same obstacle centred on a beam is hit by it, and surely seen once it is large enough
    # that half a beam step off centre still hits (and nearer than max range).
    on_beam = 4.9 * np.array([np.cos(beam_angles()[360]), np.sin(beam_angles()[360])])
    assert (quantise_mm(render_scans(poses[0], on_beam[None, None], radii[0])) < 5000).any()
    assert surely_seen(poses, np.array([[[[4.9, 0.0]]]]), np.full((1, 1), 0.05), 270.0, 5.0).all()


def test_surely_seen_small_radii_agree_with_rendering_when_it_says_yes():
    rng = np.random.default_rng(1)
    n, k, s = 300, 2, 4
    poses = np.zeros((n, s, 3))
    poses[..., 2] = rng.uniform(-np.pi, np.pi, (n, s))
    centres = rng.uniform(-5.5, 5.5, (n, k, s, 2))
    radii = rng.uniform(0.005, 0.05, (n, k))
    sure = surely_seen(poses, centres, radii, 270.0, 5.0)
    scans = quantise_mm(
        render_scans(
            poses.reshape(n * s, 3),
            centres.transpose(0, 2, 1, 3).reshape(n * s, k, 2),
            np.repeat(radii, s, axis=0),
        )
    )
    truth = (scans.reshape(n, s, -1) < 5000).any(axis=(1, 2))
    assert sure.any() and (truth & ~sure).any()
    assert not (sure & ~truth).any()  # never claims a return that rendering does not find
