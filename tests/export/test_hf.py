"""The Hugging Face Parquet export: split files, declared features, values and row-group sizes, read with pyarrow."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lfhcp_data.dataset.info import SplitDefaults
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.export import HfOptions, export_dataset
from lfhcp_data.export.options import MIB
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec
from tests.export.conftest import publish

OPTIONS = HfOptions(row_group_mb=1, row_groups_per_file=2)  # 6 rows a group, 12 a file


@pytest.fixture(scope="module")
def exported(split_dataset: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    dest = tmp_path_factory.mktemp("hf") / "out"
    assert export_dataset(split_dataset, "hf", str(dest), options=OPTIONS).status == "exported"
    return dest


def split_table(dest: Path, split: str) -> pa.Table:
    files = sorted((dest / "data").glob(f"{split}-*.parquet"))
    return pa.concat_tables(pq.read_table(p) for p in files)


def test_files_follow_the_split_layout(exported: Path, split_dataset: str):
    names = sorted(p.name for p in (exported / "data").iterdir())
    splits = {}
    for name in names:
        split, index, _, count = name.removesuffix(".parquet").split("-")
        splits.setdefault(split, []).append((int(index), int(count)))
    assert set(splits) == {"train", "val", "test", "gap"}
    for split, parts in splits.items():
        assert [i for i, _ in parts] == list(range(len(parts))) and {c for _, c in parts} == {len(parts)}
        rows = split_table(exported, split).num_rows
        assert -(-rows // 12) == len(parts)
        if split != "gap":
            assert np.array_equal(
                split_table(exported, split).column("sequence_id").to_numpy(),
                LfHCPDataset(split_dataset, split=split).sequences,
            )
    assert sum(split_table(exported, s).num_rows for s in splits) == 160


def test_features_are_declared_as_datasets_writes_them(exported: Path):
    schema = pq.read_schema(next((exported / "data").glob("train-00000-*.parquet")))
    features = json.loads(schema.metadata[b"huggingface"])["info"]["features"]
    assert features["scans"] == {"shape": [47, 720], "dtype": "float32", "_type": "Array2D"}
    assert features["obstacles"] == {"shape": [27, 47, 2], "dtype": "float32", "_type": "Array3D"}
    assert features["obstacle_kind"] == {
        "feature": {"dtype": "int8", "_type": "Value"},
        "length": 27,
        "_type": "List",
    }
    assert features["kind"] == {"dtype": "string", "_type": "Value"} and features["seed"] == {
        "dtype": "uint64",
        "_type": "Value",
    }
    assert (
        schema.field("scans").metadata[b"ARROW:extension:name"]
        == b"datasets.features.features.Array2DExtensionType"
    )
    assert schema.field("scans").type == pa.list_(pa.list_(pa.float32()))


def test_rows_round_trip_to_the_dataset(exported: Path, split_dataset: str):
    dataset = open_dataset(split_dataset)
    group, samples = dataset.group(), dataset.samples()
    t = split_table(exported, "test")
    seq = t.column("sequence_id").to_numpy()
    scans = t.column("scans").combine_chunks().flatten().flatten().to_numpy().reshape(len(seq), 47, 720)
    assert np.array_equal(np.round(scans.astype(np.float64) * 1000).astype(np.uint16), group["scans"][:][seq])
    obstacles = (
        t.column("obstacles")
        .combine_chunks()
        .flatten()
        .flatten()
        .flatten()
        .to_numpy(zero_copy_only=False)
        .reshape(len(seq), 27, 47, 2)
    )
    assert np.array_equal(obstacles, group["obstacles"][:][seq], equal_nan=True)
    assert np.array_equal(
        t.column("obstacle_kind").combine_chunks().flatten().to_numpy().reshape(len(seq), 27),
        group["obstacle_kind"][:][seq],
    )
    assert t.select(samples.column_names).to_pylist() == samples.take(pa.array(seq)).to_pylist()


def test_row_groups_hold_the_asked_megabytes(exported: Path):
    for path in (exported / "data").glob("*.parquet"):
        f = pq.ParquetFile(path)
        assert f.metadata.num_row_groups <= 2
        for g in range(f.metadata.num_row_groups):
            assert f.read_row_group(g).nbytes <= MIB and f.metadata.row_group(g).num_rows <= 6


@pytest.mark.integration
def test_default_row_groups_fit_the_hub_viewer(tmp_path: Path):
    """900 obstacle-free sequences in one split: a full row group holds about 128 MiB, within 100-300 MB and the viewer's 286 MiB."""
    url = publish(
        tmp_path,
        SyntheticSpec(windows=225, samples_per_window=4, recordings=1, stride=60, open_space_every=1),
        SplitDefaults(fractions={"train": 1.0, "val": 0.0, "test": 0.0}),
    )
    export_dataset(url, "hf", str(tmp_path / "out"))
    first = pq.ParquetFile(next((tmp_path / "out/data").glob("train-00000-*.parquet")))
    arrow_bytes = first.read_row_group(0).nbytes
    assert 100e6 <= arrow_bytes <= 286 * MIB and first.metadata.row_group(0).total_byte_size <= 286 * MIB
    assert first.metadata.row_group(0).num_rows < first.metadata.num_rows  # a second group follows


def test_card_lists_the_split_files(exported: Path):
    card = (exported / "README.md").read_text()
    for split in ("train", "val", "test", "gap"):
        assert f"  - split: {split}\n    path: data/{split}-*" in card
    assert "license: cc-by-4.0" in card and "## Lineage" in card
