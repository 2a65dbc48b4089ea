"""Sources and mixing: the loader's kinds filter, weights and apportioning, endless seeded streams,
resumable cursors, and the refusals of data the planner cannot train on."""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.errors import InputError
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.planner.mixing import (
    CACHE_MARGIN,
    MixedBatchSampler,
    MixedDataset,
    SourceStream,
    start_cursors,
)
from lfhcp_data.planner.sources import (
    apportion,
    batch_counts,
    check_planner_fields,
    open_sources,
    subset_batches,
)
from tests.planner.conftest import learnable_arrays, publish_arrays, samples_table, small_config


@pytest.fixture(scope="module")
def two_kinds(tmp_path_factory: pytest.TempPathFactory) -> str:
    """60 windows x 2 sequences, every other window open_space."""
    return publish_arrays(
        tmp_path_factory.mktemp("kinds"),
        learnable_arrays(120, seed=1),
        samples_table(60, 2, lambda w: "open_space" if w % 2 else "critical"),
    )


def test_kinds_filter_keeps_only_those_kinds_and_never_moves_a_window_between_splits(two_kinds: str):
    kind = np.array(open_dataset(two_kinds).samples(["kind"]).column("kind").to_pylist())
    for split in ("train", "val", "test"):
        every = LfHCPDataset(two_kinds, split)
        parts = {k: LfHCPDataset(two_kinds, split, kinds=(k,)) for k in ("critical", "open_space")}
        for k, part in parts.items():
            assert len(part.sequences) and set(kind[part.sequences]) == {k}
            assert set(part.windows) <= set(every.windows)
        assert np.array_equal(np.sort(np.concatenate([p.sequences for p in parts.values()])), every.sequences)
        assert np.array_equal(
            LfHCPDataset(two_kinds, split, kinds=("critical", "open_space")).sequences, every.sequences
        )


@pytest.mark.parametrize("kinds", [(), ("static",), "critical"])
def test_kinds_filter_refuses_unknown_kinds(two_kinds: str, kinds):
    with pytest.raises(InputError, match="kinds"):
        LfHCPDataset(two_kinds, "train", kinds=kinds)


def test_apportion_sums_to_the_total_in_proportion():
    assert apportion(512, [1, 1]) == [256, 256]
    assert apportion(10, [1, 1, 1]) == [4, 3, 3]
    assert apportion(512, [0.8, 0.2]) == [410, 102]
    counts = apportion(1000, [3, 5, 11, 0.5])
    assert sum(counts) == 1000 and all(abs(c - 1000 * w / 19.5) < 1 for c, w in zip(counts, [3, 5, 11, 0.5]))


def test_weights_follow_kinds_and_datasets(two_kinds: str, learnable: str):
    proportional = open_sources([two_kinds], "train", small_config())
    assert len(proportional.datasets) == 1 and proportional.weights == [1.0]
    by_kind = open_sources([two_kinds], "train", small_config(kind_weights=(3.0, 1.0)))
    assert [lbl.endswith(k) for lbl, k in zip(by_kind.labels, ("[critical]", "[open_space]"))] == [True, True]
    assert np.allclose(by_kind.weights, [0.75, 0.25])
    mixed = open_sources([two_kinds, learnable], "train", small_config(dataset_weights=(1.0, 3.0)))
    assert np.allclose(mixed.weights, [0.25, 0.75])
    sizes = open_sources([two_kinds, learnable], "train", small_config(kinds=("critical",)))
    items = [len(d) for d in sizes.datasets]
    assert np.allclose(sizes.weights, np.array(items) / sum(items))


@pytest.mark.parametrize(
    "config", [small_config(kinds=("open_space",)), small_config(kind_weights=(1.0, 1.0))]
)
def test_a_kind_missing_from_a_dataset_is_refused(learnable: str, config):
    with pytest.raises(InputError, match="no train items of kind open_space"):
        open_sources([learnable], "train", config)


def test_dataset_weights_must_match_the_datasets(learnable: str):
    with pytest.raises(InputError, match="dataset_weights"):
        open_sources([learnable], "train", small_config(dataset_weights=(1.0, 2.0)))


def test_a_source_starved_by_its_weight_is_refused(two_kinds: str):
    sources = open_sources([two_kinds], "train", small_config(kind_weights=(1000.0, 1.0)))
    with pytest.raises(InputError, match="gets no item"):
        batch_counts(sources, 64)


def test_a_split_without_windows_is_refused(tmp_path: Path):
    url = publish_arrays(
        tmp_path, learnable_arrays(6, seed=2), samples_table(3, 2)
    )  # 3 windows: no room for three splits
    with pytest.raises(InputError, match="split"):
        open_sources([url], "test", small_config())


