"""The LeRobot v3.0 export: layout, metadata, values, statistics and file limits, read back with pyarrow."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lfhcp_data.dataset.format import STEPS
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.export import LeRobotOptions, export_dataset
from lfhcp_data.export.stats import QUANTILES
from lfhcp_data.loader import LfHCPDataset

OPTIONS = LeRobotOptions(
    data_files_size_in_mb=1, chunks_size=3
)  # 6 episodes a file, 3 files a chunk: several chunks


@pytest.fixture(scope="module")
def exported(split_dataset: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    dest = tmp_path_factory.mktemp("lerobot") / "out"
    summary = export_dataset(split_dataset, "lerobot", str(dest), options=OPTIONS)
    assert summary.status == "exported" and summary.episodes == 160 and summary.frames == 160 * STEPS
    return dest


def frames(dest: Path) -> pa.Table:
    """Every data file's frames, in file order."""
    return pa.concat_tables(pq.read_table(p) for p in sorted((dest / "data").glob("chunk-*/file-*.parquet")))


def episodes(dest: Path) -> pa.Table:
    """Every episodes file's rows, in file order."""
    return pa.concat_tables(
        pq.read_table(p) for p in sorted((dest / "meta/episodes").glob("chunk-*/file-*.parquet"))
    )


def column(table: pa.Table, name: str) -> np.ndarray:
    """A column's values, list axes flattened: (rows, values per row), or (rows,) for a scalar column."""
    values = table.column(name).combine_chunks()
    nested = False
    while pa.types.is_list(values.type) or pa.types.is_fixed_size_list(values.type):
        values, nested = values.flatten(), True
    array = values.to_numpy(zero_copy_only=False)
    return array.reshape(len(table), -1) if nested else array


