"""``LfHCPDataset``: the planner's training samples (docs/method.md section 7) from a published dataset.

One item is the view a planner has at step t of a sequence (steps are the 47 scans at 10 Hz)::

    scans           (history, 720) float32, m    scans[t - history + 1 .. t]   (5000 mm -> 5.0 m)
    past_actions    (history, 2)   float32       cmd[t - history .. t - 1]     (v m/s, omega rad/s)
    goal            (2,)           float32       goal[t]                      (unit vector, robot frame)
    future_actions  (horizon, 2)   float32       cmd[t .. t + horizon - 1]     (the target)
    sequence, step  ()             int64         where the item comes from

for every t in ``history .. 47 - horizon`` (38 items per sequence with the defaults 5 and 5), built
from a sliding index over the split's sequences. Splits are by window with a gap
(``lfhcp_data.dataset.splits``), so no odometry is shared between train, val and test.

Speed: items are served from whole decoded Zarr chunks (``rows_per_chunk`` sequences of scans,
cmd and goal) kept in a small per-process LRU cache.
``ChunkShuffleSampler`` orders items so that a batch touches few chunks (chunk order shuffled, then
items shuffled within groups of ``mix_chunks`` chunks); ``ChunkBatchSampler`` cuts batches so that
each DataLoader worker decodes only its own chunks; ``batch`` gathers a whole batch with numpy into
one buffer. ``dataloader()`` puts these together. Stores are opened lazily in the process that
reads, so the dataset pickles into ``DataLoader(num_workers > 0)`` workers.

Errors: a bad chunk is an InputError naming the array and the file, in the main process and in a
worker alike. torch re-raises a worker's exception as a RuntimeError quoting the worker's traceback,
so ``dataloader()`` is a :class:`ForwardingLoader`, whose workers hand an LfhcpError back whole.
"""

from __future__ import annotations

import functools
import os
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar, cast

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler, get_worker_info

from lfhcp_data.dataset.format import BEAMS, MM_PER_M, SEQUENCE_KINDS, STEPS
from lfhcp_data.dataset.info import SPLITS, SplitDefaults
from lfhcp_data.dataset.reader import CheckedArrays, as_dataset
from lfhcp_data.dataset.reader import Dataset as OpenedDataset
from lfhcp_data.dataset.splits import split_windows, windows_of
from lfhcp_data.errors import InputError, LfhcpError
from lfhcp_data.layout import SAMPLES_FILE

READ_ARRAYS = ("scans", "cmd", "goal")
FORWARDING = "_forwards_errors"  # set on a ForwardingLoader worker's copy of the dataset
GetItem = TypeVar("GetItem", bound=Callable[..., Any])


class WorkerFailure:
    """An LfhcpError a ForwardingLoader's worker raised, sent to the main process as that batch."""

    def __init__(self, error: LfhcpError):
        self.error = error


def forwards_errors(getitem: GetItem) -> GetItem:
    """Decorate a Dataset's ``__getitem__`` so that in a ForwardingLoader's worker an LfhcpError it raises
    becomes the batch (a WorkerFailure, which the loader raises as itself); anywhere else it is raised."""

    @functools.wraps(getitem)
    def wrapper(self: Any, index: Any) -> Any:
        if not getattr(self, FORWARDING, False):
            return getitem(self, index)
        try:
            return getitem(self, index)
        except LfhcpError as exc:
            return WorkerFailure(exc)

    return cast(GetItem, wrapper)


def _forward_in_worker(init: Callable[[int], None] | None, worker_id: int) -> None:
    """A ForwardingLoader's ``worker_init_fn``: mark this worker's dataset, then run the caller's own."""
    info = get_worker_info()
    if info is not None:
        setattr(info.dataset, FORWARDING, True)
    if init is not None:
        init(worker_id)


class ForwardingLoader(DataLoader):
    """A DataLoader whose workers hand an LfhcpError (a missing or corrupt chunk) back whole: iterating
    raises it as itself, the one line a user sees, never torch's RuntimeError quoting the worker's
    traceback. The dataset's ``__getitem__`` is decorated with :func:`forwards_errors`."""

    def __init__(
        self, dataset: Dataset, *, worker_init_fn: Callable[[int], None] | None = None, **kwargs: Any
    ):
        """``kwargs`` go to DataLoader; ``worker_init_fn`` still runs in every worker."""
        init = functools.partial(_forward_in_worker, worker_init_fn)
        super().__init__(dataset, worker_init_fn=init, **kwargs)

    def __iter__(self) -> Iterator[Any]:  # type: ignore[override]
        for batch in super().__iter__():
            if isinstance(batch, WorkerFailure):
                raise batch.error
            yield batch


