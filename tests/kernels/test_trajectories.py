"""Tests of the obstacle trajectory kernels (g(K), random obstacles, open-space rule).

The checks of clearance and field of view are written independently of the kernel (norms and
arctan2 bearings), so a shared mistake cannot hide.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.kernels.bspline import reference_offsets, reference_times
from lfhcp_data.kernels.trajectories import (
    CRITICAL_NO_VALID_TRAJECTORY,
    CRITICAL_TOO_FEW_IN_BATCH,
    CriticalFailure,
    CriticalSample,
    TrajectoryParams,
    aligned_fraction,
    check_indices,
    command_directions,
    evaluate_motion,
    goal_directions,
    is_open_space,
    motion_positions,
    odometry_times,
    reference_clock_times,
    sample_critical_batches,
    sample_critical_obstacles,
    sample_random_obstacles,
    sample_rng,
    window_rng,
)

T = 233
TIMES = odometry_times()


def arc_plan(speed: float = 0.9, yaw_rate: float = 0.25, times: np.ndarray = TIMES):
    """A Jackal-like plan: constant speed and turn rate from the origin, heading +x at t = 0."""
    yaw = yaw_rate * times
    xy = np.stack([speed / yaw_rate * np.sin(yaw), speed / yaw_rate * (1 - np.cos(yaw))], axis=-1)
    return xy, yaw


def lateral_critical_points(plan_xy, plan_yaw, ks, offset: float = 1.0):
    """Critical points `offset` m left / right (alternating) of the plan at reference indices ks."""
    ks = np.asarray(ks)
    t_crit = (ks - 1) * 0.15
    steps = np.clip(np.round(t_crit * 50).astype(int), 0, T - 1)
    side = np.where(np.arange(ks.size) % 2 == 0, 1.0, -1.0) * offset
    normal = np.stack([-np.sin(plan_yaw[steps]), np.cos(plan_yaw[steps])], axis=-1)
    return plan_xy[steps] + side[:, None] * normal, t_crit


def wrapped(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def min_surface_distance(positions, plan_xy, radius=0.5):
    """(K,) least centre distance minus radius over the steps (obstacle vs robot, same step)."""
    return np.linalg.norm(positions - plan_xy, axis=-1).min(axis=-1) - radius


def in_view_somewhere(positions, plan_xy, axis_angle, fov_deg=270.0):
    """(K,) whether the centre bearing is within fov / 2 of the axis at some step."""
    rel = positions - plan_xy
    bearing = np.arctan2(rel[..., 1], rel[..., 0])
    return (np.abs(wrapped(bearing - axis_angle)) < np.radians(fov_deg) / 2).any(axis=-1)


PLAN_XY, PLAN_YAW = arc_plan()
KS = [0, 3, 7, 11, 19, 26, 32]  # includes t_crit = -0.15 s (before the plan) and 4.65 s (its end)
CRIT_XY, T_CRIT = lateral_critical_points(PLAN_XY, PLAN_YAW, KS)


# ---------------------------------------------------------------- randomness and time axes


def test_sample_rng_is_the_documented_seed_sequence():
    expected = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3, 11))).random(5)
    np.testing.assert_array_equal(sample_rng(7, 3, 11).random(5), expected)
    assert not np.array_equal(sample_rng(7, 3, 11).random(5), sample_rng(7, 3, 12).random(5))
    assert not np.array_equal(sample_rng(7, 3, 11).random(5), sample_rng(7, 4, 11).random(5))


@pytest.mark.parametrize("bad", [(-1, 0, 0), (0, -2, 0), (0, 0, 1.5), (True, 0, 0)])
def test_sample_rng_rejects_bad_ids(bad):
    with pytest.raises(ValueError):
        sample_rng(*bad)


def test_reference_clock_puts_reference_offsets_at_reference_times():
    clock = reference_clock_times()
    offsets, ref_t = reference_offsets(), reference_times()
    inside = (offsets >= 0) & (offsets < T)
    np.testing.assert_array_equal(clock[offsets[inside]], ref_t[inside])
    assert clock[0] == 0.0 and clock[-1] == pytest.approx(4.65, abs=1e-12)
    assert (np.diff(clock) > 0).all()
    assert np.abs(clock - TIMES).max() == pytest.approx(0.01, abs=1e-9)


# ---------------------------------------------------------------- motion law


vec = st.tuples(st.floats(-5, 5), st.floats(-5, 5))


@settings(max_examples=100, deadline=None)
@given(origin=vec, v=vec, a=vec, j=vec, t0=st.floats(-1, 6))
def test_motion_is_exactly_at_origin_at_t0(origin, v, a, j, t0):
    origin, v, a, j = (np.array(x) for x in (origin, v, a, j))
    pos, vel = evaluate_motion(origin, np.float64(t0), v, np.array([t0]), a, j)
    np.testing.assert_array_equal(pos[0], origin)
    np.testing.assert_array_equal(vel[0], v)


def test_motion_velocity_is_the_derivative_of_position():
    rng = np.random.default_rng(0)
    origin, v, a, j = (rng.normal(size=(4, 2)) for _ in range(4))
    t0 = rng.uniform(0, 4, 4)
    fine = np.linspace(0, 4.65, 4651)
    pos, vel = evaluate_motion(origin, t0, v, fine, a, j)
    np.testing.assert_allclose(np.gradient(pos, fine, axis=1)[:, 1:-1], vel[:, 1:-1], atol=1e-5)
    np.testing.assert_array_equal(motion_positions(origin, t0, v, fine, a, j), pos)


# ---------------------------------------------------------------- critical obstacles


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("sample_id", range(5))
def test_critical_obstacles_pass_exactly_through_their_points(order, sample_id):
    params = TrajectoryParams(motion_order=order)
    out = sample_critical_obstacles(
        sample_rng(1, 0, sample_id), CRIT_XY, T_CRIT, PLAN_XY, PLAN_YAW, TIMES, params
    )
    assert isinstance(out, CriticalSample)
    m = len(KS)
    assert out.positions.shape == (m, T, 2) and out.velocities.shape == (m, T, 2)
    v = out.speed[:, None] * np.stack([np.cos(out.heading), np.sin(out.heading)], axis=-1)
    a = out.acceleration if order >= 2 else None
    j = out.jerk if order >= 3 else None
    # the motion law evaluated at t_crit is the critical point, bit for bit
    for i in range(m):
        at_crit = motion_positions(
            CRIT_XY[i],
            T_CRIT[i],
            v[i],
            T_CRIT[i : i + 1],
            None if a is None else a[i],
            None if j is None else j[i],
        )
        np.testing.assert_array_equal(at_crit, CRIT_XY[i : i + 1])
    # ... and the returned trajectories are that motion law at the plan steps
    np.testing.assert_allclose(motion_positions(CRIT_XY, T_CRIT, v, TIMES, a, j), out.positions, atol=1e-12)
    # at the nearest plan step the error is at most the distance covered in the clock offset
    steps = np.round(T_CRIT * 50).astype(int)
    on_plan = steps >= 0
    dt = np.abs(TIMES[steps[on_plan]] - T_CRIT[on_plan])
    bound = (params.speed_max + params.accel_max * dt + params.jerk_max * dt**2 / 2) * dt + 1e-12
    err = np.linalg.norm(out.positions[on_plan, steps[on_plan]] - CRIT_XY[on_plan], axis=-1)
    assert (err <= bound).all()
    assert (dt <= 0.01 + 1e-12).all()


@pytest.mark.parametrize("order", [1, 3])
def test_critical_points_exact_at_reference_steps_on_the_public_clock(order):
    clock = reference_clock_times()
    params = TrajectoryParams(motion_order=order)
    out = sample_critical_obstacles(sample_rng(2, 5, 0), CRIT_XY, T_CRIT, PLAN_XY, PLAN_YAW, clock, params)
    assert isinstance(out, CriticalSample)
    steps = np.round(T_CRIT * 50).astype(int)
    on_plan = steps >= 0
    np.testing.assert_allclose(out.positions[on_plan, steps[on_plan]], CRIT_XY[on_plan], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    order=st.sampled_from([1, 2, 3]),
    offset=st.floats(0.7, 2.5),
    yaw_rate=st.floats(-0.6, 0.6).filter(lambda w: abs(w) > 1e-3),
)
def test_critical_obstacles_keep_clearance_and_enter_the_view(seed, order, offset, yaw_rate):
    plan_xy, plan_yaw = arc_plan(yaw_rate=yaw_rate)
    crit, t_crit = lateral_critical_points(plan_xy, plan_yaw, [2, 9, 16, 23, 30], offset)
    params = TrajectoryParams(motion_order=order)
    out = sample_critical_obstacles(
        np.random.default_rng(seed), crit, t_crit, plan_xy, plan_yaw, TIMES, params
    )
    assert isinstance(out, CriticalSample)
    assert (min_surface_distance(out.positions, plan_xy) > params.plan_clearance).all()
    assert in_view_somewhere(out.positions, plan_xy, plan_yaw).all()


def test_critical_draws_lie_in_their_ranges():
    params = TrajectoryParams(motion_order=3)
    for sample_id in range(20):
        out = sample_critical_obstacles(
            sample_rng(3, 1, sample_id), CRIT_XY, T_CRIT, PLAN_XY, PLAN_YAW, TIMES, params
        )
        assert isinstance(out, CriticalSample)
        assert ((out.speed >= 1) & (out.speed <= 2)).all()
        assert ((out.heading >= -np.pi) & (out.heading < np.pi)).all()
        assert (np.linalg.norm(out.acceleration, axis=-1) <= params.accel_max).all()
        assert (np.linalg.norm(out.jerk, axis=-1) <= params.jerk_max).all()
        assert ((out.tries >= 1) & (out.tries <= params.max_tries)).all()
    first = sample_critical_obstacles(sample_rng(3, 1, 0), CRIT_XY, T_CRIT, PLAN_XY, PLAN_YAW, TIMES)
    assert isinstance(first, CriticalSample)
    np.testing.assert_array_equal(first.acceleration, 0.0)
    np.testing.assert_array_equal(first.jerk, 0.0)
    np.testing.assert_allclose(
        first.velocities, np.broadcast_to(first.velocities[:, :1], first.velocities.shape)
    )


@pytest.mark.parametrize("order", [1, 2, 3])
def test_critical_takes_the_first_valid_of_all_tries(order):
    """Brute-force reference: replay the documented draws, test every try, take the first valid."""
    params = TrajectoryParams(motion_order=order, max_tries=50)
    crit, t_crit = lateral_critical_points(PLAN_XY, PLAN_YAW, [5, 12, 20, 27], offset=0.75)
    for sample_id in range(5):
        out = sample_critical_obstacles(
            sample_rng(4, 2, sample_id), crit, t_crit, PLAN_XY, PLAN_YAW, TIMES, params
        )
        rng = sample_rng(4, 2, sample_id)
        shape = (len(crit), params.max_tries)
        speed, heading = rng.uniform(1, 2, shape), rng.uniform(-np.pi, np.pi, shape)
        v = speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        terms = []
        for bound in (params.accel_max, params.jerk_max)[: order - 1]:
            mag, ang = rng.uniform(0, bound, shape), rng.uniform(-np.pi, np.pi, shape)
            terms.append(mag[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1))
        a, j = (terms + [None, None])[:2]
        pos = motion_positions(crit[:, None], t_crit[:, None], v, TIMES, a, j)  # (M, R, T, 2)
        valid = (min_surface_distance(pos, PLAN_XY) > 0.15) & in_view_somewhere(pos, PLAN_XY, PLAN_YAW)
        assert isinstance(out, CriticalSample)
        np.testing.assert_array_equal(out.tries, valid.argmax(axis=1) + 1)
        np.testing.assert_allclose(out.positions, pos[np.arange(len(crit)), out.tries - 1], atol=1e-12)


def test_critical_point_on_the_plan_fails_with_a_reason_in_bounded_time():
    crit = CRIT_XY.copy()
    crit[2] = PLAN_XY[round(T_CRIT[2] * 50)]  # sits on the robot at its own critical time
    params = TrajectoryParams(max_tries=1000)
    start = time.perf_counter()
    out = sample_critical_obstacles(sample_rng(5, 0, 0), crit, T_CRIT, PLAN_XY, PLAN_YAW, TIMES, params)
    assert time.perf_counter() - start < 2.0
    assert isinstance(out, CriticalFailure)
    assert out.reason == CRITICAL_NO_VALID_TRAJECTORY == "critical_no_valid_trajectory"
    assert out.obstacles == (2,)
    assert out.clearance_rejections == (1000,)
    assert 0 <= out.fov_rejections[0] <= 1000


def test_field_of_view_axis_heading_versus_velocity():
    """A robot reversing along -x with yaw 0: a point far behind it is ahead of its velocity."""
    plan_xy = np.stack([-TIMES, np.zeros(T)], axis=-1)
    plan_yaw = np.zeros(T)
    crit, t_crit = np.array([[-12.0, 0.0]]), np.array([2.25])
    by_heading = sample_critical_obstacles(sample_rng(6, 0, 0), crit, t_crit, plan_xy, plan_yaw, TIMES)
    assert isinstance(by_heading, CriticalFailure)
    assert by_heading.fov_rejections == (100,) and by_heading.clearance_rejections == (0,)
    params = TrajectoryParams(fov_axis="velocity")
    by_velocity = sample_critical_obstacles(
        sample_rng(6, 0, 0), crit, t_crit, plan_xy, plan_yaw, TIMES, params
    )
    assert isinstance(by_velocity, CriticalSample)
    assert in_view_somewhere(by_velocity.positions, plan_xy, np.full(T, np.pi)).all()


def test_the_velocity_axis_follows_the_recorded_velocity_when_given():
    """The public code's axis is arctan2 of the recorded odometry velocity (render_demo_2D_mpi.py:740),
    not of differences of the positions: a robot recorded standing with velocity (-1, 0) looks back."""
    standing = np.zeros((T, 2))
    crit, t_crit = np.array([[-12.0, 0.0]]), np.array([2.25])
    params = TrajectoryParams(fov_axis="velocity")
    from_positions = sample_critical_obstacles(
        sample_rng(6, 0, 0), crit, t_crit, standing, np.zeros(T), TIMES, params
    )
    assert isinstance(from_positions, CriticalFailure) and from_positions.fov_rejections == (
        100,
    )  # standing: +x
    recorded = np.tile([-1.0, 0.0], (T, 1))
    from_velocity = sample_critical_obstacles(
        sample_rng(6, 0, 0), crit, t_crit, standing, np.zeros(T), TIMES, params, plan_vel=recorded
    )
    assert isinstance(from_velocity, CriticalSample)
    assert in_view_somewhere(from_velocity.positions, standing, np.full(T, np.pi)).all()


def test_reference_steps_are_the_public_renderers_32():
    steps = check_indices(T, "reference")
    assert steps.tolist() == [int(k) for k in reference_offsets() if 0 <= k < T]
    assert len(steps) == 32 and steps[0] == 0 and steps[-1] == 232 and steps[:4].tolist() == [0, 8, 15, 22]
    assert check_indices(T, "plan").tolist() == list(range(T))


def test_checking_only_the_reference_steps_admits_a_touch_between_them():
    """0.64 m beside the plan at step 4 (t = 0.08 s), between reference steps 0 and 8: within radius +
    clearance (0.65 m) there whatever the heading, so every candidate fails at every plan step, while
    those moving away are clear at the reference steps (render_demo_2D_mpi.py:484-485, 535-540)."""
    plan_xy, yaw = np.stack([TIMES, np.zeros(T)], axis=-1), np.zeros(T)
    crit, t_crit = np.array([[0.08, 0.64]]), np.array([0.08])
    every = sample_critical_obstacles(sample_rng(1, 0, 0), crit, t_crit, plan_xy, yaw, TIMES)
    assert isinstance(every, CriticalFailure) and every.clearance_rejections == (100,)
    reference = sample_critical_obstacles(
        sample_rng(1, 0, 0), crit, t_crit, plan_xy, yaw, TIMES, TrajectoryParams(check_steps="reference")
    )
    assert isinstance(reference, CriticalSample)
    steps = check_indices(T, "reference")
    assert min_surface_distance(reference.positions[:, steps], plan_xy[steps]).min() > 0.15
    assert min_surface_distance(reference.positions, plan_xy).min() <= 0.15


LATERAL = (np.array([[1.95, 0.7]]), np.array([1.95]))  # about 23 % of the candidates keep clear


def test_the_public_batch_rule_drops_a_window_the_per_sample_rule_keeps():
    """S2 valid draws of one obstacle within one batch of 100 (render_demo_2D_mpi.py:504-559): with
    about 23 valid in 100, S2 = 20 passes and S2 = 50 fails in all 11 batches, while one valid
    candidate of 100 per sample is easy."""
    plan_xy, yaw = np.stack([TIMES, np.zeros(T)], axis=-1), np.zeros(T)
    per_sample = [
        sample_critical_obstacles(sample_rng(3, 9, s), *LATERAL, plan_xy, yaw, TIMES) for s in range(50)
    ]
    assert all(isinstance(x, CriticalSample) for x in per_sample)
    fifty = sample_critical_batches(window_rng(3, 9), *LATERAL, plan_xy, yaw, TIMES, 50)
    assert (
        isinstance(fifty, CriticalFailure)
        and fifty.reason == CRITICAL_TOO_FEW_IN_BATCH
        and fifty.obstacles == (0,)
    )
    assert 100 - fifty.clearance_rejections[0] < 50
    twenty = sample_critical_batches(window_rng(3, 9), *LATERAL, plan_xy, yaw, TIMES, 20)
    assert isinstance(twenty, tuple) and len(twenty) == 20


def test_batch_samples_are_the_valid_draws_of_one_batch_in_draw_order():
    plan_xy, yaw = arc_plan()
    samples = sample_critical_batches(window_rng(4, 2), CRIT_XY[:3], T_CRIT[:3], plan_xy, yaw, TIMES, 10)
    assert isinstance(samples, tuple) and len(samples) == 10
    tries = np.stack([s.tries for s in samples])  # (10, 3), 1-based over the window's draws
    assert (np.diff(tries, axis=0) > 0).all()
    batch = (tries - 1) // 100
    assert (batch == batch[0]).all()  # every sample from the same batch
    for s in samples:
        velocity = s.speed[:, None] * np.stack([np.cos(s.heading), np.sin(s.heading)], axis=-1)
        np.testing.assert_allclose(
            s.positions, evaluate_motion(CRIT_XY[:3], T_CRIT[:3], velocity, TIMES)[0], atol=1e-12
        )
        for i in range(3):  # through its critical point at t_crit
            np.testing.assert_array_equal(
                motion_positions(CRIT_XY[i], T_CRIT[i], velocity[i], T_CRIT[i : i + 1])[0], CRIT_XY[i]
            )
        assert (min_surface_distance(s.positions, plan_xy) > 0.15).all()
        assert in_view_somewhere(s.positions, plan_xy, yaw).all()
        assert ((s.speed >= 1.0) & (s.speed <= 2.0)).all()
    again = sample_critical_batches(window_rng(4, 2), CRIT_XY[:3], T_CRIT[:3], plan_xy, yaw, TIMES, 10)
    assert all(np.array_equal(a.positions, b.positions) for a, b in zip(samples, again))


def test_full_circle_field_of_view_sees_everything():
    plan_xy = np.stack([-TIMES, np.zeros(T)], axis=-1)
    crit, t_crit = np.array([[-12.0, 0.0]]), np.array([2.25])
    params = TrajectoryParams(fov_deg=360.0)
    out = sample_critical_obstacles(sample_rng(6, 0, 0), crit, t_crit, plan_xy, np.zeros(T), TIMES, params)
    assert isinstance(out, CriticalSample) and out.tries[0] == 1


def test_field_of_view_ignores_range():
    """The public code's view test has no range limit: an obstacle 20 m ahead counts as in view."""
    out = sample_critical_obstacles(
        sample_rng(7, 0, 0),
        np.array([[25.0, 0.0]]),
        np.array([2.0]),
        np.zeros((T, 2)),  # standing at the origin: the obstacle stays > 19 m away
        np.zeros(T),
        TIMES,
    )
    assert isinstance(out, CriticalSample) and out.tries[0] == 1


