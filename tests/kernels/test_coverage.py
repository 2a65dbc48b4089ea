"""Dataset Coverage Score kernels on constructed point sets whose answers are known by hand."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfhcp_data.kernels.coverage import (
    AUTHORS_BINS,
    COMPONENTS,
    NEVER,
    PAPER_BINS,
    PAPER_SUBSETS,
    BinSpec,
    CoverageAccumulator,
    PairCoverageAccumulator,
    obstacle_components,
    pair_bins,
    pair_components,
    shift_bearings,
)
from lfhcp_data.kernels.coverage.bins import flat_bins
from lfhcp_data.kernels.coverage.guided import BinSets, candidate_bins, greedy_choice

R, THETA, S, PSI = PAPER_BINS


def centres(spec: BinSpec) -> np.ndarray:
    """The middle of every bin of a spec: (n_bins,)."""
    edges = spec.edges
    return (edges[:-1] + edges[1:]) / 2


def grid_points(*axes: np.ndarray) -> np.ndarray:
    """Every combination of the given values per component: (prod of lengths, len(axes))."""
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def one_point(r=1.0, theta=0.0, s=1.5, psi=0.0) -> np.ndarray:
    return np.array([[r, theta, s, psi]], dtype=np.float64)


def table(acc: CoverageAccumulator) -> dict[tuple[str, ...], float]:
    return dict(acc.dcs_table())


# ---------------------------------------------------------------- bins


def test_paper_bins_match_table_one():
    assert [b.name for b in PAPER_BINS] == list(COMPONENTS)
    assert [b.n_bins for b in PAPER_BINS] == [19, 72, 10, 72]
    assert math.prod(b.n_bins for b in PAPER_BINS) == 984_960
    np.testing.assert_allclose(R.edges[[0, 1, -2, -1]], [0.15, 0.25, 1.95, 2.0])  # last edge clipped
    assert R.edges[-1] == 2.0 and THETA.edges[-1] == 180.0 and S.edges[-1] == 2.0


def test_authors_grid_is_the_one_behind_the_published_numbers():
    # The notebook printed the Dyna-LfLH column of Table II; every value is a whole number of bins
    # on the 73 x 19 x 73 x 11 grid (floor(span / res) + 1 equal bins), not on docs/method.md's 72 x 19 x 72 x 10.
    assert [b.n_bins for b in AUTHORS_BINS] == [19, 73, 11, 73]
    np.testing.assert_allclose(AUTHORS_BINS[1].edges, np.linspace(-180, 180, 74))
    printed = {
        ("theta", "s"): 99.12826899128268,
        ("s", "psi"): 91.40722291407222,
        ("r", "theta", "s", "psi"): 11.051114197749786,
        ("theta", "psi"): 89.05986113717395,
    }
    authors = dict(zip(COMPONENTS, (b.n_bins for b in AUTHORS_BINS)))
    paper = dict(zip(COMPONENTS, (b.n_bins for b in PAPER_BINS)))
    for subset, percent in printed.items():
        on_authors = percent * math.prod(authors[c] for c in subset) / 100
        on_paper = percent * math.prod(paper[c] for c in subset) / 100
        assert on_authors == pytest.approx(round(on_authors), abs=1e-6)
        assert on_paper != pytest.approx(round(on_paper), abs=1e-3)


@pytest.mark.parametrize("spec", PAPER_BINS + AUTHORS_BINS, ids=lambda b: f"{b.name}-{b.rule}")
def test_interior_edges_fall_in_the_bin_above_however_written(spec):
    for k in range(spec.n_bins):
        decimal = round(spec.low + k * spec.width, 9)  # e.g. 0.25, 0.35, 1.3, -175.0
        written = [decimal, spec.edges[k]]
        if spec.rule == "method":  # decimal edges survive a trip through float32 (storage dtype)
            written.append(float(np.float32(decimal)))
        for value in written:
            if spec.low <= value <= spec.high:
                idx, inside = spec.index(np.array([value]))
                assert inside[0] and idx[0] == k, (value, k)
        if k:
            below = spec.edges[k] - 1e-3 * spec.width
            assert spec.index(np.array([below]))[0][0] == k - 1


def test_hand_picked_edge_values():
    assert R.index(np.array([0.25, 0.35, 0.2499, 1.95, 1.9499]))[0].tolist() == [1, 2, 0, 18, 17]
    assert S.index(np.array([1.3, 1.7, 1.0999]))[0].tolist() == [3, 7, 0]
    assert THETA.index(np.array([-175.0, 0.0, -0.0001, 175.0]))[0].tolist() == [1, 36, 35, 71]


@pytest.mark.parametrize("spec", PAPER_BINS, ids=lambda b: b.name)
def test_bounds_are_inclusive_and_exact(spec):
    idx, inside = spec.index(
        np.array(
            [
                spec.low,
                spec.high,
                np.nextafter(spec.low, -np.inf),
                np.nextafter(spec.high, np.inf),
                np.nan,
                np.inf,
            ]
        )
    )
    assert inside.tolist() == [True, True, False, False, False, False]
    assert idx[:2].tolist() == [0, spec.n_bins - 1]


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(low=1.0, high=1.0, resolution=0.1),
        dict(low=0.0, high=1.0, resolution=0.0),
        dict(low=0.0, high=float("nan"), resolution=0.1),
        dict(low=0.0, high=1.0, resolution=0.1, rule="exact"),
        dict(low="0", high=1.0, resolution=0.1),
    ],
)
def test_bad_bin_specs_are_rejected(kwargs):
    with pytest.raises(ValueError):
        BinSpec("x", **kwargs)


# ---------------------------------------------------------------- DCS on constructed sets


def test_one_point_per_joint_bin_covers_every_subset():
    acc = CoverageAccumulator()
    points = grid_points(*(centres(b) for b in PAPER_BINS))
    acc.update(points, np.zeros(len(points), dtype=np.int64))
    assert len(points) == 984_960
    assert all(percent == 100.0 for _, percent in acc.dcs_table())
    assert acc.points()["kept"] == len(points)


def test_half_the_theta_bins_halves_every_subset_with_theta():
    acc = CoverageAccumulator()
    points = grid_points(centres(R), centres(THETA)[::2], centres(S), centres(PSI))
    acc.update(points, np.arange(len(points)))
    for subset, percent in acc.dcs_table():
        assert percent == (50.0 if "theta" in subset else 100.0), subset


def test_a_single_point_scores_one_bin_per_subset():
    acc = CoverageAccumulator()
    acc.update(one_point(), np.array([0]))
    sizes = dict(zip(COMPONENTS, (b.n_bins for b in PAPER_BINS)))
    for subset, percent in acc.dcs_table():
        assert percent == pytest.approx(100.0 / math.prod(sizes[c] for c in subset))


def test_values_on_the_bounds_land_in_the_first_and_last_bins():
    acc = CoverageAccumulator()
    acc.update(np.array([[2.0, 180.0, 2.0, 180.0], [0.15, -180.0, 1.0, -180.0]]), np.array([0, 0]))
    occupied = acc.occupied()
    assert occupied[-1, -1, -1, -1] and occupied[0, 0, 0, 0] and occupied.sum() == 2


@pytest.mark.parametrize("column", range(4))
@pytest.mark.parametrize("side", ["below", "above"])
def test_a_point_out_of_bounds_in_any_component_counts_in_no_subset(column, side):
    spec = PAPER_BINS[column]
    acc = CoverageAccumulator()
    bad = one_point(r=0.2, theta=-177.0, s=1.05, psi=-177.0)  # bin 0 everywhere
    bad[0, column] = spec.low - 0.01 if side == "below" else spec.high + 0.01
    acc.update(np.concatenate([one_point(), bad]), np.array([0, 0]))  # one_point() is in other bins
    single = CoverageAccumulator()
    single.update(one_point(), np.array([0]))
    assert acc.dcs_table() == single.dcs_table()
    by_component = {c: int(c == COMPONENTS[column]) for c in COMPONENTS}
    assert acc.points() == {
        "seen": 2,
        "kept": 1,
        "out_of_bounds": 1,
        "missing": 0,
        "out_of_bounds_by_component": by_component,
    }


def test_nan_points_are_excluded_and_counted_as_missing():
    acc = CoverageAccumulator()
    points = np.concatenate([one_point(), one_point(r=np.nan, s=5.0), np.full((3, 4), np.nan)])
    acc.update(points, np.zeros(5, dtype=np.int32))
    assert acc.occupied().sum() == 1
    assert acc.points()["missing"] == 4 and acc.points()["out_of_bounds"] == 0


def test_dcs_table_is_in_table_two_order():
    assert len(PAPER_SUBSETS) == 15 == len(set(PAPER_SUBSETS))
    assert {frozenset(s) for s in PAPER_SUBSETS} == {
        frozenset(c) for k in range(1, 5) for c in itertools.combinations(COMPONENTS, k)
    }
    assert [s for s, _ in CoverageAccumulator().dcs_table()] == [
        ("r", "theta", "s", "psi"),
        ("r", "theta", "s"),
        ("theta", "s", "psi"),
        ("r", "s", "psi"),
        ("r", "theta", "psi"),
        ("theta", "s"),
        ("r", "s"),
        ("r", "theta"),
        ("r", "psi"),
        ("theta", "psi"),
        ("s", "psi"),
        ("r",),
        ("theta",),
        ("s",),
        ("psi",),
    ]


def random_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """Points (n, 4) straddling the paper's bounds, some NaN."""
    points = np.column_stack(
        [
            rng.uniform(0.0, 2.5, n),
            rng.uniform(-180, 180, n),
            rng.uniform(0.8, 2.2, n),
            rng.uniform(-180, 180, n),
        ]
    )
    points[rng.random(n) < 0.05, rng.integers(0, 4)] = np.nan
    return points


