"""Train / val / test splits by window, with a gap so that no two splits share odometry.

Two windows overlap when they come from the same recording and their base steps differ by less
than 249 odometry steps (a window spans offsets -8 .. +240). Splitting sequences at random would put
samples of one window, and near-identical neighbouring windows, on both sides. Instead:

1. Windows are grouped into blocks of ``block_steps`` odometry steps of their recording
   (block = base_step // block_steps).
2. Blocks are shuffled with ``seed`` and dealt, in that order, to the split furthest below its
   target share of windows (ties: train, val, test).
3. The gap: test keeps all its windows; a val window within ``gap_steps`` of a test window is
   dropped; a train window within ``gap_steps`` of a kept val or test window is dropped.

The result depends only on the windows, the fractions, the seed and the two step counts.
"""

from __future__ import annotations

import numpy as np

from lfhcp_data.dataset.info import SPLITS, SplitDefaults
from lfhcp_data.errors import InputError

#: Recording offset in the combined sort key; far above any base step, so keys of two recordings
#: are never within a gap of each other.
RECORDING_STRIDE = 1 << 40
PRIORITY = ("test", "val", "train")


def split_windows(
    window_id: np.ndarray, recording: np.ndarray, base_step: np.ndarray, splits: SplitDefaults
) -> dict[str, np.ndarray]:
    """Split name -> sorted window ids, for windows given as parallel arrays (one entry per window).

    ``window_id``, ``recording``, ``base_step``: (W,) integer arrays of distinct windows.
    """
    window_id = np.asarray(window_id, np.int64)
    key = np.asarray(recording, np.int64) * RECORDING_STRIDE + np.asarray(base_step, np.int64)
    block = (
        np.asarray(recording, np.int64) * RECORDING_STRIDE
        + np.asarray(base_step, np.int64) // splits.block_steps
    )
    blocks, block_of, sizes = np.unique(block, return_inverse=True, return_counts=True)
    order = np.random.default_rng(splits.seed).permutation(len(blocks))
    target = {name: splits.fractions[name] * len(window_id) for name in SPLITS}
    assigned = dict.fromkeys(SPLITS, 0)
    split_of_block = np.empty(len(blocks), dtype=np.int8)
    for b in order:
        name = max(SPLITS, key=lambda s: (target[s] - assigned[s], -SPLITS.index(s)))
        split_of_block[b] = SPLITS.index(name)
        assigned[name] += int(sizes[b])
    split_of = split_of_block[block_of]

    kept: dict[str, np.ndarray] = {}
    claimed = np.zeros(0, np.int64)  # sorted keys of windows kept in higher-priority splits
    for name in PRIORITY:
        mine = np.flatnonzero(split_of == SPLITS.index(name))
        keep = _far_from(key[mine], claimed, splits.gap_steps)
        kept[name] = np.sort(window_id[mine[keep]])
        claimed = np.sort(np.concatenate([claimed, key[mine[keep]]]))
    return {name: kept[name] for name in SPLITS}


def _far_from(keys: np.ndarray, claimed: np.ndarray, gap: int) -> np.ndarray:
    """(len(keys),) bool: whether each key is at least ``gap`` away from every claimed key."""
    if len(claimed) == 0:
        return np.ones(len(keys), bool)
    pos = np.searchsorted(claimed, keys)
    after = np.abs(claimed[np.minimum(pos, len(claimed) - 1)] - keys)
    before = np.abs(keys - claimed[np.maximum(pos - 1, 0)])
    return np.minimum(after, before) >= gap


def windows_of(
    window_id: np.ndarray, recording: np.ndarray, base_step: np.ndarray, file: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct windows of per-sequence columns, refusing a window with two origins.

    Inputs: (n,) arrays from ``samples.parquet``; outputs: (W,) arrays sorted by window id.
    """
    ids, first = np.unique(window_id, return_index=True)
    rec, base = np.asarray(recording)[first], np.asarray(base_step)[first]
    inverse = np.searchsorted(ids, window_id)
    bad = (np.asarray(recording) != rec[inverse]) | (np.asarray(base_step) != base[inverse])
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(
            file,
            "window_id",
            "one window id with two (recording, base_step) origins",
            "re-render the dataset",
            row=row,
        )
    return ids, rec, base