def test_no_critical_points_give_an_empty_sample():
    out = sample_critical_obstacles(
        sample_rng(8, 0, 0), np.zeros((0, 2)), np.zeros(0), PLAN_XY, PLAN_YAW, TIMES
    )
    assert isinstance(out, CriticalSample)
    assert out.positions.shape == (0, T, 2) and out.speed.shape == (0,)


def test_critical_is_deterministic_per_window_and_sample():
    def run(seed, window, sample):
        out = sample_critical_obstacles(
            sample_rng(seed, window, sample), CRIT_XY, T_CRIT, PLAN_XY, PLAN_YAW, TIMES
        )
        assert isinstance(out, CriticalSample)
        return out

    a, b = run(9, 4, 2), run(9, 4, 2)
    for field in ("positions", "velocities", "speed", "heading", "tries"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.positions, run(9, 4, 3).positions)
    assert not np.array_equal(a.positions, run(9, 5, 2).positions)
    assert not np.array_equal(a.positions, run(10, 4, 2).positions)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"critical_xy": np.zeros((3, 3))},
        {"t_crit_s": np.zeros(4)},
        {"plan_xy": np.zeros((T, 3))},
        {"plan_yaw": np.zeros(T - 1)},
        {"times": TIMES[::-1].copy()},
        {"times": TIMES[:-1]},
        {"critical_xy": np.full((3, 2), np.nan)},
    ],
)
def test_critical_rejects_bad_inputs(kwargs):
    args = {
        "critical_xy": CRIT_XY[:3],
        "t_crit_s": T_CRIT[:3],
        "plan_xy": PLAN_XY,
        "plan_yaw": PLAN_YAW,
        "times": TIMES,
    } | kwargs
    with pytest.raises(ValueError):
        sample_critical_obstacles(sample_rng(0, 0, 0), **args)


