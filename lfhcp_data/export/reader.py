"""Rows of a published dataset's arrays by sequence id, decoded one Zarr chunk at a time."""

from __future__ import annotations

import numpy as np

from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.store.arrays import array


class ChunkReader:
    """Reads rows of ``dataset.zarr`` arrays, decoding whole chunks and keeping only the last one.

    Exports ask for ascending runs of sequence ids, so each chunk (``rows_per_chunk`` sequences)
    is decoded about once; memory holds one decoded chunk of every array named plus the rows
    returned, never the dataset.
    """

    def __init__(self, dataset: Dataset, names: tuple[str, ...]):
        self._checked = dataset.arrays()  # every chunk checked present and intact as it is read
        self._arrays = {name: array(self._checked.group, name) for name in names}
        self._rows_per_chunk = dataset.info.rows_per_chunk
        self._chunk_index = -1
        self._chunk: dict[str, np.ndarray] = {}

    def rows(self, sequences: np.ndarray) -> dict[str, np.ndarray]:
        """Array name -> (m, *trailing) rows of ``sequences`` (m,) int64, in the array's dtype."""
        sequences = np.asarray(sequences, dtype=np.int64)
        out = {
            name: np.empty((len(sequences), *array.shape[1:]), dtype=array.dtype)
            for name, array in self._arrays.items()
        }
        chunk_of = sequences // self._rows_per_chunk
        for c in dict.fromkeys(chunk_of.tolist()):  # chunks in the order first asked for
            picked = np.flatnonzero(chunk_of == c)
            chunk = self._load(c)
            local = sequences[picked] - c * self._rows_per_chunk
            for name, rows in out.items():
                rows[picked] = chunk[name][local]
        return out

    def _load(self, c: int) -> dict[str, np.ndarray]:
        """Every array's rows of chunk ``c``, decoded (the last chunk is kept)."""
        if c != self._chunk_index:
            a, b = c * self._rows_per_chunk, (c + 1) * self._rows_per_chunk
            self._chunk = self._checked.rows(self._arrays, a, min(b, self._checked.layout.n_sequences))
            self._chunk_index = c
        return self._chunk
