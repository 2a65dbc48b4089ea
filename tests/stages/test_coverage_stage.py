"""Stage ``coverage`` on constructed datasets with known answers, written with the format's writer:
the geometry (robot frame, radius), the streaming pass, the curve and the separation of random obstacles."""

from __future__ import annotations

import json
import math
import shutil
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr
from rich.console import Console

from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.config.report import ReportConfig
from lfhcp_data.dataset.format import BEAMS, CRITICAL, EMPTY, MAX_RANGE_MM, RANDOM, SAMPLES_SCHEMA, STEPS
from lfhcp_data.dataset.info import DcsSummary
from lfhcp_data.dataset.writer import create_dataset, write_samples, write_shard
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.coverage import (
    AUTHORS_BINS,
    COMPONENTS,
    PAPER_BINS,
    PAPER_SUBSETS,
    CoverageAccumulator,
    obstacle_components,
    shift_bearings,
)
from lfhcp_data.layout import COVERAGE_DOCUMENT, COVERAGE_TABLE, FILTER_DRAWS, WINDOW_ARRAYS
from lfhcp_data.stages.base import StageContext
from lfhcp_data.stages.coverage.authors import window_yaw_deg
from lfhcp_data.stages.coverage.document import PAPER_TABLE_II, headline, load_coverage
from lfhcp_data.stages.coverage.grids import CoverageTask, Grids, GridSpec, task_grids
from lfhcp_data.stages.coverage.stage import CoverageStage
from lfhcp_data.stages.coverage.stream import dataset_coverage, open_source, stream_grids, summarize
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.report import coverage_section
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec, write_synthetic
from tests.factories import NO_CODE

RADIUS = 0.5


def centres(spec) -> np.ndarray:
    """The middle of every bin of a BinSpec: (n_bins,)."""
    return (spec.edges[:-1] + spec.edges[1:]) / 2