# ---------------------------------------------------------------- random obstacles


@pytest.mark.parametrize("sample_id", range(10))
def test_random_obstacles_start_in_front_and_keep_clearance(sample_id):
    params = TrajectoryParams()
    out = sample_random_obstacles(sample_rng(11, 3, sample_id), None, PLAN_XY, PLAN_YAW, TIMES, params)
    assert params.random_count_min <= out.requested <= params.random_count_max
    assert out.count == out.requested  # easy scene: every slot filled
    assert out.positions.shape == (out.count, T, 2) and out.velocities.shape == (out.count, T, 2)
    start = out.positions[:, 0]
    assert (np.linalg.norm(start, axis=-1) <= params.spawn_radius).all()
    assert (np.abs(np.arctan2(start[:, 1], start[:, 0])) <= np.radians(135)).all()
    assert (min_surface_distance(out.positions, PLAN_XY) > params.random_clearance).all()
    assert ((out.speed >= 1) & (out.speed <= 2)).all()
    expected_v = out.speed[:, None] * np.stack([np.cos(out.heading), np.sin(out.heading)], axis=-1)
    np.testing.assert_allclose(out.velocities, np.broadcast_to(expected_v[:, None], out.velocities.shape))
    np.testing.assert_allclose(
        out.positions, start[:, None] + expected_v[:, None] * TIMES[:, None], atol=1e-12
    )


