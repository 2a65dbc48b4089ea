"""The order sequences are exported in: split by split, so every split is one contiguous range.

LeRobot names its splits as episode ranges (``"train": "0:812"``) and the Hugging Face layout gives
each split its own files, so both exports write the sequences of ``train``, ``val`` and ``test``
(``lfhcp_data.dataset.splits`` with the dataset's split defaults, exactly as ``LfHCPDataset``
splits) and then ``gap``: the sequences of the windows the split rule drops so that no two splits
share odometry (``LfHCPDataset(split="all")`` has them too). Within a split, sequences keep their
ascending ids, so reading them chunk by chunk decodes each chunk about once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.dataset.info import SPLITS
from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.dataset.splits import split_windows, windows_of
from lfhcp_data.layout import SAMPLES_FILE

GAP = "gap"
EXPORT_SPLITS = (*SPLITS, GAP)


@dataclass(frozen=True)
class ExportOrder:
    """Export position -> sequence id, and each split's range of positions."""

    sequences: np.ndarray
    """(n,) int64: the sequence id exported at each position."""
    bounds: dict[str, tuple[int, int]]
    """Split name -> [start, stop) positions, in EXPORT_SPLITS order, empty splits included."""

    def split_at(self, positions: np.ndarray) -> np.ndarray:
        """(m,) object array: the split name of each export position (m,)."""
        names = np.array(EXPORT_SPLITS, dtype=object)
        stops = np.array([self.bounds[name][1] for name in EXPORT_SPLITS])
        return names[np.searchsorted(stops, np.asarray(positions), side="right")]


def export_order(dataset: Dataset) -> ExportOrder:
    """The export order of a published dataset (see the module docstring)."""
    samples = dataset.samples(["window_id", "recording", "base_step"])
    window_id = samples.column("window_id").to_numpy()
    ids, recording, base = windows_of(
        window_id,
        samples.column("recording").to_numpy(),
        samples.column("base_step").to_numpy(),
        f"{dataset.url}/{SAMPLES_FILE}",
    )
    chosen = split_windows(ids, recording, base, dataset.info.splits)
    assigned = np.zeros(len(window_id), dtype=bool)
    parts, bounds, start = [], {}, 0
    for name in SPLITS:
        members = np.flatnonzero(np.isin(window_id, chosen[name]))
        assigned[members] = True
        parts.append(members)
        bounds[name] = (start, start + len(members))
        start += len(members)
    parts.append(np.flatnonzero(~assigned))
    bounds[GAP] = (start, len(window_id))
    return ExportOrder(np.concatenate(parts).astype(np.int64), bounds)
