"""The grids of one coverage pass and the work of one task: obstacle arrays in, min-sample-id grids out.

A task (:class:`CoverageTask`, picklable) names a dataset and a range of its sequences; a worker
runs :func:`task_grids` on it and returns plain arrays, which the parent folds together with
:meth:`Grids.merge` (elementwise minimum: order and split do not matter).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.dataset.folder import DatasetFolder
from lfhcp_data.dataset.format import CRITICAL, EMPTY, RANDOM, Layout
from lfhcp_data.dataset.reader import CheckedArrays
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.coverage import (
    COMPONENTS,
    BinSpec,
    CoverageAccumulator,
    PairCoverageAccumulator,
    obstacle_components,
    pair_bins,
    pair_components,
    shift_bearings,
)
from lfhcp_data.kernels.coverage.approach import ApproachCoverageAccumulator, approach_bins, closing_speeds
from lfhcp_data.stages.coverage.authors import COLUMNS

OBSTACLE_ARRAYS = (
    "obstacle_kind",
    "pose",
    "obstacles",
    "obstacle_velocity",
    "obstacle_radius",
)  # all a pass reads
BLOCK_SEQUENCES = 512  # sequences turned into components at once inside a task (bounds its memory)
SCAN_DT_S = (
    0.1  # seconds between a sequence's steps: the format's scans are at 10 Hz (dataset/format.py STEPS)
)


@dataclass(frozen=True)
class GridSpec:
    """Which grids a pass fills: the headline's bins, and the optional random, authors-grid, pair and
    authors'-frame grids (the last only where the pass is given each sequence's yaw). frame_speed:
    the (low, high) m/s of s on the authors'-frame grid, None for the configured bounds."""

    bins: tuple[BinSpec, ...]
    random: bool
    authors: bool
    pairs: bool
    authors_frame: bool = False
    frame_speed: tuple[float, float] | None = None

    @classmethod
    def of(cls, config: CoverageConfig, authors_frame: bool = False) -> GridSpec:
        """The grids a configuration asks for (its bounds and resolutions under the rule of docs/method.md section 8);
        ``authors_frame``: whether the pass can fill the authors'-frame grid too."""
        bins = tuple(BinSpec(name, *_bounds(config, name)) for name in COMPONENTS)
        return cls(
            bins,
            config.random_obstacles,
            config.authors_grid,
            config.pairs,
            config.authors_frame and authors_frame,
            COLUMNS[config.authors_column].speed,
        )

    @property
    def authors_bins(self) -> list[BinSpec]:
        """The configured bounds on the authors' notebook grid."""
        return [BinSpec(b.name, b.low, b.high, b.resolution, rule="authors") for b in self.bins]

    @property
    def authors_frame_bins(self) -> list[BinSpec]:
        """The authors'-frame grid: the authors' grid with s on ``frame_speed`` where one is given."""
        return [
            BinSpec(b.name, *self.frame_speed, b.resolution, rule="authors")
            if b.name == "s" and self.frame_speed is not None
            else b
            for b in self.authors_bins
        ]

    def empty(self) -> Grids:
        """Fresh grids (all bins empty); InputError when the configured grid is too large."""
        try:
            return Grids(
                CoverageAccumulator(self.bins),
                CoverageAccumulator(self.bins) if self.random else None,
                CoverageAccumulator(self.authors_bins) if self.authors else None,
                PairCoverageAccumulator(pair_bins(self.bins[0], self.bins[1])) if self.pairs else None,
                CoverageAccumulator(self.authors_frame_bins) if self.authors_frame else None,
                ApproachCoverageAccumulator(approach_bins(self.bins[0], self.bins[1])),
            )
        except ValueError as exc:
            raise InputError(
                "coverage", "bins", str(exc), "use coarser resolutions or narrower bounds"
            ) from None


def _bounds(config: CoverageConfig, name: str) -> tuple[float, float, float]:
    b = getattr(config, name)
    return b.low, b.high, b.resolution


GRID_NAMES = ("critical", "random", "authors", "pairs", "authors_frame", "approach")


@dataclass
class Grids:
    """The accumulators of one pass (None where not asked for) and the obstacle slots seen.

    slots: int64 (3,) critical, random and unknown-kind obstacle slots of the sequences covered.
    """

    critical: CoverageAccumulator
    random: CoverageAccumulator | None
    authors: CoverageAccumulator | None
    pairs: PairCoverageAccumulator | None
    authors_frame: CoverageAccumulator | None = None
    approach: ApproachCoverageAccumulator | None = None
    slots: np.ndarray = field(default_factory=lambda: np.zeros(3, np.int64))

    def merge(self, other: Grids) -> Grids:
        """Fold in another pass's grids (elementwise min, counts added); returns self."""
        for name in GRID_NAMES:
            mine = getattr(self, name)
            if mine is not None:
                mine.merge(getattr(other, name))
        self.slots += other.slots
        return self

    def to_arrays(self) -> dict[str, Any]:
        """Plain arrays (picklable without views), one ``to_arrays`` dict per grid, plus ``slots``."""
        out: dict[str, Any] = {
            name: grid.to_arrays() for name in GRID_NAMES if (grid := getattr(self, name)) is not None
        }
        return {**out, "slots": self.slots.copy()}

    @classmethod
    def from_arrays(cls, arrays: dict[str, Any]) -> Grids:
        """Rebuild the grids of ``to_arrays`` (in the parent, from a worker's result)."""

        def grid(name: str, kind: Any) -> Any:
            return kind.from_arrays(arrays[name]) if name in arrays else None

        return cls(
            grid("critical", CoverageAccumulator),
            grid("random", CoverageAccumulator),
            grid("authors", CoverageAccumulator),
            grid("pairs", PairCoverageAccumulator),
            grid("authors_frame", CoverageAccumulator),
            grid("approach", ApproachCoverageAccumulator),
            np.asarray(arrays["slots"], np.int64),
        )