class LfHCPDataset(Dataset):
    """Planner training items of one split of a published lfhcp dataset (see the module docstring).

    ``path_or_url``: a version folder or fsspec URL (``s3://bucket/prefix/1.0.0``), or an opened
    ``Dataset`` (``lfhcp_data.dataset.publish.run_dataset`` opens a run's render output). ``split``: train,
    val, test or all. ``fractions`` / ``seed`` / ``block_steps`` override the dataset's split
    defaults (``dataset.json`` ``splits``). ``kinds``: keep only sequences of these
    ``samples.parquet`` kinds (critical, open_space; default all), after splitting, so the split of
    the windows is the same whatever the kinds. ``storage_options`` go to fsspec. ``cache_chunks``:
    decoded chunks kept per process (each about 2.3 MB with the default 32 sequences a chunk).
    """

    def __init__(
        self,
        path_or_url: str | os.PathLike[str] | OpenedDataset,
        split: str = "train",
        history: int = 5,
        horizon: int = 5,
        *,
        fractions: dict[str, float] | None = None,
        seed: int | None = None,
        block_steps: int | None = None,
        kinds: Sequence[str] | None = None,
        storage_options: dict[str, Any] | None = None,
        cache_chunks: int = 4,
    ):
        self.dataset = as_dataset(path_or_url, storage_options)
        info = self.dataset.info
        if split not in (*SPLITS, "all"):
            raise InputError(
                "LfHCPDataset", "split", f"{split!r} is not a split", "use train, val, test or all"
            )
        if history < 1 or horizon < 1 or history + horizon > STEPS:
            raise InputError(
                "LfHCPDataset",
                "history",
                f"history {history} + horizon {horizon} must be >= 1 each and <= {STEPS}",
                "use e.g. history=5, horizon=5",
            )
        if kinds is not None and (not kinds or set(kinds) - set(SEQUENCE_KINDS)):
            raise InputError(
                "LfHCPDataset",
                "kinds",
                f"{list(kinds)} is not a non-empty list of sequence kinds",
                f"use some of {', '.join(SEQUENCE_KINDS)}",
            )
        overrides = {
            k: v
            for k, v in (("fractions", fractions), ("seed", seed), ("block_steps", block_steps))
            if v is not None
        }
        try:
            self.splits = SplitDefaults.model_validate({**info.splits.model_dump(), **overrides})
        except ValueError as exc:
            raise InputError(
                "LfHCPDataset",
                "fractions",
                str(exc).splitlines()[-1],
                "give train, val and test fractions summing to 1",
            ) from None
        self.split, self.history, self.horizon = split, history, horizon
        self.rows_per_chunk = info.rows_per_chunk
        self.cache_chunks = max(1, cache_chunks)

        samples = self.dataset.samples(
            ["window_id", "recording", "base_step", *(["kind"] if kinds is not None else [])]
        )
        window_id = samples.column("window_id").to_numpy()
        if split == "all":
            self.sequences = np.arange(samples.num_rows, dtype=np.int64)
        else:
            ids, rec, base = windows_of(
                window_id,
                samples.column("recording").to_numpy(),
                samples.column("base_step").to_numpy(),
                f"{self.dataset.url}/{SAMPLES_FILE}",
            )
            chosen = split_windows(ids, rec, base, self.splits)[split]
            self.sequences = np.flatnonzero(np.isin(window_id, chosen)).astype(np.int64)
        if kinds is not None:
            kind = samples.column("kind").to_numpy(zero_copy_only=False)
            self.sequences = self.sequences[np.isin(kind[self.sequences], list(kinds))]
        self.windows = np.unique(window_id[self.sequences])
        #: (S,) current steps t of the items of one sequence.
        self.steps = np.arange(history, STEPS - horizon + 1, dtype=np.int64)
        self._arrays: CheckedArrays | None = None
        self._cache: OrderedDict[int, dict[str, np.ndarray]] = OrderedDict()
        self._pid = -1

    def __len__(self) -> int:
        return len(self.sequences) * len(self.steps)

    def __getstate__(self) -> dict[str, Any]:
        # Open arrays and decoded chunks stay behind; each worker opens its own on first use.
        return {**self.__dict__, "_arrays": None, "_cache": OrderedDict(), "_pid": -1}

    def locate(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sequence ids, current steps t) of item indices; both shaped like ``index``."""
        index = np.asarray(index, dtype=np.int64)
        if index.size and (index.min() < 0 or index.max() >= len(self)):
            raise IndexError(f"item index out of range 0 .. {len(self) - 1}")
        per = len(self.steps)
        return self.sequences[index // per], self.steps[index % per]

    def item_chunks(self) -> np.ndarray:
        """(len(self),) chunk index of every item (chunk = sequence // rows_per_chunk), non-decreasing."""
        return np.repeat(self.sequences // self.rows_per_chunk, len(self.steps))

    @forwards_errors
    def __getitem__(self, index: int | Sequence[int] | np.ndarray) -> dict[str, torch.Tensor]:
        """One item, or with a sequence of indices a whole batch (each value gains a leading batch axis)."""
        if torch.is_tensor(index):
            index = index.tolist()
        if isinstance(index, (Sequence, np.ndarray)):
            return self.batch(index)
        return {k: v[0] for k, v in self.batch([index]).items()}

    def __getitems__(self, indices: Sequence[int]) -> list[dict[str, torch.Tensor]]:
        """Items for a plain ``DataLoader(dataset, batch_size=...)``: gathered as one batch, then split."""
        batch = self.batch(indices)
        return [{k: v[i] for k, v in batch.items()} for i in range(len(indices))]

    def batch(self, indices: Sequence[int] | np.ndarray) -> dict[str, torch.Tensor]:
        """The items at ``indices`` as one batch of B items, gathered chunk by chunk with numpy.

        scans (B, history, 720) float32 m, past_actions (B, history, 2), goal (B, 2),
        future_actions (B, horizon, 2), sequence (B,) int64, step (B,) int64.
        """
        seq, t = self.locate(np.asarray(indices))
        b, h, f = len(seq), self.history, self.horizon
        # Every float tensor is a view of one buffer, the two int64 ones of another, so a worker
        # hands the batch to the main process as two shared-memory blocks instead of six.
        floats = torch.empty(b * (h * BEAMS + 2 * h + 2 + 2 * f), dtype=torch.float32)
        ints = torch.stack([torch.from_numpy(seq), torch.from_numpy(t)])
        sizes = [b * h * BEAMS, b * h * 2, b * 2, b * f * 2]
        scans_t, past_t, goal_t, future_t = (
            part.view(shape)
            for part, shape in zip(torch.split(floats, sizes), [(b, h, BEAMS), (b, h, 2), (b, 2), (b, f, 2)])
        )
        scans, past, goal, future = scans_t.numpy(), past_t.numpy(), goal_t.numpy(), future_t.numpy()
        chunk = seq // self.rows_per_chunk
        for c in np.unique(chunk):
            sel = np.flatnonzero(chunk == c)
            data = self._chunk(int(c))
            row = (seq[sel] - c * self.rows_per_chunk)[:, None]
            ts = t[sel][:, None]
            scans[sel] = data["scans"][row, ts + np.arange(1 - h, 1)]
            past[sel] = data["cmd"][row, ts + np.arange(-h, 0)]
            goal[sel] = data["goal"][row[:, 0], ts[:, 0]]
            future[sel] = data["cmd"][row, ts + np.arange(f)]
        scans /= np.float32(MM_PER_M)  # mm -> m
        return {
            "scans": scans_t,
            "past_actions": past_t,
            "goal": goal_t,
            "future_actions": future_t,
            "sequence": ints[0],
            "step": ints[1],
        }

    def _chunk(self, c: int) -> dict[str, np.ndarray]:
        """Decoded scans (R, 47, 720) uint16, cmd (R, 47, 2) and goal (R, 47, 2) of chunk ``c`` (LRU cached)."""
        if self._pid != os.getpid():
            self._arrays = (
                self.dataset.arrays()
            )  # metadata checked against format v1 in every process that reads
            self._cache.clear()
            self._pid = os.getpid()
        if c in self._cache:
            self._cache.move_to_end(c)
            return self._cache[c]
        a, b = c * self.rows_per_chunk, (c + 1) * self.rows_per_chunk
        arrays = self._arrays
        if arrays is None:  # set above for this process
            raise RuntimeError("the loader's arrays are not open")
        data = self._cache[c] = arrays.rows(READ_ARRAYS, a, b)
        if len(self._cache) > self.cache_chunks:
            self._cache.popitem(last=False)
        return data

    def sampler(
        self, shuffle: bool = True, seed: int = 0, mix_chunks: int | None = None
    ) -> ChunkShuffleSampler:
        """A ChunkShuffleSampler over this dataset (``mix_chunks`` defaults to ``cache_chunks``)."""
        return ChunkShuffleSampler(
            self, shuffle=shuffle, seed=seed, mix_chunks=mix_chunks or self.cache_chunks
        )

    def dataloader(
        self,
        batch_size: int = 256,
        num_workers: int = 2,
        shuffle: bool = True,
        seed: int = 0,
        drop_last: bool = False,
        **kwargs: Any,
    ) -> ForwardingLoader:
        """A DataLoader of batches (dicts as in ``batch``) in ChunkShuffleSampler order; an error a worker
        meets is raised as itself (a ForwardingLoader).

        Batches come from a ChunkBatchSampler dealt to the ``num_workers`` workers so each decodes
        only its own chunks, and each worker gathers a batch with one ``batch`` call (the DataLoader
        runs with ``batch_size=None``: no per-item collation). Call ``loader.sampler.set_epoch(e)``
        before epoch e for a new order. ``kwargs`` go to DataLoader.
        """
        batches = ChunkBatchSampler(
            self.sampler(shuffle, seed), batch_size, workers=max(1, num_workers), drop_last=drop_last
        )
        return ForwardingLoader(self, batch_size=None, sampler=batches, num_workers=num_workers, **kwargs)


class ChunkShuffleSampler(Sampler[int]):
    """Item indices chunk by chunk: chunk order shuffled, then items shuffled within each group of
    ``mix_chunks`` consecutive chunks of that order, so a batch decodes at most a few chunks.

    Deterministic for (seed, epoch); call ``set_epoch`` between epochs for a new order.
    """

    def __init__(self, dataset: LfHCPDataset, shuffle: bool = True, seed: int = 0, mix_chunks: int = 4):
        self.n = len(dataset)
        self.shuffle, self.seed, self.mix_chunks, self.epoch = shuffle, seed, max(1, mix_chunks), 0
        # Items of one sequence are contiguous and sequences ascend, so each chunk's items are a range.
        self.chunk_ids, first_sequence = np.unique(
            dataset.sequences // dataset.rows_per_chunk, return_index=True
        )
        self.bounds = np.append(
            first_sequence * len(dataset.steps), self.n
        )  # chunk k: items bounds[k] .. bounds[k+1]-1

    def set_epoch(self, epoch: int) -> None:
        """Use the order of another epoch."""
        self.epoch = epoch

    def __len__(self) -> int:
        return self.n

    def order(self) -> tuple[np.ndarray, np.random.Generator | None]:
        """This epoch's chunk order (positions into the chunk list) and the generator that made it."""
        if not self.shuffle:
            return np.arange(len(self.chunk_ids)), None
        rng = np.random.default_rng([self.seed, self.epoch])
        return rng.permutation(len(self.chunk_ids)), rng

    def groups(self, order: np.ndarray, rng: np.random.Generator | None) -> list[np.ndarray]:
        """Item indices of chunks in ``order``, in groups of ``mix_chunks`` chunks, each group shuffled."""
        groups = []
        for g in range(0, len(order), self.mix_chunks):
            items = np.concatenate(
                [np.arange(self.bounds[k], self.bounds[k + 1]) for k in order[g : g + self.mix_chunks]]
            )
            if rng is not None:
                rng.shuffle(items)
            groups.append(items)
        return groups

    def __iter__(self) -> Iterator[int]:
        for items in self.groups(*self.order()):
            yield from items.tolist()


class ChunkBatchSampler(Sampler[list[int]]):
    """Batches of a ChunkShuffleSampler's order, dealt so DataLoader workers do not share chunks.

    A DataLoader hands batch k to worker k % workers. The epoch's shuffled chunks are dealt
    round-robin into ``workers`` streams, each grouped and shuffled like ChunkShuffleSampler, and
    batch k is cut from stream k % workers, so each worker decodes only the chunks of its own stream
    (half the decoding with two workers). Streams differ by at most one chunk, whose batches come
    last; each stream ends with its own partial batch unless ``drop_last``.
    """

    def __init__(
        self, sampler: ChunkShuffleSampler, batch_size: int, workers: int = 1, drop_last: bool = False
    ):
        self.sampler, self.batch_size, self.workers, self.drop_last = (
            sampler,
            batch_size,
            max(1, workers),
            drop_last,
        )

    def set_epoch(self, epoch: int) -> None:
        """Use the order of another epoch."""
        self.sampler.set_epoch(epoch)

    def _streams(self) -> list[list[np.ndarray]]:
        order, rng = self.sampler.order()
        streams = []
        for w in range(self.workers):
            groups = self.sampler.groups(
                order[w :: self.workers], rng
            )  # chunks dealt one by one: streams differ by <= 1 chunk
            items = np.concatenate(groups) if groups else np.zeros(0, np.int64)
            cut = range(
                0, len(items) - (len(items) % self.batch_size if self.drop_last else 0), self.batch_size
            )
            streams.append([items[i : i + self.batch_size] for i in cut])
        return streams

    def __len__(self) -> int:
        order, _ = self.sampler.order()
        sizes = np.diff(self.sampler.bounds)
        items = [int(sizes[order[w :: self.workers]].sum()) for w in range(self.workers)]
        return sum(n // self.batch_size if self.drop_last else -(-n // self.batch_size) for n in items)

    def __iter__(self) -> Iterator[list[int]]:
        streams = self._streams()
        for k in range(max((len(s) for s in streams), default=0)):
            for stream in streams:
                if k < len(stream):
                    yield stream[k].tolist()