def test_streaming_equals_an_independent_in_memory_histogram():
    rng = np.random.default_rng(7)
    points = random_points(rng, 200_000)
    # histogramdd has no edge tolerance: leave out the ~1 value that falls within it of an edge
    position = (points - [b.low for b in PAPER_BINS]) / [b.width for b in PAPER_BINS]
    points = points[~(position % 1 > 1 - 1e-5).any(axis=1)]
    acc = CoverageAccumulator()
    for chunk in np.array_split(np.arange(len(points)), 7):
        acc.update(points[chunk], chunk % 50)
    clean = points[~np.isnan(points).any(axis=1)]
    hist, _ = np.histogramdd(clean, bins=[b.edges for b in PAPER_BINS])
    for subset, percent in acc.dcs_table():
        others = tuple(i for i, c in enumerate(COMPONENTS) if c not in subset)
        expected = hist.sum(axis=others) if others else hist
        assert percent == pytest.approx(100.0 * (expected > 0).mean(), abs=1e-12), subset


# ---------------------------------------------------------------- curve, merge, checkpoints


def test_curve_is_monotone_and_equals_recomputation_with_only_small_ids():
    rng = np.random.default_rng(3)
    points, ids = random_points(rng, 30_000), rng.integers(0, 12, 30_000)
    acc = CoverageAccumulator()
    acc.update(points, ids)
    counts = list(range(0, 15))
    curve = acc.curve(counts)
    assert [s for s, _ in curve] == counts
    values = [v for _, v in curve]
    assert values == sorted(values) and values[0] == 0.0 and values[-1] == acc.dcs()
    for s, value in curve:
        fresh = CoverageAccumulator()
        fresh.update(points[ids < s], ids[ids < s])
        assert value == fresh.dcs() == acc.dcs(below=s)
        assert acc.dcs_table(below=s) == fresh.dcs_table()
    theta_curve = acc.curve([1, 5], components=("theta",))
    assert [v for _, v in theta_curve] == [acc.dcs(("theta",), below=1), acc.dcs(("theta",), below=5)]


