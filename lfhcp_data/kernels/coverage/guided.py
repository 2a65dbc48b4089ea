"""Coverage-guided choice of a window's samples: which of a pool of candidate samples fill the most
coverage bins the dataset has not covered yet.

A candidate is one valid draw of g(K) for a window (all its critical obstacles); its bin set is
the sorted, unique joint (r, theta, s, psi) bins its critical obstacles hit at the scan steps
(`candidate_bins`, the coverage stage's components and bins). `greedy_choice` keeps ``count`` of a
window's candidates, one at a time, each the one adding the most bins not yet covered (ties: the
lowest candidate), against the bins the windows before it already cover; it never returns a set
covering fewer new bins than candidates 0 ... count - 1 (plain greedy alone does not promise that),
and returns those instead. The caller walks the windows in a fixed order, marking what each
window's choice covers, so the result depends on neither workers nor task split.

Pure numpy, no I/O.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfhcp_data.kernels.coverage.bins import PAPER_BINS, BinSpec, flat_bins
from lfhcp_data.kernels.coverage.components import obstacle_components


@dataclass(frozen=True)
class BinSets:
    """C candidates' bin sets, concatenated: candidate c holds ``values[offsets[c]:offsets[c + 1]]``.

    offsets (C + 1,) int64, starting at 0, non-decreasing; values (offsets[-1],) int32, sorted and
    unique within each candidate: flat C-order joint bins.
    """

    offsets: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, candidate: int) -> np.ndarray:
        """The bins (k,) int32 of one candidate."""
        return self.values[self.offsets[candidate] : self.offsets[candidate + 1]]

    def union(self, candidates: Sequence[int] | np.ndarray) -> np.ndarray:
        """Sorted unique bins (k,) int32 of several candidates together."""
        parts = [self[int(c)] for c in candidates]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, np.int32)


def candidate_bins(
    poses: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    radius: float,
    bins: Sequence[BinSpec] = PAPER_BINS,
) -> BinSets:
    """The bin sets of C candidates of one window.

    poses (S, 3): robot x, y (m), yaw (rad) at the S scan steps, window frame; positions (C, M, S, 2)
    m and velocities (C, M, S, 2) m/s: the M critical obstacles of each candidate at those steps,
    window frame; radius: obstacle radius (m); bins: the four components' `BinSpec`s (Table I's by
    default). Obstacle-steps with a component out of bounds hit no bin.
    """
    poses = np.asarray(poses, dtype=np.float64)
    positions = np.asarray(positions, dtype=np.float64)
    velocities = np.asarray(velocities, dtype=np.float64)
    if positions.ndim != 4 or positions.shape[-1] != 2 or positions.shape != velocities.shape:
        raise ValueError(
            f"positions and velocities must have the same shape (C, M, S, 2), got {positions.shape} and {velocities.shape}"
        )
    if poses.shape != (positions.shape[2], 3):
        raise ValueError(f"poses must have shape ({positions.shape[2]}, 3), got {poses.shape}")
    n_candidates = positions.shape[0]
    points = np.stack(obstacle_components(poses, positions, velocities, radius), axis=-1).reshape(-1, 4)
    binned = flat_bins(points, bins)
    owner = np.repeat(np.arange(n_candidates, dtype=np.int64), points.shape[0] // max(n_candidates, 1))
    n_bins = int(np.prod([b.n_bins for b in bins]))
    keys = np.unique(owner[binned.kept] * n_bins + binned.flat[binned.kept])
    candidate, values = np.divmod(keys, n_bins)
    offsets = np.searchsorted(candidate, np.arange(n_candidates + 1), side="left").astype(np.int64)
    return BinSets(offsets, values.astype(np.int32))


def greedy_choice(sets: BinSets, covered: np.ndarray, count: int) -> np.ndarray:
    """``count`` candidates (count,) int64 of ``sets``, in the order picked (module docstring).

    covered (N,) bool: the joint bins already covered (not changed). Each pick is the candidate
    adding the most bins outside ``covered`` and the earlier picks, ties to the lowest index; if
    the picks together add fewer bins than candidates 0 ... count - 1, those are returned instead.
    """
    n = len(sets)
    if not 1 <= count <= n:
        raise ValueError(f"count must be in [1, {n}] (the candidates given), got {count}")
    owner = np.repeat(np.arange(n), np.diff(sets.offsets))
    distinct, local = np.unique(sets.values, return_inverse=True)
    start = covered[distinct]
    seen = start.copy()
    picked = np.zeros(n, dtype=bool)
    order = np.empty(count, dtype=np.int64)
    for k in range(count):
        gain = np.bincount(owner[~seen[local]], minlength=n)
        gain[picked] = -1
        best = int(np.argmax(gain))
        order[k], picked[best] = best, True
        seen[local[sets.offsets[best] : sets.offsets[best + 1]]] = True
    first = np.zeros_like(seen)
    first[local[: sets.offsets[count]]] = True
    if int((first & ~start).sum()) > int((seen & ~start).sum()):
        return np.arange(count, dtype=np.int64)
    return order