def write_points(
    folder: Path,
    points: np.ndarray,
    kinds: np.ndarray | None = None,
    slots: int = 27,
    sample_of=lambda s: s % 50,
    shard: int = 256,
    seed: int = 0,
) -> Path:
    """A v1 dataset whose obstacle-steps have exactly the components ``points`` (P, 4) r, theta, s, psi.

    Points fill (sequence, slot, step) in C order; the last slot's unused steps repeat its first
    point, a sequence's unused slots are empty. Robot poses are random per step, so the frames are
    exercised. kinds (ceil(P / 47),) gives each used slot's kind (default all critical).
    """
    n_slots = -(-len(points) // STEPS)
    last_first = points[(n_slots - 1) * STEPS]
    padded = np.concatenate(
        [points, np.repeat(last_first[None], n_slots * STEPS - len(points), axis=0)]
    ).reshape(n_slots, STEPS, 4)
    n = -(-n_slots // slots)
    pose = np.stack(
        [_poses(np.random.default_rng([seed, i])) for i in range(n)]
    )  # (n, 47, 3), sequence i's from its own seed
    seq, slot = np.divmod(np.arange(n_slots), slots)
    r, theta, s, psi = (padded[..., i] for i in range(4))
    yaw = pose[seq, :, 2]
    bearing, heading = yaw + np.radians(theta), yaw + np.radians(psi)
    obstacles = np.full((n, slots, STEPS, 2), np.nan)
    velocity = np.full((n, slots, STEPS, 2), np.nan)
    obstacles[seq, slot] = pose[seq, :, :2] + (r + RADIUS)[..., None] * np.stack(
        [np.cos(bearing), np.sin(bearing)], -1
    )
    velocity[seq, slot] = s[..., None] * np.stack([np.cos(heading), np.sin(heading)], -1)
    kind = np.full((n, slots), EMPTY, np.int8)
    kind[seq, slot] = CRITICAL if kinds is None else kinds
    radius = np.where(kind != EMPTY, RADIUS, np.nan)
    zarr_path = folder / "dataset.zarr"
    layout = create_dataset(zarr_path, n, slots, rows_per_chunk=min(32, shard), rows_per_shard=shard)
    for i in range(layout.n_shards):
        a, b = layout.shard_rows(i)
        write_shard(
            zarr_path,
            i,
            {
                "scans": np.full((b - a, STEPS, BEAMS), MAX_RANGE_MM, np.uint16),
                "pose": pose[a:b],
                "cmd": np.zeros((b - a, STEPS, 2)),
                "goal": np.zeros((b - a, STEPS, 2)),
                "obstacles": obstacles[a:b],
                "obstacle_velocity": velocity[a:b],
                "obstacle_kind": kind[a:b],
                "obstacle_radius": radius[a:b],
            },
        )
    ids = np.arange(n)
    write_samples(
        folder / "samples.parquet",
        pa.table(
            {
                "sequence_id": ids,
                "window_id": ids // 50,
                "sample_id": np.array([sample_of(i) for i in ids]),
                "kind": ["critical"] * n,
                "n_critical": (kind == CRITICAL).sum(1),
                "n_random": (kind == RANDOM).sum(1),
                "seed": np.zeros(n, np.uint64),
                "recording": np.zeros(n, np.int32),
                "base_step": ids,
            }
        ).cast(SAMPLES_SCHEMA),
    )
    return folder


def _poses(rng: np.random.Generator) -> np.ndarray:
    """(47, 3) random robot x, y in [-3, 3] m and yaw in [-pi, pi)."""
    return np.column_stack([rng.uniform(-3, 3, (STEPS, 2)), rng.uniform(-np.pi, np.pi, STEPS)])


def grid_points(*axes: np.ndarray) -> np.ndarray:
    """Every combination of the given values per component: (prod of lengths, len(axes))."""
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


@pytest.fixture(scope="module")
def every_bin(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One obstacle-step at the centre of each of the 984,960 joint bins, plus one out of bounds in r."""
    points = grid_points(*(centres(b) for b in PAPER_BINS))
    points = np.concatenate([points, [[2.5, 0.0, 1.5, 0.0]]])
    return write_points(tmp_path_factory.mktemp("every_bin"), points, shard=512)


def test_one_point_per_joint_bin_gives_100_percent(every_bin: Path):
    doc = dataset_coverage(str(every_bin), CoverageConfig(authors_grid=False, pairs=False))
    assert [s.components for s in doc.subsets] == [list(s) for s in PAPER_SUBSETS]
    assert all(s.dcs == 100.0 for s in doc.subsets)
    assert doc.joint_bins == 984_960
    assert doc.points["kept"] == 984_960 + 18  # the last slot's padding repeats its first point
    assert doc.points["out_of_bounds"] == 1 and doc.points["out_of_bounds_by_component"] == {
        "r": 1,
        "theta": 0,
        "s": 0,
        "psi": 0,
    }


def test_half_the_theta_bins_gives_50_percent_for_theta(tmp_path: Path):
    r, theta, s, psi = (centres(b) for b in PAPER_BINS)
    points = grid_points(r[:1], theta[::2], s[:1], psi[:1])  # 36 of 72 theta bins, one bin of the others
    doc = dataset_coverage(str(write_points(tmp_path, points)), CoverageConfig())
    table = {tuple(x.components): x.dcs for x in doc.subsets}
    assert table[("theta",)] == 50.0
    assert (
        table[("r",)] == pytest.approx(100 / 19)
        and table[("s",)] == 10.0
        and table[("psi",)] == pytest.approx(100 / 72)
    )
    assert table[("r", "theta", "s", "psi")] == pytest.approx(100 * 36 / 984_960)
    assert doc.curve[-1].samples == 1  # one sequence: S2 = 1


def test_out_of_bounds_points_are_excluded(tmp_path: Path):
    inside = [1.0, 12.5, 1.55, -22.5]  # bin centres: float32 storage never moves them across an edge
    outside = [
        [2.6, 12.5, 1.55, -22.5],
        [0.1, 12.5, 1.55, -22.5],
        [1.0, 12.5, 0.5, -22.5],
        [1.0, 12.5, 2.5, -22.5],
    ]
    points = np.array([inside] * STEPS + [p for p in outside for _ in range(STEPS)])
    doc = dataset_coverage(str(write_points(tmp_path, points)), CoverageConfig())
    assert doc.points["kept"] == STEPS and doc.points["out_of_bounds"] == 4 * STEPS
    assert doc.points["out_of_bounds_by_component"] == {"r": 2 * STEPS, "theta": 0, "s": 2 * STEPS, "psi": 0}
    assert doc.dcs() == pytest.approx(100 / 984_960)


def test_pairs_score_only_steps_with_two_critical_obstacles(tmp_path: Path):
    one = [1.0, 12.5, 1.55, 2.5]
    single = dataset_coverage(
        str(write_points(tmp_path / "single", np.array([one] * STEPS * 3), slots=1)), CoverageConfig()
    )
    assert single.pairs.dcs == 0.0 and single.pairs.points["seen"] == 0
    two = np.array([one] * STEPS + [[0.5, -87.5, 1.55, 2.5]] * STEPS)  # two slots of one sequence
    double = dataset_coverage(str(write_points(tmp_path / "double", two, slots=2)), CoverageConfig())
    assert double.pairs.points["kept"] == STEPS
    assert double.pairs.dcs == pytest.approx(100 / double.pairs.reachable_bins)
    assert double.pairs.reachable_bins == 19 * 20 // 2 * 72 * 72


# ---------------------------------------------------------------- streaming


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """96 sequences (8 windows x 12 samples, S2 = 12) of the format's synthetic generator, in 4 shards of 24."""
    folder = tmp_path_factory.mktemp("synthetic")
    write_synthetic(
        folder, SyntheticSpec(windows=8, samples_per_window=12, seed=3), rows_per_chunk=6, rows_per_shard=24
    )
    return folder


def in_memory(folder: Path, kind_wanted: int = CRITICAL) -> CoverageAccumulator:
    """The reference: every array read whole, one update with every obstacle-step of the wanted kind."""
    group = zarr.open_group(str(folder / "dataset.zarr"), mode="r")
    pose, pos, vel, kind, radius = (
        group[n][:] for n in ("pose", "obstacles", "obstacle_velocity", "obstacle_kind", "obstacle_radius")
    )
    ids = pq.read_table(folder / "samples.parquet").column("sample_id").to_numpy()
    parts = obstacle_components(pose[:, None], pos, vel, radius[..., None])  # 4 x (n, K, T)
    points = np.stack(parts, axis=-1)[kind == kind_wanted]  # (U, T, 4)
    acc = CoverageAccumulator()
    acc.update(
        points.reshape(-1, 4),
        np.broadcast_to(ids[:, None, None], kind.shape + (STEPS,))[kind == kind_wanted].reshape(-1),
    )
    return acc


@pytest.mark.parametrize("per_task", [None, 5, 1000])
def test_streaming_equals_in_memory(synthetic: Path, per_task):
    grids = stream_grids(open_source(str(synthetic)), CoverageConfig(sequences_per_task=per_task))
    reference = in_memory(synthetic)
    np.testing.assert_array_equal(grids.critical.min_id, reference.min_id)
    assert grids.critical.points() == reference.points()
    np.testing.assert_array_equal(grids.random.min_id, in_memory(synthetic, RANDOM).min_id)


def test_streaming_is_independent_of_workers_and_order(synthetic: Path):
    config = CoverageConfig(sequences_per_task=7)
    source = open_source(str(synthetic))
    serial = summarize(stream_grids(source, config), source, config)
    assert summarize(stream_grids(source, config, workers=2), source, config) == serial
    spec = GridSpec.of(config)
    tasks = [
        CoverageTask(
            source.url, source.layout, a, min(a + 7, source.n_sequences), source.sample_id[a : a + 7], spec
        )
        for a in range(0, source.n_sequences, 7)
    ]
    backwards = spec.empty()
    for task in reversed(tasks):
        backwards.merge(Grids.from_arrays(task_grids(task)))
    assert summarize(backwards, source, config) == serial


def test_curve_is_monotone_in_samples_and_ends_at_the_headline(synthetic: Path):
    doc = dataset_coverage(str(synthetic), CoverageConfig(curve_samples=[1, 2, 3, 5, 8, 50]))
    assert [p.samples for p in doc.curve] == [1, 2, 3, 5, 8, 12]  # counts above S2 = 12 give way to S2
    values = [p.dcs for p in doc.curve]
    assert values == sorted(values) and values[0] > 0
    assert values[-1] == doc.dcs()
    assert [p.samples for p in doc.pairs.curve] == [1, 2, 3, 5, 8, 12]


def test_random_obstacles_never_change_the_headline(tmp_path: Path):
    r, theta, s, psi = (centres(b) for b in PAPER_BINS)
    critical = grid_points(r[::3], theta[::5], s[:2], psi[::7])
    n_slots = -(-len(critical) // STEPS)
    extra = grid_points(r, theta, s[5:], psi[::2])[
        : 30 * STEPS
    ]  # 30 slots of random obstacles elsewhere in the grid
    kinds = np.array([CRITICAL] * n_slots + [RANDOM] * 30)
    padded = np.concatenate([critical, np.repeat(critical[:1], n_slots * STEPS - len(critical), axis=0)])
    two = lambda s: s % 2  # S2 = 2 in both, though the random slots add a sequence  # noqa: E731
    with_random = dataset_coverage(
        str(write_points(tmp_path / "with", np.concatenate([padded, extra]), kinds, sample_of=two)),
        CoverageConfig(),
    )
    without = dataset_coverage(
        str(write_points(tmp_path / "without", padded, sample_of=two)), CoverageConfig()
    )
    assert (
        with_random.subsets == without.subsets
        and with_random.curve == without.curve
        and with_random.points == without.points
    )
    assert with_random.pairs == without.pairs and with_random.authors_grid == without.authors_grid
    assert with_random.random.points["seen"] == 30 * STEPS and without.random.points["seen"] == 0
    assert with_random.random.subsets[0].dcs > 0 and with_random.obstacles == {
        "critical": n_slots,
        "random": 30,
    }


# ---------------------------------------------------------------- the stage and its files


WORLD_YAW = np.array(
    [10.0, 50.0, -120.0, 170.0, 95.0, -30.0, 0.0, 135.0]
)  # deg, the synthetic dataset's 8 windows


def stage_run(tmp_path: Path, synthetic: Path, accepted: np.ndarray, config: CoverageConfig | None = None):
    """The coverage stage on a run whose render folder is ``synthetic``, whose windows' base poses have
    WORLD_YAW and whose filter accepted ``accepted`` (8,) bool; returns (stage result, output folder)."""
    run = RunDir(tmp_path)
    shutil.copytree(synthetic, run.stage_dir("render"))  # a copy: readers refuse a linked folder
    half = np.radians(WORLD_YAW) / 2
    ori = np.zeros((8, 233, 4), np.float32)
    ori[:, :, 2], ori[:, :, 3] = np.sin(half)[:, None], np.cos(half)[:, None]  # x y z w: a turn about z
    group = zarr.open_group(str(run.stage_dir("window") / WINDOW_ARRAYS), mode="w")
    group.create_array("odom_ori", data=ori)
    run.stage_dir("filter").mkdir()
    pq.write_table(
        pa.table({"window_id": np.arange(8), "sample": np.zeros(8, np.int32), "accepted": accepted}),
        run.stage_dir("filter") / FILTER_DRAWS,
    )
    manifests = {
        name: StageManifest(
            stage=name,
            code=NO_CODE,
            fingerprint=c * 64,
            config={},
            inputs={},
            outputs=[],
            wall_time_s=0.0,
            package_version="test",
            created_at=datetime.now(UTC),
        )
        for name, c in (("window", "c"), ("filter", "d"), ("render", "a"))
    }
    out = run.begin("coverage", "b" * 64)
    return CoverageStage().run(
        StageContext(run, out, config or CoverageConfig(), manifests, RunOptions(console=Console(quiet=True)))
    ), out


def test_stage_writes_coverage_json_and_parquet(synthetic: Path, tmp_path: Path):
    result, out = stage_run(tmp_path, synthetic, np.ones(8, bool))
    document = json.loads((out / COVERAGE_DOCUMENT).read_text())
    assert list(document)[:3] == ["subsets", "curve", "points"]
    assert [s["components"] for s in document["subsets"]] == [list(s) for s in PAPER_SUBSETS]
    assert document["subsets"][0]["components"] == list(COMPONENTS) and set(document["subsets"][0]) == {
        "components",
        "dcs",
    }
    assert all(set(p) == {"samples", "dcs"} for p in document["curve"])
    assert {"random", "pairs", "authors_grid", "authors_frame", "bins", "samples_per_window"} <= set(document)
    assert DcsSummary.model_validate(
        {"dcs": document["subsets"][0]["dcs"], "subsets": document["subsets"], "curve": document["curve"]}
    )
    table = pq.read_table(out / COVERAGE_TABLE)
    assert table.num_rows == 15 and table.column("components").to_pylist()[0] == "r,theta,s,psi"
    assert (
        table.column("paper_dcs").to_pylist() == [None] * 15
    )  # S2 = 12: nothing is computed the paper's way
    assert table.column("authors_frame_dcs").to_pylist()[0] == document["authors_frame"]["subsets"][0]["dcs"]
    bins = table.column("joint_bins").to_pylist()
    assert bins[0] == 984_960 and bins[-1] == 72 and math.prod(b.n_bins for b in PAPER_BINS) == bins[0]
    assert table.column("occupied_bins").to_pylist()[0] == round(
        document["subsets"][0]["dcs"] * 984_960 / 100
    )
    assert result.counts["dcs"] == document["subsets"][0]["dcs"] and result.extra == {
        "samples_per_window": 12
    }
    assert result.counts["dcs_authors_frame"] == document["authors_frame"]["subsets"][0]["dcs"]
    approach = document["approach"]  # every critical obstacle-step scored once, the closing ones kept
    assert approach["joint_bins"] == 19 * 72 * 16 and 0 < approach["dcs"] <= 100
    assert approach["points"]["seen"] == 47 * document["obstacles"]["critical"]
    assert 0 < approach["points"]["kept"] < approach["points"]["seen"]  # some step moves apart
    assert [p["dcs"] for p in approach["curve"]] == sorted(p["dcs"] for p in approach["curve"])
    assert approach["curve"][-1]["dcs"] == approach["dcs"]


def test_the_authors_frame_turns_every_4th_accepted_windows_bearings_by_its_world_yaw(
    synthetic: Path, tmp_path: Path
):
    accepted = np.array([True, False, True, True, True, False, True, True])  # ranks 0 and 4: windows 0 and 6
    np.testing.assert_array_equal(
        np.isfinite(window_yaw_deg_of(tmp_path / "probe", synthetic, accepted)), [1, 0, 0, 0, 0, 0, 1, 0]
    )
    _, out = stage_run(tmp_path / "run", synthetic, accepted)
    frame = json.loads((out / COVERAGE_DOCUMENT).read_text())["authors_frame"]
    group = zarr.open_group(str(synthetic / "dataset.zarr"), mode="r")
    pose, pos, vel, kind, radius = (
        group[n][:] for n in ("pose", "obstacles", "obstacle_velocity", "obstacle_kind", "obstacle_radius")
    )
    samples = pq.read_table(synthetic / "samples.parquet")
    window, ids = samples.column("window_id").to_numpy(), samples.column("sample_id").to_numpy()
    comps = np.stack(obstacle_components(pose[:, None], pos, vel, radius[..., None]), axis=-1)  # (n, K, T, 4)
    reference = CoverageAccumulator(AUTHORS_BINS)
    for w in (0, 6):
        rows = (window == w)[:, None] & (kind == CRITICAL)
        turned = shift_bearings(comps[rows], WORLD_YAW[w])
        reference.update(
            turned.reshape(-1, 4), np.repeat(np.broadcast_to(ids[:, None], kind.shape)[rows], STEPS)
        )
    assert [s["dcs"] for s in frame["subsets"]] == [d for _, d in reference.dcs_table()]
    assert frame["windows"] == 2 and frame["sequences"] == 24 and frame["samples_below"] == 50
    assert (
        frame["differs"] == "S2 = 12 (the paper's 50)"
        and all(s["paper"] is None for s in frame["subsets"])
        and frame["paper_curve"] is None
    )
    assert "diagnostic" in frame["label"] and "[0, 1]" in frame["paper_note"]
    assert [p["samples"] for p in frame["curve"]] == [1, 2, 5, 10, 12]


def window_yaw_deg_of(root: Path, synthetic: Path, accepted: np.ndarray) -> np.ndarray:
    stage_run(root, synthetic, accepted)
    return window_yaw_deg(RunDir(root).stage_dir("window"), RunDir(root).stage_dir("filter"))


def test_the_paper_is_quoted_only_beside_the_diagnostic_computed_its_way(tmp_path: Path):
    folder = tmp_path / "fifty"
    write_synthetic(
        folder, SyntheticSpec(windows=8, samples_per_window=50, seed=4), rows_per_chunk=50, rows_per_shard=200
    )
    _, out = stage_run(tmp_path / "run", folder, np.ones(8, bool))
    doc = json.loads((out / COVERAGE_DOCUMENT).read_text())
    frame = doc["authors_frame"]
    assert frame["differs"] is None
    assert [s["paper"] for s in frame["subsets"]] == [
        PAPER_TABLE_II[tuple(s["components"])][0] for s in frame["subsets"]
    ]
    assert [p["samples"] for p in frame["paper_curve"]] == [10, 20, 50, 100] and frame["paper_curve"][2][
        "dcs"
    ] == 62.21
    assert (
        all(r["paper"] is None for r in doc["authors_grid"]["subsets"])
        and doc["authors_grid"]["paper_curve"] is None
    )
    assert pq.read_table(out / COVERAGE_TABLE).column("paper_dcs").to_pylist()[0] == 62.21
    columns = dict(load_coverage(out / COVERAGE_DOCUMENT).comparison_columns())
    assert list(columns) == [
        "authors' grid, robot frame",
        "authors' frame, diagnostic",
        "paper LfH-CP",
        "paper Dyna-LfLH, speed [0, 1] m/s",
    ]
    assert columns["paper LfH-CP"][0] == 62.21 and columns["paper Dyna-LfLH, speed [0, 1] m/s"][0] == 11.05
    published = dataset_coverage(str(folder), CoverageConfig())  # a dataset alone has no world yaw
    assert (
        published.authors_frame is None and "window and filter stages" in published.authors_frame_unavailable
    )
    assert [title for title, _ in published.comparison_columns()] == [
        "authors' grid, robot frame"
    ]  # no paper column beside it
    line = headline(published)
    assert "62.21" in line and "authors' frame at S2 = 50" in line and "diagnostic" not in line
    assert (
        dataset_coverage(str(folder), CoverageConfig(authors_frame=False)).authors_frame_unavailable is None
    )


def speeds_dataset(folder: Path) -> Path:
    """101 one-slot sequences (window = id // 50, sample = id % 50) of obstacles at r = 1 m, theta = psi = 0
    whose speeds (m/s) lie below Table I's [1, 2]: window 0 sample 0 moves at 0.05, 0.15, ..., 0.45
    over its steps, window 0 sample 1 and window 1 sample 0 at 0.55, window 2 sample 0 at 0.65, ...,
    0.95; every other sequence is out of bounds (r = 10 m)."""
    points = np.tile([[10.0, 0.0, 0.5, 0.0]], (101 * STEPS, 1))

    def moving(sequence: int, speeds: list[float]) -> None:
        rows = slice(sequence * STEPS, (sequence + 1) * STEPS)
        points[rows] = [1.0, 0.0, 0.0, 0.0]
        points[rows, 2] = np.resize(speeds, STEPS)

    moving(0, [0.05, 0.15, 0.25, 0.35, 0.45])
    moving(1, [0.55])
    moving(50, [0.55])
    moving(100, [0.65, 0.75, 0.85, 0.95])
    return write_points(folder, points, slots=1, shard=128)


def test_the_dyna_lflh_column_scores_every_accepted_windows_first_draw_on_speeds_0_to_1(tmp_path: Path):
    folder = speeds_dataset(tmp_path / "speeds")
    accepted = np.array([True, False, True, True, True, True, True, True])  # window 1 rejected
    dyna = CoverageConfig(authors_column="dyna-lflh")
    _, out = stage_run(tmp_path / "run", folder, accepted, dyna)
    doc = load_coverage(out / COVERAGE_DOCUMENT)
    frame = doc.authors_frame
    assert frame is not None and frame.column == "dyna-lflh"
    # the authors' grid on [0, 1] m/s: 11 bins of 1/11; 0.05 ... 0.45 and 0.65 ... 0.95 fill 9 of them,
    # 0.55 (bin 6) only in window 0's second draw and the rejected window 1, neither scored
    assert (frame.bins["s"].low, frame.bins["s"].high, frame.bins["s"].n_bins) == (0.0, 1.0, 11)
    assert frame.bins["r"] == doc.authors_grid.bins["r"]
    by_subset = {tuple(r.components): r for r in frame.subsets}
    assert by_subset[("s",)].dcs == pytest.approx(9 / 11 * 100)
    assert frame.windows == 2 and frame.sequences == 2 and frame.samples_below == 1
    # the headline stays on Table I's [1, 2] m/s, where none of these speeds falls
    assert doc.dcs(("s",)) == 0.0 and doc.points["kept"] == 0
    # comparable: the paper's Dyna-LfLH column beside it, not LfH-CP's (other speed bounds), no curve
    assert frame.differs is None and frame.comparable and frame.paper_dcs == 11.05
    assert [r.paper_dyna_lflh for r in frame.subsets] == [
        PAPER_TABLE_II[tuple(r.components)][1] for r in frame.subsets
    ]
    assert all(r.paper is None for r in frame.subsets) and frame.paper_curve is None
    assert [title for title, _ in doc.comparison_columns()] == [
        "authors' grid, robot frame",
        "authors' frame, diagnostic, Dyna-LfLH's settings",
        "paper Dyna-LfLH, speed [0, 1] m/s",
    ]
    table = pq.read_table(out / COVERAGE_TABLE)
    assert table.column("paper_dyna_lflh_dcs").to_pylist()[0] == 11.05
    assert table.column("paper_dcs").to_pylist() == [None] * 15
    line = headline(doc)
    assert "Dyna-LfLH 11.05 %" in line and "(paper 11.05 %)" in line and "62.21" not in line
    page = coverage_section(doc, ReportConfig()).body
    assert "against the paper&#x27;s 11.05 %" in page
    assert "paper Dyna-LfLH, speed [0, 1] m/s (%)" in page
    # LfH-CP's recipe on the same run: [1, 2] m/s, every 4th accepted window (0 and 5), S2 = 50
    _, out = stage_run(tmp_path / "lfh", folder, accepted)
    lfh = load_coverage(out / COVERAGE_DOCUMENT).authors_frame
    assert lfh is not None and lfh.column == "lfh-cp" and lfh.bins["s"].low == 1.0
    assert lfh.subsets[0].paper == 62.21 and lfh.windows == 1


def test_the_authors_column_is_dumped_only_when_dyna_lflh():
    paper = load_pipeline("paper").config.coverage
    assert paper.authors_column == "lfh-cp" and "authors_column" not in paper.model_dump(mode="json")
    explicit = load_pipeline("paper", ["coverage.authors_column=lfh-cp"]).config.coverage
    assert explicit.model_dump(mode="json") == paper.model_dump(mode="json")
    dyna = load_pipeline("dyna-lflh").config.coverage
    assert dyna.model_dump(mode="json")["authors_column"] == "dyna-lflh"
    assert CoverageConfig.model_validate(dyna.model_dump(mode="json")) == dyna
    with pytest.raises(InputError, match="authors_column"):
        load_pipeline("paper", ["coverage.authors_column=lflh"])


def test_not_a_dataset_is_an_input_error(tmp_path: Path, synthetic: Path):
    with pytest.raises(InputError, match="not a published lfhcp dataset"):
        open_source(str(tmp_path))
    broken = tmp_path / "broken"
    broken.mkdir()
    shutil.copytree(synthetic / "dataset.zarr", broken / "dataset.zarr")
    pq.write_table(pq.read_table(synthetic / "samples.parquet").slice(0, 10), broken / "samples.parquet")
    with pytest.raises(InputError, match="samples.parquet: rows: 10 rows, but the arrays hold 96 sequences"):
        open_source(str(broken))
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "dataset.zarr").symlink_to(synthetic / "dataset.zarr", target_is_directory=True)
    with pytest.raises(InputError, match="linked/dataset.zarr: file: is a symbolic link"):
        open_source(str(linked))


def test_an_empty_dataset_scores_zero(tmp_path: Path):
    create_dataset(tmp_path / "dataset.zarr", 0, 27)
    write_samples(tmp_path / "samples.parquet", SAMPLES_SCHEMA.empty_table())
    doc = dataset_coverage(str(tmp_path), CoverageConfig())
    assert doc.sequences == 0 and doc.samples_per_window == 0 and doc.curve == []
    assert all(s.dcs == 0.0 for s in doc.subsets) and doc.points["seen"] == 0


@pytest.mark.parametrize(
    "bad",
    [
        {"curve_samples": [5, 2]},
        {"curve_samples": []},
        {"curve_samples": [0, 1]},
        {"r": {"low": 2.0, "high": 0.15, "resolution": 0.1}},
        {"s": {"low": 1, "high": 2, "resolution": 0}},
        {"unknown": 1},
    ],
)
def test_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        CoverageConfig.model_validate(bad)


def test_samples_without_sample_ids_are_an_input_error(tmp_path: Path, synthetic: Path):
    shutil.copytree(synthetic / "dataset.zarr", tmp_path / "dataset.zarr")
    pq.write_table(
        pq.read_table(synthetic / "samples.parquet").drop_columns(["sample_id"]), tmp_path / "samples.parquet"
    )
    with pytest.raises(InputError, match="samples.parquet: schema: columns"):
        open_source(str(tmp_path))