SMALL_BINS = (
    BinSpec("r", 0.0, 1.0, 0.25),
    BinSpec("theta", -180.0, 180.0, 120.0),
    BinSpec("s", 1.0, 2.0, 0.5),
    BinSpec("psi", -180.0, 180.0, 90.0),
)
coordinate = st.one_of(st.floats(-200.0, 200.0), st.floats(-1.0, 2.5), st.just(float("nan")))


@settings(max_examples=60, deadline=None)
@given(
    rows=st.lists(st.tuples(coordinate, coordinate, coordinate, coordinate, st.integers(0, 30)), max_size=60),
    split=st.integers(0, 60),
)
def test_merging_two_halves_equals_one_pass_in_either_order(rows, split):
    points = np.array([row[:4] for row in rows], dtype=np.float64).reshape(-1, 4)
    ids = np.array([row[4] for row in rows], dtype=np.int64)
    whole = CoverageAccumulator(SMALL_BINS)
    whole.update(points, ids)
    first, second = CoverageAccumulator(SMALL_BINS), CoverageAccumulator(SMALL_BINS)
    first.update(points[:split], ids[:split])
    second.update(points[split:], ids[split:])
    backwards = CoverageAccumulator(SMALL_BINS).merge(second).merge(first)
    for merged in (first.merge(second), backwards):
        assert merged.points() == whole.points()
        np.testing.assert_array_equal(merged.min_id, whole.min_id)
        assert merged.dcs_table() == whole.dcs_table()


