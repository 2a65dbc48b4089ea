"""The pass over a dataset: open it (a published version or a render folder, path or fsspec URL),
stream its sequences through parallel tasks, and summarise the merged grids as :class:`Coverage`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from rich.console import Console

from ...config.coverage import CoverageConfig
from ...dataset.format import DATASET_JSON, DATASET_ZARR, SAMPLES_FILE, STEPS, check_format
from ...dataset.reader import is_local, open_dataset, open_group, resolve
from ...errors import InputError
from ...kernels.coverage import NEVER, PAPER_BINS, CoverageAccumulator, PairCoverageAccumulator
from ...progress import progress_bar
from ...executors import Executor, LocalExecutor
from .document import PAPER_CURVE, PAPER_TABLE_II, AuthorsGrid, BinsInfo, Coverage, CurvePoint, PairScores, PaperRow, Scores, SubsetDcs
from .grids import CoverageTask, Grids, GridSpec, task_grids


@dataclass(frozen=True)
class Source:
    """A dataset opened for a coverage pass: its size, shard length and every sequence's sample id (n,)."""

    url: str
    storage_options: dict[str, Any]
    n_sequences: int
    rows_per_shard: int
    sample_id: np.ndarray

    @property
    def samples_per_window(self) -> int:
        """S2: the largest sample id + 1 (0 for an empty dataset)."""
        return int(self.sample_id.max()) + 1 if len(self.sample_id) else 0


def open_source(url: str, storage_options: dict[str, Any] | None = None) -> Source:
    """Open a published version (checked through its ``dataset.json``) or a run's render folder."""
    options = dict(storage_options or {})
    fs, root = resolve(url, options)
    label = str(url).rstrip("/")
    if fs.isfile(f"{root}/{DATASET_JSON}") or not fs.isfile(f"{root}/{DATASET_ZARR}/zarr.json"):
        open_dataset(url, options)  # checks the format, or says what the folder lacks
    group = open_group(url, options)
    check_format(group.attrs.get("format"), f"{label}/{DATASET_ZARR}")
    if not fs.isfile(f"{root}/{SAMPLES_FILE}"):
        raise InputError(f"{label}/{SAMPLES_FILE}", "file", "missing", "point at a complete dataset (render finished, or a published version)")
    try:
        with fs.open(f"{root}/{SAMPLES_FILE}", "rb") as f:
            sample_id = pq.read_table(f, columns=["sample_id"]).column(0).to_numpy().astype(np.int64)
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(f"{label}/{SAMPLES_FILE}", "sample_id", f"unreadable ({exc})", "re-render the dataset") from None
    n = len(sample_id)
    _check_arrays(group, n, f"{label}/{DATASET_ZARR}")
    if n and (sample_id.min() < 0 or sample_id.max() >= NEVER):
        raise InputError(f"{label}/{SAMPLES_FILE}", "sample_id", f"values {sample_id.min()}..{sample_id.max()} outside 0..{NEVER - 1}", "re-render the dataset")
    array = group["obstacle_kind"]
    return Source(label, options, n, int((array.shards or array.chunks)[0]), sample_id)


def _check_arrays(group: Any, n: int, label: str) -> None:
    """The obstacle arrays exist with one row per sequence and the format's trailing shapes."""
    names = set(group.array_keys())
    k = group["obstacle_kind"].shape[1] if "obstacle_kind" in names else None
    want = {"pose": (n, STEPS, 3), "obstacles": (n, k, STEPS, 2), "obstacle_velocity": (n, k, STEPS, 2),
            "obstacle_kind": (n, k), "obstacle_radius": (n, k)}
    for name, shape in want.items():
        if name not in names:
            raise InputError(label, name, "array missing", "point at a dataset of format v1")
        if tuple(group[name].shape) != shape:
            raise InputError(label, name, f"shape {tuple(group[name].shape)}, expected {shape} (one row per row of {SAMPLES_FILE})", "re-render the dataset")


