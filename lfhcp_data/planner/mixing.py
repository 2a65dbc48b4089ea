"""Training batches mixed from several sources, in an order that is a function of the seed alone.

Each source has an endless item order, epoch after epoch, cut continuously (a batch may end one
epoch and begin the next). An epoch is a *sliding* chunk shuffle: the chunks in a random order,
and every item keyed by its chunk's rank plus a uniform draw in [0, window), served by key. At any
point the items come evenly from about ``window`` consecutive chunks of that order, so a loader
that caches ``window + CACHE_MARGIN`` decoded chunks decodes each chunk once per epoch, while a
batch mixes many windows. (The loader's ``ChunkShuffleSampler`` mixes 4 chunks: with a window's
50 samples adjacent in a dataset, as the paper's pipeline writes them, 2 or 3 windows a batch; on
the shared recording's dataset the validation loss after 400 steps of 512 was 0.0553 with it and
0.0538 with a window of 128 chunks.)

Batch k takes the next ``counts[i]`` items of every source i. The position reached in every source,
its *cursor* (epoch, offset), travels with each batch, so the training loop knows exactly where to
resume whatever the DataLoader prefetched.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.data import Dataset, Sampler

from lfhcp_data.loader import ForwardingLoader, LfHCPDataset, forwards_errors
from lfhcp_data.planner.sources import SplitSources, derived_seed

STREAM_PURPOSE = 100  # derived_seed(seed, STREAM_PURPOSE, i) orders source i
CACHE_MARGIN = 8  # decoded chunks a loader keeps beyond the shuffle window


class SourceStream:
    """The endless item order of one source: sliding chunk shuffles of ``window`` chunks, epoch 0, 1, 2, ..."""

    def __init__(self, dataset: LfHCPDataset, seed: int, window: int):
        self.seed, self.window = seed, window
        #: (n,) position of each item's chunk in the list of the source's chunks.
        self.item_chunk = np.unique(dataset.item_chunks(), return_inverse=True)[1]
        self._epoch, self._order = -1, np.zeros(0, np.int64)

    def order(self, epoch: int) -> np.ndarray:
        """(n,) int64 item indices of ``epoch`` (the last epoch asked for is kept)."""
        if epoch != self._epoch:
            rng = np.random.default_rng([self.seed, epoch])
            rank = rng.permutation(int(self.item_chunk.max()) + 1)
            key = rank[self.item_chunk] + rng.uniform(0, self.window, len(self.item_chunk))
            self._order, self._epoch = np.argsort(key, kind="stable"), epoch
        return self._order

    def take(self, cursor: tuple[int, int], count: int) -> tuple[np.ndarray, tuple[int, int]]:
        """The ``count`` items from ``cursor`` = (epoch, offset) on, and the cursor after them."""
        epoch, offset = cursor
        parts = []
        while count:
            order = self.order(epoch)
            part = order[offset : offset + count]
            parts.append(part)
            count, offset = count - len(part), offset + len(part)
            if offset == len(order):
                epoch, offset = epoch + 1, 0
        return np.concatenate(parts) if parts else np.zeros(0, np.int64), (epoch, offset)


@dataclass(frozen=True)
class BatchPlan:
    """Batch ``number``: item indices ``parts[i]`` of source i, and every source's cursor after it
    ((S, 2) int64: epoch, offset)."""

    number: int
    parts: tuple[np.ndarray, ...]
    cursors: np.ndarray


class MixedBatchSampler(Sampler[BatchPlan]):
    """Batches ``first .. last - 1`` of the mix, starting from ``cursors`` (S, 2) at batch ``first``."""

    def __init__(
        self,
        streams: Sequence[SourceStream],
        counts: Sequence[int],
        cursors: np.ndarray,
        first: int,
        last: int,
    ):
        self.streams, self.counts, self.cursors, self.first, self.last = (
            list(streams),
            list(counts),
            np.asarray(cursors, np.int64),
            first,
            last,
        )

    def __len__(self) -> int:
        return self.last - self.first

    def __iter__(self) -> Iterator[BatchPlan]:
        cursors = [(int(epoch), int(offset)) for epoch, offset in self.cursors]
        for number in range(self.first, self.last):
            parts = []
            for i, (stream, count) in enumerate(zip(self.streams, self.counts)):
                part, cursors[i] = stream.take(cursors[i], count)
                parts.append(part)
            yield BatchPlan(number, tuple(parts), np.asarray(cursors, np.int64))


class MixedDataset(Dataset):
    """Serves a BatchPlan as one loader batch (every source's items, source by source) plus
    ``number`` () and ``cursors`` (S, 2) int64."""

    def __init__(self, datasets: Sequence[LfHCPDataset]):
        self.datasets = list(datasets)

    def __len__(self) -> int:
        return sum(len(d) for d in self.datasets)

    @forwards_errors
    def __getitem__(self, plan: BatchPlan) -> dict[str, torch.Tensor]:
        parts = [d.batch(idx) for d, idx in zip(self.datasets, plan.parts) if len(idx)]
        batch = parts[0] if len(parts) == 1 else {k: torch.cat([p[k] for p in parts]) for k in parts[0]}
        return {**batch, "number": torch.tensor(plan.number), "cursors": torch.from_numpy(plan.cursors)}


def start_cursors(n_sources: int) -> np.ndarray:
    """(S, 2) int64 cursors at the start of epoch 0."""
    return np.zeros((n_sources, 2), np.int64)


def training_loader(
    sources: SplitSources,
    counts: Sequence[int],
    seed: int,
    window: int,
    cursors: np.ndarray,
    first: int,
    last: int,
    workers: int,
) -> ForwardingLoader:
    """A DataLoader of batches ``first .. last - 1`` (dicts as MixedDataset gives), resuming at ``cursors``;
    the sources' datasets should cache ``window + CACHE_MARGIN`` chunks. A worker's LfhcpError is raised
    as itself."""
    streams = [
        SourceStream(d, derived_seed(seed, STREAM_PURPOSE, i), window) for i, d in enumerate(sources.datasets)
    ]
    sampler = MixedBatchSampler(streams, counts, cursors, first, last)
    # Its own generator: iterating a DataLoader otherwise draws its workers' base seed from torch's
    # default generator, which dropout uses, so a resumed run would be one draw off.
    return ForwardingLoader(
        MixedDataset(sources.datasets),
        batch_size=None,
        sampler=sampler,
        num_workers=workers,
        generator=torch.Generator().manual_seed(seed),
    )