def test_min_id_keeps_the_smallest_sample_id_per_bin():
    acc = CoverageAccumulator()
    acc.update(np.repeat(one_point(), 3, axis=0), np.array([7, 3, 9]))
    acc.update(one_point(), np.array([5]))
    assert acc.min_id.max(initial=0, where=acc.min_id != NEVER) == 3
    assert acc.curve([3, 4]) == [(3, 0.0), (4, 100.0 / 984_960)]
    with pytest.raises(ValueError):
        acc.min_id[0, 0, 0, 0] = 1  # read-only view


def test_checkpoint_round_trip_and_corrupt_checkpoints():
    rng = np.random.default_rng(1)
    acc = CoverageAccumulator(AUTHORS_BINS)
    acc.update(random_points(rng, 5_000), rng.integers(0, 50, 5_000))
    arrays = acc.to_arrays()
    back = CoverageAccumulator.from_arrays(arrays)
    assert back.bins == AUTHORS_BINS and back.points() == acc.points()
    np.testing.assert_array_equal(back.min_id, acc.min_id)
    assert back.curve([1, 10, 50]) == acc.curve([1, 10, 50])
    with pytest.raises(ValueError, match="lacks"):
        CoverageAccumulator.from_arrays({k: v for k, v in arrays.items() if k != "counts"})
    with pytest.raises(ValueError, match="min_id"):
        CoverageAccumulator.from_arrays({**arrays, "min_id": arrays["min_id"][:-1]})
    with pytest.raises(ValueError):
        CoverageAccumulator.from_arrays({**arrays, "bin_names": np.array(["r", "theta", "speed", "psi"])})


def test_bad_inputs_raise_value_errors():
    acc = CoverageAccumulator()
    with pytest.raises(ValueError, match=r"\(P, 4\)"):
        acc.update(np.zeros((3, 3)), np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="sample_id"):
        acc.update(np.zeros((3, 4)), np.zeros(2, dtype=int))
    with pytest.raises(ValueError, match="integers"):
        acc.update(np.zeros((3, 4)), np.zeros(3))
    with pytest.raises(ValueError, match="lie in"):
        acc.update(np.zeros((1, 4)), np.array([-1]))
    with pytest.raises(ValueError, match="components"):
        acc.dcs(("r", "speed"))
    with pytest.raises(ValueError, match="sample counts"):
        acc.curve([-1])
    with pytest.raises(ValueError, match="merge"):
        acc.merge(CoverageAccumulator(AUTHORS_BINS))
    with pytest.raises(ValueError, match="named"):
        CoverageAccumulator((S, R, THETA, PSI))
    acc.update(np.zeros((0, 4)), np.zeros(0))  # an empty chunk is fine
    assert acc.points()["seen"] == 0