def test_random_count_range_is_inclusive_and_drawn_here():
    params = TrajectoryParams(random_count_min=2, random_count_max=4)
    counts = {
        sample_random_obstacles(sample_rng(12, 0, s), None, PLAN_XY, PLAN_YAW, TIMES, params).requested
        for s in range(60)
    }
    assert counts == {2, 3, 4}


def test_random_spawn_is_relative_to_the_robot_start_pose():
    plan_xy = PLAN_XY + [5.0, -2.0]
    plan_yaw = PLAN_YAW + 2.0
    out = sample_random_obstacles(sample_rng(13, 0, 0), 15, plan_xy, plan_yaw, TIMES)
    rel = out.positions[:, 0] - plan_xy[0]
    assert out.count == 15
    assert (np.linalg.norm(rel, axis=-1) <= 3.0).all()
    assert (np.abs(wrapped(np.arctan2(rel[:, 1], rel[:, 0]) - 2.0)) <= np.radians(135)).all()


def test_random_returns_fewer_when_no_candidate_fits():
    params = TrajectoryParams(spawn_radius=0.7, max_tries=20)  # every start overlaps the robot
    out = sample_random_obstacles(sample_rng(14, 0, 0), 5, PLAN_XY, PLAN_YAW, TIMES, params)
    assert out.requested == 5 and out.count == 0
    assert out.positions.shape == (0, T, 2) and out.speed.shape == (0,)
    assert sample_random_obstacles(sample_rng(14, 0, 0), 0, PLAN_XY, PLAN_YAW, TIMES).count == 0


