"""Dataset Coverage Score kernels (docs/method.md section 8): pure numpy, no I/O.

The coverage stage turns every critical obstacle at every rendered step into the four components
r, theta, s, psi (`obstacle_components`), stacks them as points (P, 4) and streams them, shard by
shard, into a `CoverageAccumulator`; shards can be reduced in parallel with `merge`. The
accumulator keeps one int32 per joint bin (the smallest sample id that hit it), from which come
the DCS of all 15 component subsets (`dcs_table`, the paper's Table II) and the samples-vs-coverage
curve (`curve`). `pair_components` and `PairCoverageAccumulator` do the same for the two nearest
obstacles at a step; `shift_bearings` turns bearings and headings by a window's world yaw for the
authors'-frame diagnostic. The coverage-guided choice of samples is
`lfhcp_data.kernels.coverage.guided`.

Example::

    acc = CoverageAccumulator()
    for pose, pos, vel, radius, sample_id in shards:  # (n, T, 3), (n, K, T, 2) x 2, (n, K), (n,)
        critical = ...  # (n, K) bool from obstacle_kind == 1
        parts = obstacle_components(pose[:, None], pos, vel, radius[..., None])  # 4 x (n, K, T)
        points = np.stack(parts, axis=-1)[critical]  # (n_critical, T, 4)
        ids = np.broadcast_to(sample_id[:, None, None], critical.shape + (pose.shape[1],))[critical]
        acc.update(points.reshape(-1, 4), ids.reshape(-1))
    acc.dcs_table(), acc.curve([1, 2, 5, 10, 20, 50])
"""

from __future__ import annotations

from lfhcp_data.kernels.coverage.accumulators import (
    COMPONENTS,
    PAIR_COMPONENTS,
    PAPER_SUBSETS,
    CoverageAccumulator,
    PairCoverageAccumulator,
    pair_bins,
)
from lfhcp_data.kernels.coverage.bins import AUTHORS_BINS, EDGE_TOLERANCE, PAPER_BINS, BinSpec
from lfhcp_data.kernels.coverage.components import obstacle_components, pair_components, shift_bearings
from lfhcp_data.kernels.coverage.grid import NEVER, MinIdGrid

__all__ = [
    "AUTHORS_BINS",
    "COMPONENTS",
    "EDGE_TOLERANCE",
    "NEVER",
    "PAIR_COMPONENTS",
    "PAPER_BINS",
    "PAPER_SUBSETS",
    "BinSpec",
    "CoverageAccumulator",
    "MinIdGrid",
    "PairCoverageAccumulator",
    "obstacle_components",
    "pair_bins",
    "pair_components",
    "shift_bearings",
]
