"""The Dataset Coverage Score (docs/method.md section 8) and its two-obstacle extension, accumulated
over a stream of obstacle-steps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence

import numpy as np

from lfhcp_data.kernels.coverage.bins import PAPER_BINS, BinSpec
from lfhcp_data.kernels.coverage.grid import MinIdGrid

COMPONENTS = ("r", "theta", "s", "psi")
"""Column order of coverage points and the component names in results."""

PAIR_COMPONENTS = ("r1", "theta1", "r2", "theta2")
"""Column order of two-obstacle points: nearest obstacle's r and theta, then the next one's."""

PAPER_SUBSETS: tuple[tuple[str, ...], ...] = (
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
)
"""All 15 non-empty component subsets, in the order of the paper's Table II."""


class CoverageAccumulator(MinIdGrid):
    """DCS of obstacle-steps over the joint (r, theta, s, psi) grid, for every component subset.

    bins: the four `BinSpec`s named r, theta, s, psi in that order (default `PAPER_BINS`).
    Feed `update` points (P, 4) in `COMPONENTS` order with their sample ids (P,); a point counts
    only when all four components are within bounds, and each subset's coverage is the projection
    of that four-component occupancy.
    """

    def __init__(self, bins: Sequence[BinSpec] = PAPER_BINS):
        super().__init__(bins)
        if self.names != COMPONENTS:
            raise ValueError(
                f"CoverageAccumulator bins must be named {COMPONENTS} in that order, got {self.names}"
            )

    def dcs(self, components: Iterable[str] = COMPONENTS, below: int | None = None) -> float:
        """DCS (percent) of a component subset: its share of joint bins hit (by ids < below only)."""
        components = tuple(components)
        return self._percent(int(self.occupied(components, below).sum()), components)

    def dcs_table(self, below: int | None = None) -> list[tuple[tuple[str, ...], float]]:
        """(components, DCS percent) for all 15 subsets in Table II order (ids < below only)."""
        return [(subset, self.dcs(subset, below)) for subset in PAPER_SUBSETS]

    def curve(
        self, sample_counts: Iterable[int], components: Iterable[str] = COMPONENTS
    ) -> list[tuple[int, float]]:
        """The samples-vs-coverage curve: (S, DCS percent using only sample ids below S) per S."""
        return self._curve(sample_counts, tuple(components))


def pair_bins(r: BinSpec = PAPER_BINS[0], theta: BinSpec = PAPER_BINS[1]) -> tuple[BinSpec, ...]:
    """The two-obstacle grid (r1, theta1, r2, theta2) built from one r and one theta `BinSpec`."""
    return tuple(
        dataclasses.replace(spec, name=f"{spec_name}{k}")
        for k in (1, 2)
        for spec_name, spec in (("r", r), ("theta", theta))
    )


class PairCoverageAccumulator(MinIdGrid):
    """Coverage of the (r, theta) of the two nearest obstacles seen at the same step.

    The paper's DCS scores obstacles one at a time; its closing section suggests joint coverage of
    two or more. Here a point is (r1, theta1, r2, theta2) of the nearest and second-nearest
    obstacle at a step (`pair_components`), so a dataset that shows one obstacle at a time scores
    0. Because r1 <= r2, only joint bins with r1's bin <= r2's bin can be hit; the score is the
    share of those (19 * 20 / 2 * 72 * 72 = 984,960 for the paper's bins). `update` swaps a pair
    given far-first.

    bins: four `BinSpec`s named r1, theta1, r2, theta2, the two r (and the two theta) alike except
    for their names (default `pair_bins()`).
    """

    def __init__(self, bins: Sequence[BinSpec] | None = None):
        super().__init__(pair_bins() if bins is None else bins)
        if self.names != PAIR_COMPONENTS:
            raise ValueError(
                f"PairCoverageAccumulator bins must be named {PAIR_COMPONENTS}, got {self.names}"
            )
        r1, theta1, r2, theta2 = self.bins
        if dataclasses.replace(r1, name="r2") != r2 or dataclasses.replace(theta1, name="theta2") != theta2:
            raise ValueError(
                "PairCoverageAccumulator: r1 and r2 (and theta1 and theta2) must share bounds and rule"
            )
        n_r, n_theta = r1.n_bins, theta1.n_bins
        self._reachable = n_r * (n_r + 1) // 2 * n_theta * n_theta

    def update(self, points: np.ndarray, sample_id: np.ndarray) -> None:
        """Add pairs (P, 4) r1, theta1, r2, theta2 with sample ids (P,); a pair with r1 > r2 is swapped."""
        points = np.asarray(points, dtype=np.float64)
        if points.ndim == 2 and points.shape[1] == 4:
            swap = points[:, 0] > points[:, 2]
            if swap.any():
                points = points.copy()
                points[swap] = points[swap][:, [2, 3, 0, 1]]
        super().update(points, sample_id)

    def _percent(self, hits: int, components: Iterable[str] | None) -> float:
        """hits as a percentage of the reachable joint bins (r1's bin <= r2's bin)."""
        return 100.0 * hits / self._reachable

    def dcs(self, below: int | None = None) -> float:
        """Two-obstacle coverage (percent of reachable bins hit, by ids < below only)."""
        return self._percent(int(self.occupied(None, below).sum()), None)

    def curve(self, sample_counts: Iterable[int]) -> list[tuple[int, float]]:
        """(S, two-obstacle coverage percent using only sample ids below S) per S."""
        return self._curve(sample_counts, None)
