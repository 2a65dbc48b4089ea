"""The pass over a dataset: open it (a published version or a render folder, path or fsspec URL),
stream its sequences through parallel tasks, and summarise the merged grids as :class:`Coverage`."""

from __future__ import annotations

import math
from contextlib import ExitStack
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich.console import Console

from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.dataset.folder import DatasetFolder
from lfhcp_data.dataset.format import Layout
from lfhcp_data.dataset.reader import checked_group, layout_of, open_dataset, read_samples
from lfhcp_data.errors import InputError
from lfhcp_data.executors import Executor, LocalExecutor
from lfhcp_data.kernels.coverage import (
    NEVER,
    PAPER_BINS,
    CoverageAccumulator,
    MinIdGrid,
    PairCoverageAccumulator,
)
from lfhcp_data.layout import DATASET_JSON, DATASET_ZARR, SAMPLES_FILE
from lfhcp_data.stages.coverage import authors
from lfhcp_data.stages.coverage.document import (
    PAPER_CURVE,
    PAPER_TABLE_II,
    ApproachScores,
    AuthorsFrame,
    AuthorsGrid,
    BinsInfo,
    Coverage,
    CurvePoint,
    PairScores,
    PaperRow,
    Scores,
    SubsetDcs,
)
from lfhcp_data.stages.coverage.grids import CoverageTask, Grids, GridSpec, task_grids
from lfhcp_data.stages.partitioned import Span, run_spans, spans
from lfhcp_data.store.location import is_remote


@dataclass(frozen=True)
class Source:
    """A dataset opened for a coverage pass: its folder, layout, and every sequence's sample id and window id (n,) int64."""

    url: str
    layout: Layout
    sample_id: np.ndarray
    window_id: np.ndarray

    @property
    def n_sequences(self) -> int:
        return self.layout.n_sequences

    @property
    def samples_per_window(self) -> int:
        """S2: the largest sample id + 1 (0 for an empty dataset)."""
        return int(self.sample_id.max()) + 1 if len(self.sample_id) else 0


def open_source(url: str) -> Source:
    """Open a published version (checked through its ``dataset.json``) or a run's render folder, read safely."""
    folder = DatasetFolder(url)
    info = (
        open_dataset(url).info
        if folder.exists(DATASET_JSON) or not folder.exists(f"{DATASET_ZARR}/zarr.json")
        else None
    )
    layout = layout_of(folder, info)
    checked_group(folder, layout)  # every array's metadata is format v1's, before any task decodes a chunk
    samples = read_samples(folder, layout.n_sequences, layout.k_slots)
    sample_id = samples.column("sample_id").to_numpy().astype(np.int64)
    if len(sample_id) and sample_id.max() >= NEVER:
        raise InputError(
            f"{folder.label}/{SAMPLES_FILE}",
            "sample_id",
            f"values up to {sample_id.max()} reach {NEVER}",
            "re-render the dataset",
        )
    where = (
        folder.label if is_remote(folder.root) else str(folder.root.absolute())
    )  # workers elsewhere find a local folder
    return Source(where, layout, sample_id, samples.column("window_id").to_numpy().astype(np.int64))


def sequence_yaw(source: Source, window_yaw_deg: np.ndarray, samples: int) -> np.ndarray:
    """Each sequence's authors'-frame turn (n,) float64 deg: its window's (window_yaw_deg (W,), NaN
    outside the subsample), NaN too for sample ids the diagnostic leaves out (``samples`` and above)."""
    if len(source.window_id) and source.window_id.max() >= len(window_yaw_deg):
        raise InputError(
            f"{source.url}/{SAMPLES_FILE}",
            "window_id",
            f"values up to {source.window_id.max()} but the run has {len(window_yaw_deg)} windows",
            "score the dataset of this run, or re-run its stages",
        )
    yaw = window_yaw_deg[source.window_id] if len(source.window_id) else np.zeros(0)
    return np.where(source.sample_id < samples, yaw, np.nan)