def test_a_dataset_without_planner_arrays_is_refused(learnable: str):
    dataset = open_dataset(learnable)
    no_cmd = replace(
        dataset,
        info=dataset.info.model_copy(
            update={"arrays": {k: v for k, v in dataset.info.arrays.items() if k != "cmd"}}
        ),
    )
    with pytest.raises(InputError, match="arrays.cmd"):
        check_planner_fields(no_cmd)
    wrong = dict(
        dataset.info.arrays, goal=dataset.info.arrays["goal"].model_copy(update={"dtype": "float64"})
    )
    with pytest.raises(InputError, match="arrays.goal"):
        check_planner_fields(replace(dataset, info=dataset.info.model_copy(update={"arrays": wrong})))


def test_a_dataset_of_a_newer_major_format_is_refused(learnable: str, tmp_path: Path):
    import shutil

    copy = Path(shutil.copytree(learnable, tmp_path / "copy"))
    info = json.loads((copy / "dataset.json").read_text())
    info["format"] = "lfhcp-dataset/2"
    (copy / "dataset.json").write_text(json.dumps(info))
    with pytest.raises(InputError, match="format"):
        open_sources([str(copy)], "train", small_config())


def test_a_stream_runs_epoch_after_epoch_each_a_seeded_permutation(learnable: str):
    data = LfHCPDataset(learnable, "train")
    stream = SourceStream(data, seed=7, window=4)
    epoch0, epoch1 = stream.order(0).copy(), stream.order(1).copy()
    assert np.array_equal(np.sort(epoch0), np.arange(len(data))) and np.array_equal(
        np.sort(epoch1), np.arange(len(data))
    )
    assert not np.array_equal(epoch0, epoch1)
    assert np.array_equal(SourceStream(data, seed=7, window=4).order(1), epoch1)
    items, cursor = stream.take((0, len(data) - 10), 25)  # across the epoch boundary
    assert np.array_equal(items, np.concatenate([epoch0[-10:], epoch1[:15]])) and cursor == (1, 15)


@pytest.mark.parametrize("window", [1, 3, 6])
def test_the_sliding_shuffle_mixes_window_chunks_and_decodes_each_once_per_epoch(learnable: str, window: int):
    """Replays an epoch through an LRU cache of window + CACHE_MARGIN chunks, as LfHCPDataset keeps."""
    data = LfHCPDataset(learnable, "train")  # 8 sequences a chunk
    chunk = data.item_chunks()
    order = SourceStream(data, seed=1, window=window).order(0)
    batch = 64
    cache: OrderedDict[int, None] = OrderedDict()
    misses, spread = 0, []
    for start in range(0, len(order), batch):
        chunks = np.unique(chunk[order[start : start + batch]])
        spread.append(len(chunks))
        for c in chunks.tolist():
            if c in cache:
                cache.move_to_end(c)
            else:
                misses += 1
                cache[c] = None
                if len(cache) > window + CACHE_MARGIN:
                    cache.popitem(last=False)
    assert misses == len(np.unique(chunk))
    assert (
        np.median(spread) >= window
    )  # a batch (64 items, a fifth of a chunk's) draws from every chunk in the window
    assert max(spread) <= window + 1


def test_resuming_at_a_cursor_serves_the_remaining_batches_of_the_uninterrupted_mix(two_kinds: str):
    sources = open_sources([two_kinds], "train", small_config(kind_weights=(3.0, 1.0)))
    counts = batch_counts(sources, 64)
    assert counts == [48, 16]

    def sampler(cursors: np.ndarray, first: int) -> MixedBatchSampler:
        return MixedBatchSampler(
            [SourceStream(d, seed=3 + i, window=4) for i, d in enumerate(sources.datasets)],
            counts,
            cursors,
            first,
            60,
        )

    full = list(sampler(start_cursors(2), 0))
    assert [p.number for p in full] == list(range(60))
    assert all([len(part) for part in p.parts] == counts for p in full)
    resumed = list(sampler(full[36].cursors, 37))
    assert len(resumed) == 23
    for a, b in zip(full[37:], resumed):
        assert a.number == b.number and all(np.array_equal(x, y) for x, y in zip(a.parts, b.parts))
    served = MixedDataset(sources.datasets)[full[5]]
    assert served["scans"].shape == (64, 5, 720) and int(served["number"]) == 5
    assert np.array_equal(served["cursors"].numpy(), full[5].cursors)


def test_the_validation_subset_is_seeded_spread_and_apportioned(two_kinds: str):
    sources = open_sources([two_kinds], "val", small_config(kind_weights=(1.0, 1.0)))
    pieces = subset_batches(sources, batches=2, batch_size=16, seed=5)
    again = subset_batches(sources, batches=2, batch_size=16, seed=5)
    assert sum(len(p) for p in pieces) == 32
    assert all(p.scans.shape[1:] == (5, 720) and len(p) <= 16 for p in pieces)
    assert all(np.array_equal(a.scans, b.scans) for a, b in zip(pieces, again))