def test_random_avoid_obstacles_keeps_them_apart():
    critical = sample_critical_obstacles(sample_rng(15, 0, 0), CRIT_XY, T_CRIT, PLAN_XY, PLAN_YAW, TIMES)
    assert isinstance(critical, CriticalSample)
    params = TrajectoryParams(random_avoid_obstacles=True)
    out = sample_random_obstacles(
        sample_rng(15, 0, 0), 8, PLAN_XY, PLAN_YAW, TIMES, params, critical.positions
    )
    assert out.count >= 1
    everything = np.concatenate([critical.positions, out.positions])
    gaps = np.linalg.norm(everything[:, None] - everything[None], axis=-1).min(axis=-1)
    k = len(critical.positions)
    pairs = ~np.eye(len(everything), dtype=bool)
    pairs[:k, :k] = False  # critical obstacles may overlap each other
    assert (gaps[pairs] > 2 * params.radius).all()
    assert (min_surface_distance(out.positions, PLAN_XY) > params.random_clearance).all()


def test_random_is_deterministic_per_window_and_sample():
    def run(sample):
        return sample_random_obstacles(sample_rng(16, 2, sample), None, PLAN_XY, PLAN_YAW, TIMES)

    a, b = run(0), run(0)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.heading, b.heading)
    c = run(1)
    assert a.positions.shape != c.positions.shape or not np.array_equal(a.positions, c.positions)