def stream_grids(
    source: Source,
    config: CoverageConfig,
    workers: int = 1,
    console: Console | None = None,
    executor: Executor | None = None,
    window_yaw_deg: np.ndarray | None = None,
) -> Grids:
    """One pass over every sequence of ``source``, in parallel tasks, merged in the parent.

    The tasks run on ``executor`` (None: a local pool of ``workers`` processes). window_yaw_deg (W,)
    float64: each window's world base yaw in degrees, NaN outside the authors' subsample
    (``authors.window_yaw_deg``); without it the authors'-frame grid is not filled.
    """
    spec = GridSpec.of(config, authors_frame=window_yaw_deg is not None)
    samples = authors.COLUMNS[config.authors_column].samples
    yaw = (
        sequence_yaw(source, window_yaw_deg, samples)
        if spec.authors_frame and window_yaw_deg is not None
        else None
    )
    total = spec.empty()
    step = config.sequences_per_task or source.layout.rows_per_shard

    def task(span: Span) -> CoverageTask:
        return CoverageTask(
            source.url,
            source.layout,
            span.start,
            span.stop,
            source.sample_id[span.start : span.stop],
            spec,
            None if yaw is None else yaw[span.start : span.stop],
        )

    def merge(span: Span, arrays: dict[str, Any]) -> None:
        total.merge(Grids.from_arrays(arrays))

    with ExitStack() as stack:
        pool = executor if executor is not None else stack.enter_context(LocalExecutor(workers))
        run_spans(
            pool,
            console or Console(quiet=True),
            "coverage",
            "sequences",
            spans(source.n_sequences, step),
            task,
            task_grids,
            on_result=merge,
        )
    if total.slots[2]:
        raise InputError(
            f"{source.url}/{DATASET_ZARR}",
            "obstacle_kind",
            f"{total.slots[2]} slots of unknown kind",
            "use 0 empty, 1 critical, 2 random",
        )
    return total


def curve_counts(requested: list[int], samples_per_window: int) -> list[int]:
    """The curve's S values: the requested ones below S2, then S2 itself (none for an empty dataset)."""
    return [s for s in requested if s < samples_per_window] + (
        [samples_per_window] if samples_per_window else []
    )


def _bins_info(grid: MinIdGrid) -> dict[str, BinsInfo]:
    return {
        b.name: BinsInfo(low=b.low, high=b.high, resolution=b.resolution, n_bins=b.n_bins, rule=b.rule)
        for b in grid.bins
    }


def _subsets(grid: CoverageAccumulator) -> list[SubsetDcs]:
    return [SubsetDcs(components=list(subset), dcs=dcs) for subset, dcs in grid.dcs_table()]


def _curve(points: list[tuple[int, float]]) -> list[CurvePoint]:
    return [CurvePoint(samples=s, dcs=d) for s, d in points]


def _authors_frame(
    grid: CoverageAccumulator,
    source: Source,
    window_yaw_deg: np.ndarray,
    table_one: bool,
    requested: list[int],
    column: authors.Column,
) -> AuthorsFrame:
    """The diagnostic's document, scored as ``column``: beside that column's numbers only when computed
    its way (Table I's bins on the authors' grid, but for the column's speed bounds, and S2 at least its
    sample count; LfH-CP's beside Dyna-LfLH's, Dyna-LfLH's alone); its curve at the ``requested`` sample
    counts below its S2 (at most the column's) and at that S2."""
    scored = np.isfinite(sequence_yaw(source, window_yaw_deg, column.samples))
    differs = (
        ", ".join(
            ([] if table_one else ["bounds or resolutions other than Table I's"])
            + (
                []
                if source.samples_per_window >= column.samples
                else [f"S2 = {source.samples_per_window} (the paper's {column.samples})"]
            )
        )
        or None
    )
    comparable = differs is None
    rows = [
        PaperRow(
            components=list(subset),
            dcs=dcs,
            paper=PAPER_TABLE_II[subset][0] if comparable and column.paper == 0 else None,
            paper_dyna_lflh=PAPER_TABLE_II[subset][1] if comparable else None,
        )
        for subset, dcs in grid.dcs_table()
    ]
    counts = curve_counts(requested, min(source.samples_per_window, column.samples))
    return AuthorsFrame(
        label=column.label,
        windows=len(np.unique(source.window_id[scored])),
        sequences=int(scored.sum()),
        samples_below=column.samples,
        bins=_bins_info(grid),
        subsets=rows,
        curve=_curve(grid.curve(counts)),
        paper_curve=_curve(list(PAPER_CURVE)) if comparable and column.paper == 0 else None,
        differs=differs,
        paper_note=column.paper_note,
        column=column.name,
    )


