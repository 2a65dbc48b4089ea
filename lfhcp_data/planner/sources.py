"""The planner's data: one split of several published datasets, as weighted sources of loader items.

A source is one ``LfHCPDataset`` (a dataset's split, restricted to some sequence kinds). With no
``kind_weights`` each dataset is one source over ``kinds``; with them, one source per (dataset,
kind). A source's weight is its dataset's share (``dataset_weights``, or in proportion to the
datasets' items) times its kind's share within the dataset (``kind_weights``, or 1), and every
training batch takes a fixed number of items from each source, apportioned from the weights.

Validation and test read the same sources of their splits: validation a fixed seeded subset
apportioned the same way, test every item (or a seeded subset of ``test_batches`` batches).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.dataset.format import ARRAY_SPECS, BEAMS, STEPS
from lfhcp_data.dataset.reader import Dataset, as_dataset
from lfhcp_data.dataset.verify import shard_problems
from lfhcp_data.errors import InputError
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.planner.batches import PlannerBatch

PLANNER_ARRAYS = ("scans", "cmd", "goal")  # what a planner item is made of


def derived_seed(seed: int, *purpose: int) -> int:
    """An independent 63-bit seed for one use of the run's ``seed`` (streams, subsets, generators)."""
    return int(np.random.SeedSequence([seed, *purpose]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def check_planner_fields(dataset: Dataset) -> None:
    """Refuse a dataset whose arrays cannot make planner items (scans, cmd, goal of format v1)."""
    for name in PLANNER_ARRAYS:
        spec, info = ARRAY_SPECS[name], dataset.info.arrays.get(name)
        expected = [dataset.info.counts.sequences, *spec.trailing]
        if info is None:
            raise InputError(
                f"{dataset.url}/dataset.json",
                f"arrays.{name}",
                "missing: the planner needs scans, cmd and goal",
                "train on a dataset published by lfhcp-data publish",
            )
        if info.dtype != spec.dtype or info.shape != expected:
            raise InputError(
                f"{dataset.url}/dataset.json",
                f"arrays.{name}",
                f"{info.dtype} {info.shape}, expected {spec.dtype} {expected} ({STEPS} scans of {BEAMS} beams)",
                "train on a dataset of format lfhcp-dataset/1",
            )


def check_shards(data: LfHCPDataset) -> None:
    """Refuse a shard file missing, or a chunk absent from its shard's index, among the shards holding
    ``data``'s sequences (of scans, cmd and goal): what ``verify --quick`` finds at once, reading only
    the shards' indexes, checked before the first step rather than when a worker reaches the chunk."""
    dataset, layout = data.dataset, data.dataset.layout
    shards = np.unique(data.sequences // layout.rows_per_shard).tolist()
    problems = shard_problems(dataset.folder, dataset.group(), layout, shards, PLANNER_ARRAYS)
    if problems:
        raise InputError(
            f"{dataset.folder.label}/{problems[0].file}",
            "chunk",
            problems[0].problem,
            f"restore the file, or re-publish the dataset; lfhcp-data verify --quick {dataset.url} lists "
            f"every one ({len(problems)} here)",
        )


def apportion(total: int, weights: Sequence[float]) -> list[int]:
    """``total`` split into integers in proportion to ``weights`` (largest remainders; ties to the first)."""
    share = np.asarray(weights, np.float64) / float(np.sum(weights)) * total
    counts = np.floor(share).astype(np.int64)
    order = sorted(range(len(share)), key=lambda i: (-(share[i] - counts[i]), i))
    for i in order[: total - int(counts.sum())]:
        counts[i] += 1
    return [int(c) for c in counts]


@dataclass(frozen=True)
class SplitSources:
    """The sources of one split: ``datasets[i]`` with ``weights[i]`` (summing to 1), named ``labels[i]``."""

    split: str
    datasets: list[LfHCPDataset]
    weights: list[float]
    labels: list[str]

    @property
    def items(self) -> int:
        """Items of every source together."""
        return sum(len(d) for d in self.datasets)


def open_sources(
    sources: Sequence[str | Dataset],
    split: str,
    config: PlannerConfig,
    storage_options: dict[str, Any] | None = None,
    cache_chunks: int = 4,
) -> SplitSources:
    """The sources of ``split`` over ``sources`` (paths, URLs or opened datasets; see the module docstring), each
    caching ``cache_chunks`` decoded chunks per process.

    Refuses a dataset without planner fields, ``dataset_weights`` of another length than ``sources``,
    a source with no item in the split (too few windows, or none of a kind), and a shard of a source
    missing or with chunks absent from its index (:func:`check_shards`).
    """
    if config.dataset_weights and len(config.dataset_weights) != len(sources):
        raise InputError(
            "planner",
            "dataset_weights",
            f"{len(config.dataset_weights)} weights for {len(sources)} datasets",
            "give one weight per DATASET, or none",
        )
    groups: list[list[tuple[LfHCPDataset, float, str]]] = []
    for source in sources:
        dataset = as_dataset(source, storage_options)
        check_planner_fields(dataset)
        selections = (
            [((k,), w) for k, w in zip(config.kinds, config.kind_weights)]
            if config.kind_weights
            else [(config.kinds, 1.0)]
        )
        group = []
        for selected, weight in selections:
            data = LfHCPDataset(
                dataset,
                split,
                config.history,
                config.horizon,
                block_steps=config.split_block_steps or None,
                kinds=selected,
                storage_options=storage_options,
                cache_chunks=cache_chunks,
            )
            label = f"{dataset.url} [{', '.join(selected)}]"
            if len(data) == 0:
                raise InputError(
                    dataset.url,
                    f"{split} split",
                    f"no {split} items of kind {' or '.join(selected)} ({len(data.windows)} windows)",
                    "use a dataset with more windows, smaller split blocks (planner.split_block_steps), or other planner.kinds",
                )
            check_shards(data)
            group.append((data, weight, label))
        groups.append(group)
    items = [sum(len(d) for d, _, _ in group) for group in groups]
    dataset_share = np.asarray(config.dataset_weights or items, np.float64)
    dataset_share /= dataset_share.sum()
    datasets, weights, labels = [], [], []
    for share, group in zip(dataset_share, groups):
        total = sum(w for _, w, _ in group)
        for data, weight, label in group:
            datasets.append(data)
            weights.append(float(share * weight / total))
            labels.append(label)
    return SplitSources(split, datasets, weights, labels)


def batch_counts(sources: SplitSources, batch_size: int) -> list[int]:
    """Items each source gives to every batch of ``batch_size``, refusing a source that would get none."""
    counts = apportion(batch_size, sources.weights)
    for label, weight, count in zip(sources.labels, sources.weights, counts):
        if count == 0:
            raise InputError(
                "planner",
                "batch_size",
                f"source {label} (weight {weight:.4f}) gets no item of a batch of {batch_size}",
                "raise its weight or planner.batch_size",
            )
    return counts


def subset_batches(sources: SplitSources, batches: int, batch_size: int, seed: int) -> list[PlannerBatch]:
    """A fixed subset of ``batches * batch_size`` items apportioned over the sources by weight, each
    source's share drawn uniformly without replacement (all of it when smaller), in pieces of at most
    ``batch_size`` items of one source, gathered chunk by chunk."""
    pieces = []
    for i, (data, count) in enumerate(
        zip(sources.datasets, apportion(batches * batch_size, sources.weights))
    ):
        rng = np.random.default_rng(derived_seed(seed, i))
        chosen = np.sort(rng.choice(len(data), size=min(count, len(data)), replace=False))
        pieces += [
            PlannerBatch.from_loader(data.batch(chosen[a : a + batch_size]))
            for a in range(0, len(chosen), batch_size)
        ]
    return pieces


def every_batch(sources: SplitSources, batch_size: int, workers: int) -> Iterator[PlannerBatch]:
    """Every item of every source once, in order, in batches of at most ``batch_size`` (torch's
    default generator untouched)."""
    for data in sources.datasets:
        for batch in data.dataloader(
            batch_size=batch_size, num_workers=workers, shuffle=False, generator=torch.Generator()
        ):
            yield PlannerBatch.from_loader(batch)