@pytest.mark.parametrize(
    "n, existing",
    [
        (-1, None),
        (2.5, None),
        (3, np.zeros((2, T, 3))),
        (3, np.zeros((2, T - 1, 2))),
        (3, np.full((1, T, 2), np.nan)),
    ],
)
def test_random_rejects_bad_inputs(n, existing):
    with pytest.raises(ValueError):
        sample_random_obstacles(sample_rng(0, 0, 0), n, PLAN_XY, PLAN_YAW, TIMES, existing=existing)


# ---------------------------------------------------------------- open space


def straight_run(steps: int = T, speed: float = 1.2):
    times = odometry_times(steps)
    xy = np.stack([speed * times, np.zeros(steps)], axis=-1)
    return xy, np.zeros(steps)


def test_goal_directions_point_to_the_plan_end_in_the_robot_frame():
    xy, yaw = straight_run()
    goal = goal_directions(xy, yaw)
    np.testing.assert_allclose(goal[:-1], np.broadcast_to([1.0, 0.0], (T - 1, 2)), atol=1e-12)
    np.testing.assert_array_equal(goal[-1], [0.0, 0.0])
    # a robot at the origin facing +y sees a goal at (0, 2) straight ahead (+x of its frame)
    np.testing.assert_allclose(
        goal_directions(np.array([[0.0, 0.0], [0.0, 2.0]]), np.array([np.pi / 2, 0])),
        [[1.0, 0.0], [0.0, 0.0]],
        atol=1e-12,
    )