# ---------------------------------------------------------------- components


def test_obstacle_straight_ahead():
    r, theta, s, psi = obstacle_components(np.zeros(3), np.array([2.0, 0.0]), np.array([1.5, 0.0]), 0.5)
    assert (float(r), float(theta), float(s), float(psi)) == pytest.approx((1.5, 0.0, 1.5, 0.0))


def test_obstacle_on_the_left_moving_toward_the_robot():
    r, theta, s, psi = obstacle_components(np.zeros(3), np.array([0.0, 2.0]), np.array([0.0, -1.0]), 0.5)
    assert (float(r), float(theta), float(s), float(psi)) == pytest.approx((1.5, 90.0, 1.0, -90.0))


def test_robot_yawed_by_ninety_degrees():
    pose = np.array([1.0, 1.0, np.pi / 2])  # at (1, 1) facing +y
    pos = np.array([[1.0, 3.0], [3.0, 1.0], [-1.0, 1.0]])  # ahead, to the right, to the left
    vel = np.array([[0.0, -1.0], [0.0, 1.0], [1.0, 1.0]])  # toward the robot, the robot's way, ahead-right
    r, theta, s, psi = obstacle_components(pose, pos, vel, np.array([0.5, 0.25, 0.0]))
    np.testing.assert_allclose(r, [1.5, 1.75, 2.0])
    np.testing.assert_allclose(theta, [0.0, -90.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(psi, [180.0, 0.0, -45.0], atol=1e-12)
    np.testing.assert_allclose(s, [1.0, 1.0, np.sqrt(2)])


def test_angles_are_in_the_half_open_interval_and_speed_is_the_norm():
    _, theta, s, psi = obstacle_components(
        np.zeros(3), np.array([[-2.0, -0.0], [-2.0, 0.0]]), np.array([[-3.0, -0.0], [3.0, 4.0]]), 0.5
    )
    np.testing.assert_array_equal(theta, [180.0, 180.0])
    np.testing.assert_allclose(psi, [180.0, np.degrees(np.arctan2(4, 3))])
    np.testing.assert_allclose(s, [3.0, 5.0])


def test_components_broadcast_over_the_dataset_arrays():
    rng = np.random.default_rng(0)
    n, k, t = 3, 4, 5
    pose, pos, vel = rng.normal(size=(n, t, 3)), rng.normal(size=(n, k, t, 2)), rng.normal(size=(n, k, t, 2))
    radius = rng.uniform(0.2, 0.5, size=(n, k))
    pos[0, 1] = np.nan  # an empty slot
    out = obstacle_components(pose[:, None], pos, vel, radius[..., None])
    assert all(a.shape == (n, k, t) for a in out)
    assert np.isnan(out[0][0, 1]).all() and np.isnan(out[1][0, 1]).all()
    one = obstacle_components(pose[2, 3], pos[2, 1, 3], vel[2, 1, 3], radius[2, 1])
    np.testing.assert_allclose([a[2, 1, 3] for a in out], [float(a) for a in one])
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        obstacle_components(pose[..., :2], pos, vel, radius)
    with pytest.raises(ValueError, match="broadcast"):
        obstacle_components(pose, pos, vel, radius[..., None])


# ---------------------------------------------------------------- two-obstacle coverage


def test_pair_components_picks_the_two_nearest_present_obstacles():
    nan = [np.nan] * 4
    steps = np.array(
        [
            [[1.0, 10.0, 1.5, 0.0], [0.5, -20.0, 1.5, 0.0], [1.8, 30.0, 1.5, 0.0]],  # three: nearest two
            [[1.0, 10.0, 1.5, 0.0], nan, nan],  # one obstacle only
            [nan, [0.7, 5.0, 1.2, 0.0], [0.7, 6.0, 1.2, 0.0]],  # a tie: lower slot first
        ]
    )
    pairs = pair_components(steps)
    np.testing.assert_array_equal(pairs[0], [0.5, -20.0, 1.0, 10.0])
    assert np.isnan(pairs[1]).all()
    np.testing.assert_array_equal(pairs[2], [0.7, 5.0, 0.7, 6.0])
    assert pair_components(steps[:, :1]).shape == (3, 4) and np.isnan(pair_components(steps[:, :1])).all()
    with pytest.raises(ValueError, match="K, 4"):
        pair_components(steps[..., :2])


def test_one_obstacle_at_a_time_scores_zero_on_the_pair_grid():
    rng = np.random.default_rng(5)
    steps = np.full((1000, 3, 4), np.nan)
    steps[np.arange(1000), rng.integers(0, 3, 1000)] = random_points(rng, 1000)  # one slot filled per step
    acc = PairCoverageAccumulator()
    acc.update(pair_components(steps), np.zeros(1000, dtype=int))
    assert acc.dcs() == 0.0 and acc.points()["missing"] == 1000


def test_pair_grid_counts_reachable_bins_and_swaps_far_first_pairs():
    acc = PairCoverageAccumulator()
    near_far = [(a, b) for a in centres(R) for b in centres(R) if a <= b]
    pairs = grid_points(np.arange(len(near_far)), centres(THETA), centres(THETA))
    index = pairs[:, 0].astype(int)
    near, far = np.array(near_far).T
    points = np.column_stack([near[index], pairs[:, 1], far[index], pairs[:, 2]])
    half = len(points) // 2
    points[:half] = points[:half][:, [2, 3, 0, 1]]  # given far-first: swapped back by update
    acc.update(points, np.zeros(len(points), dtype=int))
    assert len(points) == 190 * 72 * 72 == 984_960
    assert acc.dcs() == 100.0 and acc.curve([0, 1]) == [(0, 0.0), (1, 100.0)]
    assert [b.name for b in pair_bins()] == ["r1", "theta1", "r2", "theta2"]
    with pytest.raises(ValueError, match="share"):
        PairCoverageAccumulator(
            (
                BinSpec("r1", 0.15, 2.0, 0.1),
                BinSpec("theta1", -180, 180, 5),
                BinSpec("r2", 0.15, 3.0, 0.1),
                BinSpec("theta2", -180, 180, 5),
            )
        )
    restored = PairCoverageAccumulator.from_arrays(acc.to_arrays())
    assert restored.dcs() == 100.0


# ---------------------------------------------------------------- the authors'-frame diagnostic


def test_shift_bearings_turns_theta_and_psi_by_the_yaw_and_wraps():
    comps = np.array([[1.0, 170.0, 1.5, -170.0], [0.5, 0.0, 1.2, 180.0], [0.3, np.nan, 1.0, 90.0]])
    out = shift_bearings(comps, np.array([-20.0, 180.0, 90.0]))
    np.testing.assert_allclose(out[0], [1.0, -170.0, 1.5, -150.0])  # 190 wraps to -170
    np.testing.assert_allclose(out[1], [0.5, 180.0, 1.2, 0.0])  # -180 is written 180
    assert np.isnan(out[2, 1]) and out[2, 3] == 0.0 and out[2, 0] == 0.3 and out[2, 2] == 1.0
    assert np.array_equal(comps[0], [1.0, 170.0, 1.5, -170.0])  # the input is not changed
    angles = shift_bearings(random_points(np.random.default_rng(2), 1000), 123.4)[:, [1, 3]]
    assert ((angles > -180) & (angles <= 180)).all()
    with pytest.raises(ValueError, match="4"):
        shift_bearings(comps[:, :3], 0.0)


def test_shifted_bearings_are_the_bearings_seen_with_the_world_yaw_added():
    """theta' = atan2 of the window-frame offset minus (base yaw + plan yaw): the robot's world heading."""
    rng = np.random.default_rng(3)
    pose, pos, vel = rng.normal(size=(50, 3)), rng.normal(size=(50, 2)) * 2, rng.normal(size=(50, 2))
    base = 37.0
    shifted = shift_bearings(np.stack(obstacle_components(pose, pos, vel, 0.5), axis=-1), base)
    world = pose.copy()
    world[:, 2] += np.radians(base)
    np.testing.assert_allclose(
        shifted, np.stack(obstacle_components(world, pos, vel, 0.5), axis=-1), atol=1e-9
    )


# ---------------------------------------------------------------- coverage-guided choice


def sets_of(*bins: list[int]) -> BinSets:
    offsets = np.cumsum([0] + [len(b) for b in bins])
    return BinSets(offsets.astype(np.int64), np.concatenate([np.array(b, np.int32) for b in bins]))


def new_bins(sets: BinSets, covered: np.ndarray, chosen) -> int:
    union = sets.union(chosen)
    return int((~covered[union]).sum())


def test_greedy_choice_picks_the_most_new_bins_first_ties_to_the_lowest():
    sets = sets_of([1, 2], [1, 2], [3, 4, 5], [9])
    covered = np.zeros(10, bool)
    assert greedy_choice(sets, covered, 2).tolist() == [2, 0]
    assert greedy_choice(sets, covered, 4).tolist() == [2, 0, 3, 1]
    covered[[3, 4, 5]] = True  # what earlier windows cover does not count again
    assert greedy_choice(sets, covered, 2).tolist() == [0, 3]
    assert covered.sum() == 3  # not changed
    with pytest.raises(ValueError, match="count"):
        greedy_choice(sets, covered, 5)


def test_greedy_choice_never_covers_fewer_new_bins_than_the_first_candidates():
    """Greedy alone loses to the first two here: it takes the six bins 1 ... 6 first, then at most 3 more
    (9), while candidates 0 and 1 together hold 10; the choice falls back to them, and on random pools
    it is never worse than the first candidates."""
    trap = sets_of([1, 2, 3, 5, 7], [4, 6, 8, 10, 12], [1, 2, 3, 4, 5, 6])
    covered = np.zeros(13, bool)
    assert new_bins(trap, covered, [2, 1]) == 9 < new_bins(trap, covered, [0, 1]) == 10
    assert greedy_choice(trap, covered, 2).tolist() == [0, 1]
    rng = np.random.default_rng(7)
    for _ in range(200):
        n, count = int(rng.integers(2, 12)), int(rng.integers(1, 6))
        count = min(count, n)
        sets = sets_of(*[sorted(set(rng.integers(0, 40, rng.integers(0, 8)).tolist())) for _ in range(n)])
        covered = rng.random(40) < 0.3
        chosen = greedy_choice(sets, covered, count)
        assert len(set(chosen.tolist())) == count
        assert new_bins(sets, covered, chosen) >= new_bins(sets, covered, range(count))


def test_candidate_bins_are_the_coverage_bins_of_each_candidate():
    rng = np.random.default_rng(4)
    steps = 47
    poses = np.zeros((steps, 3))
    poses[:, 0] = np.linspace(0, 4.6, steps)
    positions = rng.uniform(-2.5, 5.0, size=(5, 2, steps, 2))
    velocities = rng.uniform(-2.0, 2.0, size=(5, 2, steps, 2))
    positions[3] = 100.0  # a candidate never in range hits no bin
    sets = candidate_bins(poses, positions, velocities, 0.5)
    assert len(sets) == 5 and len(sets[3]) == 0
    for c in range(5):
        points = np.stack(obstacle_components(poses, positions[c], velocities[c], 0.5), axis=-1).reshape(
            -1, 4
        )
        binned = flat_bins(points, PAPER_BINS)
        np.testing.assert_array_equal(sets[c], np.unique(binned.flat[binned.kept]))
    with pytest.raises(ValueError, match="poses"):
        candidate_bins(poses[:-1], positions, velocities, 0.5)