@dataclass(frozen=True)
class CoverageTask:
    """Sequences ``[start, stop)`` of the dataset at ``url`` (of ``layout``) and their sample ids (stop - start,) int64.

    yaw_deg (stop - start,) float64: the yaw (deg) the authors'-frame grid turns each sequence's
    bearings by, NaN for a sequence it does not score; None without that grid.
    """

    url: str
    layout: Layout
    start: int
    stop: int
    sample_id: np.ndarray
    spec: GridSpec
    yaw_deg: np.ndarray | None = None


def task_grids(task: CoverageTask) -> dict[str, Any]:
    """Grids of one task's sequences, as ``Grids.to_arrays`` (a worker's result)."""
    arrays = CheckedArrays(DatasetFolder(task.url), task.layout)
    grids = task.spec.empty()
    for a in range(task.start, task.stop, BLOCK_SEQUENCES):
        b = min(a + BLOCK_SEQUENCES, task.stop)
        rows = slice(a - task.start, b - task.start)
        add_block(
            grids,
            arrays.rows(OBSTACLE_ARRAYS, a, b),
            task.sample_id[rows],
            None if task.yaw_deg is None else task.yaw_deg[rows],
        )
    return grids.to_arrays()


def add_block(
    grids: Grids, arrays: dict[str, np.ndarray], sample_id: np.ndarray, yaw_deg: np.ndarray | None = None
) -> None:
    """Fold one block of m sequences into ``grids``.

    arrays: the block of every array of OBSTACLE_ARRAYS: obstacle_kind (m, K) int8, pose (m, 47, 3),
    obstacles and obstacle_velocity (m, K, 47, 2), obstacle_radius (m, K); sample_id (m,) int64;
    yaw_deg (m,) float64 deg, the authors'-frame turn of each sequence (NaN: not scored there).
    Only slots in use are turned into components.
    """
    kind = arrays["obstacle_kind"]
    critical, random = kind == CRITICAL, kind == RANDOM
    grids.slots += (
        int(critical.sum()),
        int(random.sum()),
        int(((kind != EMPTY) & ~critical & ~random).sum()),
    )
    wanted = critical | random if grids.random is not None else critical
    seq, slot = np.nonzero(wanted)
    if len(seq) == 0:
        return
    pose, pos, vel, radius = (
        arrays[name] for name in ("pose", "obstacles", "obstacle_velocity", "obstacle_radius")
    )
    poses, positions, velocities = pose[seq], pos[seq, slot], vel[seq, slot]  # (U, 47, 3), (U, 47, 2) x 2
    parts = obstacle_components(poses, positions, velocities, radius[seq, slot][:, None])
    comps = np.stack(parts, axis=-1)  # (U, 47, 4)
    steps = comps.shape[1]
    is_critical = kind[seq, slot] == CRITICAL
    for grid, rows in (
        (grids.critical, is_critical),
        (grids.authors, is_critical),
        (grids.random, ~is_critical),
    ):
        if grid is not None and rows.any():
            grid.update(comps[rows].reshape(-1, 4), np.repeat(sample_id[seq[rows]], steps))
    if grids.pairs is not None:
        _add_pairs(grids.pairs, comps[is_critical], seq[is_critical], sample_id)
    if grids.approach is not None and is_critical.any():
        closing = closing_speeds(
            poses[is_critical], positions[is_critical], velocities[is_critical], SCAN_DT_S
        )
        points = np.stack(
            [comps[is_critical, :, 0], comps[is_critical, :, 1], closing], axis=-1
        )  # (Uc, 47, 3)
        grids.approach.update(points.reshape(-1, 3), np.repeat(sample_id[seq[is_critical]], steps))
    if grids.authors_frame is not None and yaw_deg is not None:
        rows = is_critical & np.isfinite(yaw_deg[seq])
        if rows.any():
            turned = shift_bearings(comps[rows], yaw_deg[seq[rows]][:, None])
            grids.authors_frame.update(turned.reshape(-1, 4), np.repeat(sample_id[seq[rows]], steps))


def _add_pairs(
    pairs: PairCoverageAccumulator, comps: np.ndarray, seq: np.ndarray, sample_id: np.ndarray
) -> None:
    """Fold the two nearest critical obstacles of every step of sequences with two or more of them.

    comps (U, T, 4) components of critical slots; seq (U,) their sequences (sorted, as np.nonzero gives).
    """
    ids, first, count = np.unique(seq, return_index=True, return_counts=True)
    rank = np.arange(len(seq)) - np.repeat(first, count)  # slot's place among its sequence's critical ones
    many = count >= 2
    if not many.any():
        return
    row = np.repeat(np.cumsum(many) - 1, count)  # row of the sequence among those with >= 2
    keep = np.repeat(many, count)
    table = np.full((int(many.sum()), int(count.max()), comps.shape[1], 4), np.nan)  # (n, Kc, T, 4)
    table[row[keep], rank[keep]] = comps[keep]
    points = pair_components(table.transpose(0, 2, 1, 3))  # (n, T, 4)
    pairs.update(points.reshape(-1, 4), np.repeat(sample_id[ids[many]], comps.shape[1]))