def test_info_json_is_lerobot_v3(exported: Path):
    info = json.loads((exported / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 10
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (160, 160 * STEPS, 2)
    assert (
        info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
        and info["video_path"] is None
    )
    assert (info["chunks_size"], info["data_files_size_in_mb"]) == (3, 1)
    features = info["features"]
    assert list(features)[-5:] == ["timestamp", "frame_index", "episode_index", "index", "task_index"]
    assert features["observation.scan"] == {"dtype": "float32", "shape": [720], "names": None}
    assert features["action"] == {"dtype": "float32", "shape": [2], "names": ["v", "omega"]}
    assert features["observation.pose"]["names"] == ["x", "y", "yaw"] and features["observation.goal"][
        "shape"
    ] == [2]
    assert (
        features["observation.obstacles.position"]["shape"] == [54]
        and features["observation.obstacles.kind"]["dtype"] == "int8"
    )
    assert features["timestamp"] == {"dtype": "float32", "shape": [1], "names": None}


def test_splits_are_contiguous_episode_ranges_of_the_loaders_splits(exported: Path, split_dataset: str):
    info = json.loads((exported / "meta/info.json").read_text())
    rows = episodes(exported)
    sequence = rows.column("lfhcp/sequence_id").to_numpy()
    bounds = [tuple(int(x) for x in info["splits"][s].split(":")) for s in ("train", "val", "test", "gap")]
    assert (
        bounds[0][0] == 0
        and bounds[-1][1] == 160
        and all(a[1] == b[0] for a, b in itertools.pairwise(bounds))
    )
    for name, (a, b) in zip(("train", "val", "test"), bounds):
        assert np.array_equal(np.sort(sequence[a:b]), LfHCPDataset(split_dataset, split=name).sequences)
        assert set(rows.column("lfhcp/split").to_pylist()[a:b]) == {name}
    assert np.array_equal(np.sort(sequence), np.arange(160))
    assert rows.column("episode_index").to_pylist() == list(range(160))


def test_frames_round_trip_to_the_dataset_arrays(exported: Path, split_dataset: str):
    group = open_dataset(split_dataset).group()
    data, rows = frames(exported), episodes(exported)
    sequence = rows.column("lfhcp/sequence_id").to_numpy()
    n = len(sequence)
    scan = column(data, "observation.scan").reshape(n, STEPS, 720)
    assert scan.dtype == np.float32
    assert np.array_equal(
        np.round(scan.astype(np.float64) * 1000).astype(np.uint16), group["scans"][:][sequence]
    )
    for feature, array in (("observation.pose", "pose"), ("observation.goal", "goal"), ("action", "cmd")):
        assert np.array_equal(column(data, feature).reshape(n, STEPS, -1), group[array][:][sequence])
    kind = group["obstacle_kind"][:][sequence]
    position = column(data, "observation.obstacles.position").reshape(n, STEPS, -1, 2)
    expected = np.where(kind[:, None, :, None] == 0, 0, group["obstacles"][:][sequence].transpose(0, 2, 1, 3))
    assert np.array_equal(position, expected) and np.isfinite(position).all()
    assert np.array_equal(column(data, "observation.obstacles.kind").reshape(n, STEPS, -1)[:, 5], kind)
    frame = np.tile(np.arange(STEPS), n)
    assert np.array_equal(data.column("frame_index").to_numpy(), frame)
    assert np.array_equal(data.column("index").to_numpy(), np.arange(n * STEPS))
    assert np.array_equal(data.column("episode_index").to_numpy(), np.repeat(np.arange(n), STEPS))
    assert np.array_equal(data.column("timestamp").to_numpy(), (frame / 10).astype(np.float32))
    kinds = np.array(open_dataset(split_dataset).samples(["kind"]).column("kind").to_pylist())[sequence]
    assert np.array_equal(
        data.column("task_index").to_numpy(), np.repeat(np.where(kinds == "critical", 0, 1), STEPS)
    )


def test_episode_rows_point_at_their_frames(exported: Path):
    rows = episodes(exported)
    for r in rows.select(
        [
            "episode_index",
            "length",
            "data/chunk_index",
            "data/file_index",
            "dataset_from_index",
            "dataset_to_index",
            "meta/episodes/chunk_index",
            "meta/episodes/file_index",
        ]
    ).to_pylist():
        e = r["episode_index"]
        assert (r["length"], r["dataset_from_index"], r["dataset_to_index"]) == (
            STEPS,
            e * STEPS,
            (e + 1) * STEPS,
        )
        data = pq.read_table(
            exported / f"data/chunk-{r['data/chunk_index']:03d}/file-{r['data/file_index']:03d}.parquet",
            columns=["episode_index", "index"],
        )
        mine = data.column("episode_index").to_numpy() == e
        assert mine.sum() == STEPS and data.column("index").to_numpy()[mine][0] == e * STEPS
        assert (r["meta/episodes/chunk_index"], r["meta/episodes/file_index"]) == (
            r["data/chunk_index"],
            r["data/file_index"],
        )
    assert sorted(set(rows.column("data/chunk_index").to_pylist())) == list(range(9))  # 27 files, 3 a chunk


def test_per_episode_stats_are_lerobots(exported: Path):
    data, rows = frames(exported), episodes(exported)
    e = 7
    scan = column(data, "observation.scan")[e * STEPS : (e + 1) * STEPS].astype(np.float64)

    def stat(name: str, key: str) -> np.ndarray:
        return np.array(rows.column(f"stats/{name}/{key}")[e].as_py())

    assert np.array_equal(stat("observation.scan", "min"), scan.min(axis=0)) and np.array_equal(
        stat("observation.scan", "max"), scan.max(axis=0)
    )
    assert np.allclose(stat("observation.scan", "mean"), scan.mean(axis=0), rtol=1e-12)
    assert np.allclose(stat("observation.scan", "std"), scan.std(axis=0), rtol=1e-12, atol=1e-12)
    assert np.allclose(stat("observation.scan", "q50"), np.median(scan, axis=0))
    assert stat("observation.scan", "count").tolist() == [STEPS]
    # a scalar feature has (1,) statistics, hand-computed: frame_index 0 .. 46
    assert stat("frame_index", "min").tolist() == [0] and stat("frame_index", "max").tolist() == [46]
    assert stat("frame_index", "mean").tolist() == [23.0] and np.isclose(
        stat("frame_index", "std")[0], np.sqrt((47**2 - 1) / 12)
    )
    assert np.isclose(stat("frame_index", "q01")[0], 0.01 * 46) and np.isclose(
        stat("frame_index", "q99")[0], 0.99 * 46
    )
    assert rows.schema.field("stats/frame_index/min").type == pa.list_(pa.int64())
    assert rows.schema.field("stats/observation.scan/mean").type == pa.list_(pa.float64())
    assert rows.column("tasks")[e].as_py() in (
        ["navigate to the goal among moving obstacles placed at the plan's critical points"],
        ["navigate to the goal in open space"],
    )


def test_stats_json_aggregates_all_frames(exported: Path):
    stats = json.loads((exported / "meta/stats.json").read_text())
    data, rows = frames(exported), episodes(exported)
    for name in ("observation.scan", "action", "observation.obstacles.radius", "index"):
        values = column(data, name).astype(np.float64).reshape(len(data), -1)
        assert np.allclose(stats[name]["mean"], values.mean(axis=0), rtol=1e-9, atol=1e-12), name
        assert np.allclose(stats[name]["std"], values.std(axis=0), rtol=1e-9, atol=1e-9), name
        assert np.allclose(stats[name]["min"], values.min(axis=0)) and np.allclose(
            stats[name]["max"], values.max(axis=0)
        )
        assert stats[name]["count"] == [160 * STEPS]
        per_episode = np.array(rows.column(f"stats/{name}/q10").to_pylist())
        assert np.allclose(stats[name]["q10"], per_episode.mean(axis=0))
    assert set(stats) == set(json.loads((exported / "meta/info.json").read_text())["features"])
    assert len(QUANTILES) == 5 and {"q01", "q10", "q50", "q90", "q99"} <= set(stats["action"])


def test_data_files_stay_under_the_size_limit(exported: Path):
    files = sorted((exported / "data").glob("chunk-*/file-*.parquet"))
    assert len(files) == 27  # 160 episodes, 6 a file
    for path in files:
        arrow_bytes = pq.read_table(path).nbytes
        assert arrow_bytes <= 1 << 20, path
        assert (
            pq.ParquetFile(path).schema_arrow.metadata[b"huggingface"].startswith(b'{"info": {"features": ')
        )


def test_tasks_parquet_reads_as_lerobot_reads_it(exported: Path):
    pandas = pytest.importorskip("pandas")
    tasks = pandas.read_parquet(exported / "meta/tasks.parquet")
    assert tasks.index.name == "task" and list(tasks["task_index"]) == [0, 1]
    assert tasks.loc["navigate to the goal in open space"].task_index == 1


def test_card_names_the_lineage_and_licence(exported: Path, split_dataset: str):
    card = (exported / "README.md").read_text()
    info = open_dataset(split_dataset).info
    assert (
        card.startswith("---\nlicense: cc-by-4.0\n")
        and "- LeRobot" in card
        and "data_files: data/*/*.parquet" in card
    )
    assert info.fingerprint in card and all(s.fingerprint in card for s in info.lineage.values())
    assert "## Licence\n\nCC-BY-4.0" in card


def test_without_obstacles(split_dataset: str, tmp_path: Path):
    export_dataset(split_dataset, "lerobot", str(tmp_path / "out"), options=LeRobotOptions(obstacles=False))
    info = json.loads((tmp_path / "out/meta/info.json").read_text())
    assert not any(name.startswith("observation.obstacles") for name in info["features"])
    assert len(list((tmp_path / "out/data").rglob("*.parquet"))) == 1