def summarize(
    grids: Grids, source: Source, config: CoverageConfig, window_yaw_deg: np.ndarray | None = None
) -> Coverage:
    """``coverage.json``'s document from the grids of a whole pass (window_yaw_deg as ``stream_grids``)."""
    counts = curve_counts(config.curve_samples, source.samples_per_window)
    table_one = tuple(b for b in PAPER_BINS) == grids.critical.bins
    authors_grid = None
    if grids.authors is not None:
        rows = [
            PaperRow(components=list(subset), dcs=dcs, paper=None, paper_dyna_lflh=None)
            for subset, dcs in grids.authors.dcs_table()
        ]
        authors_grid = AuthorsGrid(
            bins=_bins_info(grids.authors),
            subsets=rows,
            curve=_curve(grids.authors.curve(counts)),
            paper_curve=None,
        )
    frame = None
    if grids.authors_frame is not None and window_yaw_deg is not None:
        frame = _authors_frame(
            grids.authors_frame,
            source,
            window_yaw_deg,
            table_one,
            config.curve_samples,
            authors.COLUMNS[config.authors_column],
        )
    pairs = None
    if grids.pairs is not None:
        pairs = PairScores(
            dcs=grids.pairs.dcs(),
            reachable_bins=_reachable(grids.pairs),
            curve=_curve(grids.pairs.curve(counts)),
            points=grids.pairs.points(),
        )
    approach = None
    if grids.approach is not None:
        approach = ApproachScores(
            dcs=grids.approach.dcs(),
            joint_bins=math.prod(grids.approach.shape),
            bins=_bins_info(grids.approach),
            curve=_curve(grids.approach.curve(counts)),
            points=grids.approach.points(),
        )
    return Coverage(
        subsets=_subsets(grids.critical),
        curve=_curve(grids.critical.curve(counts)),
        points=grids.critical.points(),
        bins=_bins_info(grids.critical),
        joint_bins=math.prod(grids.critical.shape),
        sequences=source.n_sequences,
        samples_per_window=source.samples_per_window,
        obstacles={"critical": int(grids.slots[0]), "random": int(grids.slots[1])},
        random=Scores(subsets=_subsets(grids.random), points=grids.random.points())
        if grids.random is not None
        else None,
        pairs=pairs,
        authors_grid=authors_grid,
        authors_frame=frame,
        authors_frame_unavailable=authors.UNAVAILABLE if config.authors_frame and frame is None else None,
        curve_sequences=[int((source.sample_id < s).sum()) for s in counts],
        approach=approach,
    )


def _reachable(pairs: PairCoverageAccumulator) -> int:
    """Joint bins a pair can hit: r1's bin <= r2's bin."""
    n_r, n_theta = pairs.bins[0].n_bins, pairs.bins[1].n_bins
    return n_r * (n_r + 1) // 2 * n_theta * n_theta


def dataset_coverage(
    url: str,
    config: CoverageConfig,
    workers: int = 1,
    console: Console | None = None,
    executor: Executor | None = None,
    window_yaw_deg: np.ndarray | None = None,
) -> Coverage:
    """The coverage document of a dataset folder or fsspec URL (its options in fsspec's configuration): one
    streamed pass (on ``executor``), then the summary. window_yaw_deg as ``stream_grids``: a run's
    dataset is given it, a dataset alone is not (its authors'-frame score is then None, with the reason)."""
    source = open_source(url)
    return summarize(
        stream_grids(source, config, workers, console, executor, window_yaw_deg),
        source,
        config,
        window_yaw_deg,
    )
