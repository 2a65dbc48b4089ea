"""LfHCPDataset: items equal their source arrays, splits never leak, chunk-aware sampling, DataLoader workers."""

from __future__ import annotations

import pickle
from collections import Counter

import numpy as np
import pytest
import torch
import zarr
from hypothesis import given, settings
from hypothesis import strategies as st

from dataset.conftest import build_run
from lfhcp_data.dataset.format import WINDOW_SPAN_STEPS
from lfhcp_data.dataset.info import SplitDefaults
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.dataset.splits import split_windows
from lfhcp_data.errors import InputError
from lfhcp_data.loader import ChunkBatchSampler, LfHCPDataset
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec

# 120 windows, 60 steps apart, in 2 recordings (3,540 steps each): about 14 blocks of 300 steps.
WIDE = SyntheticSpec(windows=120, samples_per_window=2, recordings=2, stride=60)
BLOCK = 300


@pytest.fixture(scope="module")
def wide(tmp_path_factory) -> str:
    run = build_run(tmp_path_factory.mktemp("wide-run"), WIDE, coverage=False, report=False)
    return publish_run(run, str(tmp_path_factory.mktemp("wide-dest")), "1.0.0").url


def windows_table(url: str) -> dict[int, tuple[int, int]]:
    samples = open_dataset(url).samples()
    return {
        w: (r, b)
        for w, r, b in zip(*(samples.column(c).to_pylist() for c in ("window_id", "recording", "base_step")))
    }


def assert_no_leak(split_ids: dict[str, np.ndarray], origin: dict[int, tuple[int, int]], gap: int) -> None:
    names = list(split_ids)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not set(split_ids[a]) & set(split_ids[b]), f"a window in both {a} and {b}"
            for wa in split_ids[a]:
                for wb in split_ids[b]:
                    (ra, ba), (rb, bb) = origin[int(wa)], origin[int(wb)]
                    assert ra != rb or abs(ba - bb) >= gap, f"windows {wa} ({a}) and {wb} ({b}) overlap"


def test_items_equal_the_arrays_they_come_from(wide):
    dataset = LfHCPDataset(wide, split="train", block_steps=BLOCK)
    group = zarr.open_group(f"{wide}/dataset.zarr", mode="r")
    scans, cmd, goal = group["scans"][:], group["cmd"][:], group["goal"][:]
    assert len(dataset) == len(dataset.sequences) * 38
    for index in np.random.default_rng(0).choice(len(dataset), 50, replace=False):
        item = dataset[int(index)]
        s, t = int(item["sequence"]), int(item["step"])
        assert s in dataset.sequences and 5 <= t <= 42
        np.testing.assert_array_equal(
            item["scans"].numpy(), scans[s, t - 4 : t + 1].astype(np.float32) / np.float32(1000)
        )
        np.testing.assert_array_equal(item["past_actions"].numpy(), cmd[s, t - 5 : t])
        np.testing.assert_array_equal(item["goal"].numpy(), goal[s, t])
        np.testing.assert_array_equal(item["future_actions"].numpy(), cmd[s, t : t + 5])
    assert {k: tuple(v.shape) for k, v in dataset[0].items()} == {
        "scans": (5, 720),
        "past_actions": (5, 2),
        "goal": (2,),
        "future_actions": (5, 2),
        "sequence": (),
        "step": (),
    }
    assert dataset[0]["scans"].dtype == torch.float32 and float(dataset[0]["scans"].max()) <= 5.0


def test_batch_equals_items_and_other_history_and_horizon(wide):
    dataset = LfHCPDataset(wide, split="all", history=3, horizon=7)
    assert len(dataset) == WIDE.n_sequences * (47 - 7 - 3 + 1)
    indices = [5, 900, 17, 3000, 6]
    batch = dataset[indices]
    assert batch["scans"].shape == (5, 3, 720) and batch["future_actions"].shape == (5, 7, 2)
    for j, index in enumerate(indices):
        for key, value in dataset[index].items():
            assert torch.equal(batch[key][j], value)
    with pytest.raises(IndexError):
        dataset[len(dataset)]


def test_splits_are_by_window_with_the_gap_and_deterministic(wide):
    origin = windows_table(wide)
    splits = {name: LfHCPDataset(wide, split=name, block_steps=BLOCK) for name in ("train", "val", "test")}
    ids = {name: ds.windows for name, ds in splits.items()}
    assert all(len(v) for v in ids.values())
    assert_no_leak(ids, origin, WINDOW_SPAN_STEPS)
    # Sequences follow their window: every sample of a chosen window, nothing else.
    samples = open_dataset(wide).samples()
    window_of = samples.column("window_id").to_numpy()
    for ds in splits.values():
        assert set(np.flatnonzero(np.isin(window_of, ds.windows))) == set(ds.sequences)
    again = LfHCPDataset(wide, split="val", block_steps=BLOCK)
    other = LfHCPDataset(wide, split="val", block_steps=BLOCK, seed=5)
    assert np.array_equal(again.windows, ids["val"]) and not np.array_equal(other.windows, ids["val"])


def test_split_fractions_and_errors(wide):
    only_train = LfHCPDataset(wide, split="train", fractions={"train": 1.0, "val": 0.0, "test": 0.0})
    assert len(only_train.windows) == WIDE.windows
    assert len(LfHCPDataset(wide, split="test", fractions={"train": 1.0, "val": 0.0, "test": 0.0})) == 0
    with pytest.raises(InputError, match="fractions"):
        LfHCPDataset(wide, fractions={"train": 0.5, "val": 0.1, "test": 0.1})
    with pytest.raises(InputError, match="split"):
        LfHCPDataset(wide, split="validation")
    with pytest.raises(InputError, match="history"):
        LfHCPDataset(wide, history=40, horizon=10)


