"""The streaming state behind every coverage score: the smallest sample id that hit each joint bin.

One int32 per joint bin (984,960 for the paper's grid: 3.9 MB) holds the smallest sample id of any
point that fell in it, `NEVER` if none did. Everything the report needs follows from it without a
second pass over the data:

- a bin is occupied when its id is below `NEVER`; a subset's occupancy is the projection of the
  full grid (``min`` over the other axes), as docs/method.md section 8 requires;
- "only samples with id below S" is ``min_id < S``, for any S, so the samples-vs-coverage curve
  comes from the same array;
- shards reduce with an elementwise minimum, which is associative and commutative, so the result
  does not depend on how or in what order the data were split.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable, Mapping, Sequence
from typing import Self, cast

import numpy as np

from lfhcp_data.kernels.coverage.bins import BinSpec, Rule, flat_bins

NEVER = int(np.iinfo(np.int32).max)
"""min_id of a bin no point has hit; sample ids must be below it."""

_COUNT_NAMES = ("seen", "kept", "out_of_bounds", "missing")


class MinIdGrid:
    """Smallest sample id per joint bin of a D-dimensional grid, updated chunk by chunk.

    bins: one `BinSpec` per point column, in column order. Counts kept alongside: points seen,
    kept (every component within bounds), out_of_bounds (no NaN, some component outside) and
    missing (some component NaN), plus, per component, the points in which it was out of bounds.
    """

    def __init__(self, bins: Sequence[BinSpec]):
        bins = tuple(bins)
        if not bins or not all(isinstance(b, BinSpec) for b in bins):
            raise ValueError("bins must be a non-empty sequence of BinSpec")
        names = [b.name for b in bins]
        if len(set(names)) != len(names):
            raise ValueError(f"bin names must be distinct, got {names}")
        shape = tuple(b.n_bins for b in bins)
        if math.prod(shape) >= 2**31 - 1:
            raise ValueError(
                f"a grid of {shape} has {math.prod(shape)} bins; at most 2**31 - 2 are supported"
            )
        self.bins: tuple[BinSpec, ...] = bins
        self.shape: tuple[int, ...] = shape
        # one cell past the grid collects the dropped points (see flat_bins); never read
        self._cells = np.full(math.prod(shape) + 1, NEVER, dtype=np.int32)
        self._min_id = self._cells[:-1].reshape(shape)
        self._counts = np.zeros(len(_COUNT_NAMES), dtype=np.int64)
        self._out_of_bounds_by = np.zeros(len(bins), dtype=np.int64)

    @property
    def names(self) -> tuple[str, ...]:
        """Component names in column order, e.g. ("r", "theta", "s", "psi")."""
        return tuple(b.name for b in self.bins)

    @property
    def min_id(self) -> np.ndarray:
        """The smallest sample id per joint bin, int32 `shape`, `NEVER` where empty (read-only view)."""
        view = self._min_id.view()
        view.flags.writeable = False
        return view

    def update(self, points: np.ndarray, sample_id: np.ndarray) -> None:
        """Add points (P, D) float, one column per bin, with the sample id (P,) integer of each.

        A point with a NaN component counts as missing; one with no NaN but some component outside
        its bounds as out of bounds; neither touches the grid.
        """
        points = np.asarray(points)
        ids = np.asarray(sample_id)
        if points.ndim != 2 or points.shape[1] != len(self.bins):
            raise ValueError(
                f"points must have shape (P, {len(self.bins)}) with columns {self.names}, got {points.shape}"
            )
        if not (np.issubdtype(points.dtype, np.floating) or np.issubdtype(points.dtype, np.integer)):
            raise ValueError(f"points must be numeric, got dtype {points.dtype}")
        if ids.shape != (points.shape[0],):
            raise ValueError(
                f"sample_id must have shape ({points.shape[0]},) to match points, got {ids.shape}"
            )
        if ids.size and not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"sample_id must be integers, got dtype {ids.dtype}")
        if ids.size and (ids.min() < 0 or ids.max() >= NEVER):
            raise ValueError(f"sample_id must lie in [0, {NEVER}), got [{ids.min()}, {ids.max()}]")
        binned = flat_bins(points, self.bins)
        # ufunc.at takes its fast path only when the values' dtype matches the array's (int32)
        np.minimum.at(self._cells, binned.flat, ids.astype(np.int32, copy=False))
        n_kept, n_missing = int(np.count_nonzero(binned.kept)), int(np.count_nonzero(binned.missing))
        self._counts += (len(points), n_kept, len(points) - n_kept - n_missing, n_missing)
        self._out_of_bounds_by += binned.out_of_bounds_by

    def merge(self, other: Self) -> Self:
        """Fold in another grid over the same bins (elementwise min, counts added); returns self."""
        if type(other) is not type(self) or other.bins != self.bins:
            raise ValueError(
                f"can only merge a {type(self).__name__} over the same bins; got {type(other).__name__} "
                f"over {getattr(other, 'bins', None)}"
            )
        np.minimum(self._min_id, other._min_id, out=self._min_id)
        self._counts += other._counts
        self._out_of_bounds_by += other._out_of_bounds_by
        return self

    def points(self) -> dict[str, int | dict[str, int]]:
        """Point counts: seen, kept, out_of_bounds, missing and out_of_bounds_by_component {name: n}."""
        counts: dict[str, int | dict[str, int]] = {k: int(v) for k, v in zip(_COUNT_NAMES, self._counts)}
        counts["out_of_bounds_by_component"] = {
            name: int(n) for name, n in zip(self.names, self._out_of_bounds_by)
        }
        return counts

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The whole state as plain arrays, for a checkpoint (npz, Zarr); `from_arrays` reverses it.

        min_id int32 `shape`; counts int64 (4,) seen, kept, out_of_bounds, missing;
        out_of_bounds_by_component int64 (D,); bin_names str (D,); bin_params float64 (D, 3)
        low, high, resolution; bin_rules str (D,).
        """
        return {
            "min_id": self._min_id.copy(),
            "counts": self._counts.copy(),
            "out_of_bounds_by_component": self._out_of_bounds_by.copy(),
            "bin_names": np.array(self.names, dtype=str),
            "bin_params": np.array([(b.low, b.high, b.resolution) for b in self.bins], dtype=np.float64),
            "bin_rules": np.array([b.rule for b in self.bins], dtype=str),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> Self:
        """Rebuild a grid from `to_arrays` output; ValueError when an array is missing or inconsistent."""
        missing = {"min_id", "counts", "out_of_bounds_by_component", "bin_names", "bin_params", "bin_rules"}
        missing -= set(arrays)
        if missing:
            raise ValueError(f"coverage checkpoint lacks arrays {sorted(missing)}")
        names = [str(n) for n in np.asarray(arrays["bin_names"]).reshape(-1)]
        params = np.asarray(arrays["bin_params"], dtype=np.float64)
        rules = [str(r) for r in np.asarray(arrays["bin_rules"]).reshape(-1)]
        if params.shape != (len(names), 3) or len(rules) != len(names):
            raise ValueError(
                f"coverage checkpoint: bin_params {params.shape} and bin_rules ({len(rules)},) must match "
                f"bin_names ({len(names)},) as (D, 3) and (D,)"
            )
        grid = cls(
            [
                BinSpec(
                    name, float(low), float(high), float(res), cast(Rule, rule)
                )  # BinSpec refuses any other rule
                for name, (low, high, res), rule in zip(names, params, rules)
            ]
        )
        min_id = np.asarray(arrays["min_id"])
        counts = np.asarray(arrays["counts"])
        by = np.asarray(arrays["out_of_bounds_by_component"])
        if min_id.shape != grid.shape or not np.issubdtype(min_id.dtype, np.integer):
            raise ValueError(
                f"coverage checkpoint: min_id must be integer {grid.shape}, got {min_id.dtype} {min_id.shape}"
            )
        if min_id.size and (min_id.min() < 0 or min_id.max() > NEVER):
            raise ValueError(f"coverage checkpoint: min_id values must lie in [0, {NEVER}]")
        if counts.shape != (len(_COUNT_NAMES),) or by.shape != (len(names),):
            raise ValueError(
                f"coverage checkpoint: counts must be ({len(_COUNT_NAMES)},) and "
                f"out_of_bounds_by_component ({len(names)},), got {counts.shape} and {by.shape}"
            )
        grid._min_id[...] = min_id
        grid._counts[...] = counts
        grid._out_of_bounds_by[...] = by
        return grid

    def _axes(self, components: Iterable[str] | None) -> tuple[int, ...]:
        """Axis numbers of named components, in grid order; all axes for None."""
        if components is None:
            return tuple(range(len(self.bins)))
        wanted = list(components)
        unknown = [c for c in wanted if c not in self.names]
        if not wanted or unknown or len(set(wanted)) != len(wanted):
            raise ValueError(f"components must be distinct names among {self.names}, got {wanted}")
        return tuple(sorted(self.names.index(c) for c in wanted))

    def projected_min_id(self, components: Iterable[str] | None = None) -> np.ndarray:
        """min_id projected onto some components: int32 of their bin counts, in grid order."""
        axes = self._axes(components)
        others = tuple(a for a in range(len(self.bins)) if a not in axes)
        return self._min_id.min(axis=others) if others else self._min_id.copy()

    def occupied(self, components: Iterable[str] | None = None, below: int | None = None) -> np.ndarray:
        """Bool occupancy of the joint bins of some components (grid order); ids < below only."""
        limit = NEVER if below is None else min(_sample_count(below), NEVER)
        return self.projected_min_id(components) < limit

    def _percent(self, hits: int, components: Iterable[str] | None) -> float:
        """hits as a percentage of the joint bins of some components."""
        axes = self._axes(components)
        return 100.0 * hits / math.prod(self.shape[a] for a in axes)

    def _curve(
        self, sample_counts: Iterable[int], components: Iterable[str] | None
    ) -> list[tuple[int, float]]:
        """(S, percent of bins of the components hit by a sample id below S) for every S."""
        counts = [_sample_count(s) for s in sample_counts]
        ids = np.sort(self.projected_min_id(components), axis=None)
        hits = np.searchsorted(ids, np.minimum(counts, NEVER), side="left")
        return [(s, self._percent(int(h), components)) for s, h in zip(counts, hits)]


def _sample_count(value: int) -> int:
    """A sample count S >= 0 (an integer), for "sample ids below S"."""
    try:
        s = operator.index(value)
    except TypeError:
        raise ValueError(f"sample counts must be integers, got {value!r}") from None
    if s < 0:
        raise ValueError(f"sample counts must be >= 0, got {s}")
    return s