def test_command_direction_turns_for_one_second():
    d = command_directions(np.array([[2.0, 0.5], [1.0, 0.0], [0.0, 1.0]]))
    np.testing.assert_allclose(d, [[2 * np.cos(0.5), 2 * np.sin(0.5)], [1.0, 0.0], [0.0, 0.0]], atol=1e-12)


def test_open_space_fast_straight_aligned_run_qualifies():
    xy, yaw = straight_run()
    cmd = np.tile([1.2, 0.0], (T, 1))
    assert is_open_space(1.2, cmd, goal_directions(xy, yaw))


def test_open_space_slow_run_does_not_qualify():
    xy, yaw = straight_run(speed=0.5)
    cmd = np.tile([0.5, 0.0], (T, 1))
    assert not is_open_space(0.5, cmd, goal_directions(xy, yaw))
    assert not is_open_space(0.9, cmd, goal_directions(xy, yaw))  # strictly above 0.9 m/s


@pytest.mark.parametrize("aligned_share, expected", [(0.85, False), (0.89, False), (0.9, True), (0.95, True)])
def test_open_space_needs_ninety_percent_aligned(aligned_share, expected):
    steps = 200
    goal = np.tile([1.0, 0.0], (steps, 1))
    cmd = np.tile([1.2, 0.0], (steps, 1))
    off = steps - round(aligned_share * steps)
    cmd[:off, 1] = 1.0  # turning at 1 rad/s: direction 1 rad off the goal, cosine 0.54
    assert aligned_fraction(cmd, goal) == pytest.approx(aligned_share)
    assert is_open_space(1.2, cmd, goal) is expected