@settings(max_examples=60, deadline=None)
@given(
    bases=st.lists(
        st.tuples(st.integers(0, 2), st.integers(0, 20_000)), min_size=1, max_size=300, unique=True
    ),
    train=st.floats(0.0, 1.0),
    val_share=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**31),
    block=st.integers(1, 5000),
    gap=st.integers(WINDOW_SPAN_STEPS, 2000),
)
def test_split_windows_never_leak(bases, train, val_share, seed, block, gap):
    val = (1 - train) * val_share
    splits = SplitDefaults(
        fractions={"train": train, "val": val, "test": 1 - train - val},
        seed=seed,
        block_steps=block,
        gap_steps=gap,
    )
    rec, base = np.array(bases).T
    ids = np.arange(len(bases)) * 3 + 7
    result = split_windows(ids, rec, base, splits)
    again = split_windows(ids, rec, base, splits)
    assert all(np.array_equal(result[k], again[k]) for k in result)
    origin = {int(i): (int(r), int(b)) for i, r, b in zip(ids, rec, base)}
    assert_no_leak(result, origin, gap)
    assert sum(len(v) for v in result.values()) <= len(bases) and all(
        set(v) <= set(ids) for v in result.values()
    )


def test_split_windows_shares_and_the_gap_cost():
    base = np.arange(1000) * 4  # one recording, stride 4: blocks of 400 steps hold 100 windows
    result = split_windows(np.arange(1000), np.zeros(1000, np.int64), base, SplitDefaults(block_steps=400))
    assert len(result["test"]) == 100  # test keeps the block it was dealt
    assert 100 - 2 * 62 <= len(result["val"]) <= 100  # val loses at most a gap on each side
    assert 800 - 4 * 62 <= len(result["train"]) < 800
    spread = split_windows(
        np.arange(10), np.zeros(10, np.int64), np.arange(10) * 1000, SplitDefaults(block_steps=1)
    )
    assert sum(len(v) for v in spread.values()) == 10  # windows 1000 steps apart: nothing dropped


def test_chunk_sampler_covers_every_item_once_and_touches_few_chunks(wide):
    dataset = LfHCPDataset(wide, split="all", cache_chunks=2)
    sampler = dataset.sampler(seed=3)
    order = list(sampler)
    assert sorted(order) == list(range(len(dataset)))
    chunks = dataset.item_chunks()[order]
    changes = int((np.diff(chunks) != 0).sum())
    assert changes > len(set(chunks.tolist()))  # items within a group of 2 chunks are mixed ...
    per_256 = [len(set(chunks[i : i + 256].tolist())) for i in range(0, len(chunks), 256)]
    assert max(per_256) <= 4  # ... but a batch spans at most two groups of two chunks
    assert order == list(dataset.sampler(seed=3)) and order != list(dataset.sampler(seed=4))
    sampler.set_epoch(1)
    assert list(sampler) != order
    assert list(dataset.sampler(shuffle=False)) == list(range(len(dataset)))


def test_chunk_batch_sampler_gives_each_worker_its_own_chunks(wide):
    dataset = LfHCPDataset(wide, split="all", cache_chunks=2)
    batches = list(ChunkBatchSampler(dataset.sampler(seed=1), 100, workers=2))
    assert sorted(i for b in batches for i in b) == list(range(len(dataset)))
    chunks = dataset.item_chunks()
    seen = [set(), set()]
    for k, b in enumerate(batches[:-4]):  # the last chunk's batches may go to either worker
        seen[k % 2] |= set(chunks[b].tolist())
    assert not seen[0] & seen[1]
    assert len(ChunkBatchSampler(dataset.sampler(seed=1), 100, workers=2)) == len(batches)
    dropped = ChunkBatchSampler(dataset.sampler(seed=1), 100, workers=2, drop_last=True)
    assert all(len(b) == 100 for b in dropped) and len(dropped) == len(list(dropped))


def test_dataloader_with_two_workers_serves_every_item_once(wide):
    dataset = LfHCPDataset(wide, split="val", block_steps=BLOCK)
    seen = Counter()
    for batch in dataset.dataloader(batch_size=64, num_workers=2):
        assert batch["scans"].shape[1:] == (5, 720)
        seen.update(zip(batch["sequence"].tolist(), batch["step"].tolist()))
    expected = {(int(s), int(t)) for s in dataset.sequences for t in dataset.steps}
    assert set(seen) == expected and set(seen.values()) == {1}


def test_plain_dataloader_with_workers_uses_getitems(wide):
    dataset = LfHCPDataset(wide, split="test", block_steps=BLOCK)
    loader = torch.utils.data.DataLoader(dataset, batch_size=32, num_workers=2, sampler=dataset.sampler())
    batch = next(iter(loader))
    assert batch["scans"].shape == (32, 5, 720) and batch["goal"].shape == (32, 2)


def test_pickles_without_open_stores(wide):
    dataset = LfHCPDataset(wide, split="all")
    dataset[0]
    assert dataset._arrays is not None and dataset._cache
    clone = pickle.loads(pickle.dumps(dataset))
    assert clone._arrays is None and not clone._cache
    assert torch.equal(clone[123]["scans"], dataset[123]["scans"])