def stream_grids(source: Source, config: CoverageConfig, workers: int = 1, console: Console | None = None,
                 executor: Executor | None = None) -> Grids:
    """One pass over every sequence of ``source``, in parallel tasks, merged in the parent.

    The tasks run on ``executor`` (None: a local pool of ``workers`` processes).
    """
    spec = GridSpec.of(config)
    total = spec.empty()
    step = config.sequences_per_task or source.rows_per_shard
    fs, root = resolve(source.url, source.storage_options)
    url = root if is_local(fs) else source.url  # a local folder as an absolute path, for workers elsewhere
    tasks = [CoverageTask(url, source.storage_options, a, min(a + step, source.n_sequences),
                          source.sample_id[a : a + step], spec) for a in range(0, source.n_sequences, step)]
    with progress_bar(console or Console(quiet=True), "coverage", source.n_sequences, unit="sequences") as bar:

        def merge(task: CoverageTask, arrays: dict[str, Any]) -> None:
            total.merge(Grids.from_arrays(arrays))
            bar.advance(task.stop - task.start)

        if executor is not None:
            executor.run(task_grids, tasks, merge)
        else:
            with LocalExecutor(workers) as local:
                local.run(task_grids, tasks, merge)
    if total.slots[2]:
        raise InputError(f"{source.url}/{DATASET_ZARR}", "obstacle_kind", f"{total.slots[2]} slots of unknown kind", "use 0 empty, 1 critical, 2 random")
    return total


def curve_counts(requested: list[int], samples_per_window: int) -> list[int]:
    """The curve's S values: the requested ones below S2, then S2 itself (none for an empty dataset)."""
    return [s for s in requested if s < samples_per_window] + ([samples_per_window] if samples_per_window else [])


def _bins_info(grid: CoverageAccumulator) -> dict[str, BinsInfo]:
    return {b.name: BinsInfo(low=b.low, high=b.high, resolution=b.resolution, n_bins=b.n_bins, rule=b.rule) for b in grid.bins}


def _subsets(grid: CoverageAccumulator) -> list[SubsetDcs]:
    return [SubsetDcs(components=list(subset), dcs=dcs) for subset, dcs in grid.dcs_table()]


def _curve(points: list[tuple[int, float]]) -> list[CurvePoint]:
    return [CurvePoint(samples=s, dcs=d) for s, d in points]


def summarize(grids: Grids, source: Source, config: CoverageConfig) -> Coverage:
    """``coverage.json``'s document from the grids of a whole pass."""
    counts = curve_counts(config.curve_samples, source.samples_per_window)
    table_one = tuple(b for b in PAPER_BINS) == grids.critical.bins
    authors = None
    if grids.authors is not None:
        rows = [PaperRow(components=list(subset), dcs=dcs, paper=PAPER_TABLE_II[subset][0] if table_one else None,
                         paper_dyna_lflh=PAPER_TABLE_II[subset][1] if table_one else None) for subset, dcs in grids.authors.dcs_table()]
        authors = AuthorsGrid(bins=_bins_info(grids.authors), subsets=rows, curve=_curve(grids.authors.curve(counts)),
                              paper_curve=_curve(list(PAPER_CURVE)) if table_one else None)
    pairs = None
    if grids.pairs is not None:
        pairs = PairScores(dcs=grids.pairs.dcs(), reachable_bins=_reachable(grids.pairs), curve=_curve(grids.pairs.curve(counts)), points=grids.pairs.points())
    return Coverage(
        subsets=_subsets(grids.critical),
        curve=_curve(grids.critical.curve(counts)),
        points=grids.critical.points(),
        bins=_bins_info(grids.critical),
        joint_bins=math.prod(grids.critical.shape),
        sequences=source.n_sequences,
        samples_per_window=source.samples_per_window,
        obstacles={"critical": int(grids.slots[0]), "random": int(grids.slots[1])},
        random=Scores(subsets=_subsets(grids.random), points=grids.random.points()) if grids.random is not None else None,
        pairs=pairs,
        authors_grid=authors,
    )


def _reachable(pairs: PairCoverageAccumulator) -> int:
    """Joint bins a pair can hit: r1's bin <= r2's bin."""
    n_r, n_theta = pairs.bins[0].n_bins, pairs.bins[1].n_bins
    return n_r * (n_r + 1) // 2 * n_theta * n_theta


def dataset_coverage(url: str, config: CoverageConfig, storage_options: dict[str, Any] | None = None,
                     workers: int = 1, console: Console | None = None, executor: Executor | None = None) -> Coverage:
    """The coverage document of a dataset folder or fsspec URL: one streamed pass (on ``executor``), then the summary."""
    source = open_source(url, storage_options)
    return summarize(stream_grids(source, config, workers, console, executor), source, config)
