"""Coverage bins (docs/method.md section 8, paper Table I): one `BinSpec` per component.

The binning rule, for a value v of a component with bounds [low, high] and resolution res:

- v counts only when ``low <= v <= high`` (exact comparisons; NaN never counts);
- its bin is ``floor((v - low) / width + EDGE_TOLERANCE)``, computed in float64 and clipped to
  the last bin, so a value equal to ``high`` falls in the last bin.

``EDGE_TOLERANCE`` is in bin widths. It makes a value written as a decimal that sits on an
interior edge land in the bin above that edge whichever way it was computed: 0.25 with
low 0.15 and res 0.1 gives ``(0.25 - 0.15) / 0.1 = 0.9999999999999998`` in float64, which
plain ``floor`` would put in bin 0; the float32 value nearest 0.35 lies 6e-8 bins below its
edge. A millionth of a bin (1e-7 m, 5e-6 deg) is far below any physical meaning, so values
within it of an edge are treated as on the edge.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

TABLE_I: dict[str, tuple[float, float, float]] = {
    "r": (0.15, 2.0, 0.1),
    "theta": (-180.0, 180.0, 5.0),
    "s": (1.0, 2.0, 0.1),
    "psi": (-180.0, 180.0, 5.0),
}
"""The paper's Table I, (low, high, resolution) per component in the order of docs/method.md section 8, r, theta, s, psi:
PAPER_BINS below and the defaults of ``lfhcp_data.config.coverage.CoverageConfig``."""

EDGE_TOLERANCE = 1e-6
"""Values this many bin widths (or fewer) below an interior edge fall in the bin above it."""

_COUNT_TOLERANCE = 1e-9  # the bin count of docs/method.md section 8: ceil((high - low) / resolution - 1e-9)

Rule = Literal["method", "authors"]


@dataclass(frozen=True)
class BinSpec:
    """Bounds and resolution of one coverage component.

    ``rule="method"`` (the default) is docs/method.md section 8: ``ceil((high - low) / resolution -
    1e-9)`` bins, edges ``low + k * resolution``, the last edge clipped at ``high`` (so the last
    bin may be narrower). ``rule="authors"`` is the grid the authors' notebook
    (``visualization/coverage_metric.ipynb``) printed: ``floor((high - low) / resolution) + 1``
    equal bins over [low, high] (``np.histogramdd(bins=n, range=(low, high))``), e.g. 73
    angle bins of 4.93 deg and 11 speed bins of 0.091 m/s; use it only to compare with
    their numbers.
    """

    name: str
    low: float
    high: float
    resolution: float
    rule: Rule = "method"

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("BinSpec.name must be a non-empty string")
        for field in ("low", "high", "resolution"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ValueError(f"BinSpec {self.name!r}: {field} must be a finite number, got {value!r}")
        if not self.high > self.low:
            raise ValueError(f"BinSpec {self.name!r}: high ({self.high}) must exceed low ({self.low})")
        if not self.resolution > 0:
            raise ValueError(f"BinSpec {self.name!r}: resolution must be positive, got {self.resolution}")
        if self.rule not in ("method", "authors"):
            raise ValueError(f"BinSpec {self.name!r}: rule must be 'method' or 'authors', got {self.rule!r}")

    @property
    def n_bins(self) -> int:
        """Number of bins: 19, 72, 10, 72 for the paper's r, theta, s, psi."""
        span = (self.high - self.low) / self.resolution
        if self.rule == "authors":
            return math.floor(span + _COUNT_TOLERANCE) + 1
        return math.ceil(span - _COUNT_TOLERANCE)

    @property
    def width(self) -> float:
        """Width of every bin but (under rule "method") a narrower last one."""
        if self.rule == "authors":
            return (self.high - self.low) / self.n_bins
        return float(self.resolution)

    @property
    def edges(self) -> np.ndarray:
        """Bin edges, float64 (n_bins + 1,): ``low + k * width``, the last one exactly ``high``."""
        edges = self.low + np.arange(self.n_bins + 1, dtype=np.float64) * self.width
        edges[-1] = self.high
        return edges

    def index(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bins of values (...): (bin index int32 (...), inside bool (...)); index is 0 where not inside."""
        v = np.asarray(values, dtype=np.float64)
        inside = (v >= self.low) & (v <= self.high)
        idx = np.where(inside, _bin_of(v.reshape(-1), self).reshape(v.shape), 0).astype(np.int32)
        return idx, inside


def _bin_of(values: np.ndarray, spec: BinSpec, scratch: np.ndarray | None = None) -> np.ndarray:
    """Bin index (...) int32 of values (...) float64 by the module's rule, for values in [low, high].

    Any other value (NaN, +-inf, out of range) gets some index in [0, n_bins) without a warning:
    fmax / fmin map NaN to 0 and clamp the rest, so callers mask by bounds, not by index.
    scratch: optional float64 (...) work array.
    """
    x = np.subtract(values, spec.low, out=scratch)
    x /= spec.width
    x += EDGE_TOLERANCE
    np.fmax(x, 0.0, out=x)
    np.fmin(x, spec.n_bins - 1, out=x)  # a value equal to high falls in the last bin
    return x.astype(np.int32)  # x >= 0, so truncation is floor


class Binned(NamedTuple):
    """Points (P, D) placed in a joint grid of N bins by `flat_bins`."""

    flat: np.ndarray
    """(P,) int32: C-order joint bin of every kept point, N (one past the grid) for the others."""
    kept: np.ndarray
    """(P,) bool: every component within its bounds."""
    missing: np.ndarray
    """(P,) bool: some component NaN."""
    out_of_bounds_by: np.ndarray
    """(D,) int64: points with no NaN whose component k is outside its bounds."""


def flat_bins(points: np.ndarray, bins: Sequence[BinSpec]) -> Binned:
    """Joint bins of points (P, D) over D `BinSpec`s (the grid must have fewer than 2**31 - 1 bins).

    Dropped points are sent to the extra bin N rather than compressed away: a caller scattering
    into an array of N + 1 cells then never copies the points (and their ids) by a mask.
    """
    points = np.asarray(points, dtype=np.float64)
    n_points = points.shape[0]
    columns = np.ascontiguousarray(points.T)  # (D, P): one copy, then every pass is contiguous
    inside = np.empty(columns.shape, dtype=bool)
    for k, spec in enumerate(bins):
        np.greater_equal(columns[k], spec.low, out=inside[k])
        inside[k] &= columns[k] <= spec.high
    kept = np.logical_and.reduce(inside, axis=0)
    missing = np.isnan(columns).any(axis=0)
    flat = np.zeros(n_points, dtype=np.int32)
    scratch = np.empty(n_points, dtype=np.float64)
    for k, spec in enumerate(bins):
        flat *= spec.n_bins
        flat += _bin_of(columns[k], spec, scratch)
    flat = np.where(kept, flat, np.int32(math.prod(b.n_bins for b in bins)))
    # a missing component is not out of bounds; without missing values the cheaper count suffices
    out_of_bounds_by = (
        np.count_nonzero(~inside & ~missing, axis=1)
        if missing.any()
        else n_points - np.count_nonzero(inside, axis=1)
    )
    return Binned(flat, kept, missing, np.asarray(out_of_bounds_by, dtype=np.int64))


def _table_i_grid(rule: Rule) -> tuple[BinSpec, BinSpec, BinSpec, BinSpec]:
    """Table I's r, theta, s, psi bins under ``rule``."""
    r, theta, s, psi = (BinSpec(name, *TABLE_I[name], rule=rule) for name in ("r", "theta", "s", "psi"))
    return r, theta, s, psi


PAPER_BINS = _table_i_grid("method")
"""The paper's Table I (``TABLE_I`` above, also the coverage stage's defaults): r (m),
theta (deg), s (m/s), psi (deg); 19 x 72 x 10 x 72 = 984,960 bins."""

AUTHORS_BINS = _table_i_grid("authors")
"""Table I's bounds on the authors' notebook grid: 19 x 73 x 11 x 73 = 1,113,761 bins."""