def test_open_space_cosine_threshold_is_inclusive_and_zero_vectors_misalign():
    goal = np.tile([1.0, 0.0], (10, 1))
    cmd = np.tile([1.0, np.arccos(0.9) * (1 - 1e-9)], (10, 1))
    assert aligned_fraction(cmd, goal) == 1.0
    cmd[0] = [0.0, 0.0]  # standing still has no direction
    assert aligned_fraction(cmd, goal) == pytest.approx(0.9)
    cmd[1] = [1.0, np.arccos(0.9) * 1.01]
    assert aligned_fraction(cmd, goal) == pytest.approx(0.8)


def test_open_space_rejects_bad_shapes():
    with pytest.raises(ValueError):
        is_open_space(1.0, np.zeros((T, 3)), np.zeros((T, 2)))
    with pytest.raises(ValueError):
        is_open_space(1.0, np.zeros((T, 2)), np.zeros((T - 1, 2)))
    with pytest.raises(ValueError):
        goal_directions(np.zeros((T, 2)), np.zeros(T + 1))


# ---------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    "kwargs",
    [
        {"speed_min": 2.5},
        {"radius": 0.0},
        {"plan_clearance": -0.1},
        {"fov_deg": 400.0},
        {"fov_axis": "sideways"},
        {"max_tries": 0},
        {"motion_order": 4},
        {"random_count_min": 21},
        {"open_space_min_cosine": 1.5},
        {"open_space_min_fraction": -0.1},
        {"accel_max": float("nan")},
        {"check_steps": "scan"},
        {"selection": "coverage", "validity": "public_batches"},
        {"validity": "public_batches", "samples_per_window": 150},
        {"pool_factor": 0},
    ],
)
def test_the_configuration_refuses_bad_values(kwargs):
    with pytest.raises(ValueError):
        SampleConfig.model_validate(kwargs)


def test_the_configurations_defaults_are_the_kernels():
    assert SampleConfig().trajectory_params() == TrajectoryParams()
    assert SampleConfig(motion_order=3, fov_axis="velocity").trajectory_params() == TrajectoryParams(
        motion_order=3, fov_axis="velocity"
    )
