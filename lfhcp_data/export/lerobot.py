"""Export to the LeRobot dataset format v3.0, laid out as huggingface/lerobot's own code writes it.

Files (``src/lerobot/datasets/utils.py`` lines 89-146, ``dataset_metadata.py``, ``dataset_writer.py``)::

    meta/info.json                            codebase_version "v3.0", fps, features (dtype, shape, names),
                                              totals, chunks_size, file size limits, path templates, splits
    meta/stats.json                           every feature's statistics over all frames (stats.py)
    meta/tasks.parquet                        task_index by task text (a pandas frame indexed by "task")
    meta/episodes/chunk-XXX/file-YYY.parquet  one row per episode: tasks, length, its data file and
                                              frame range, per-episode statistics, its own file
    data/chunk-XXX/file-YYY.parquet           one row per frame: the features, then timestamp,
                                              frame_index, episode_index, index, task_index
    README.md                                 the dataset card

One episode is one sequence; its 47 scans are 47 frames at 10 fps. Features: ``observation.scan``
(720,) float32 m (5.0 = no return), ``observation.pose`` (3,) x, y, yaw in the window frame,
``observation.goal`` (2,) unit vector to the plan's end in the robot frame, ``action`` (2,) v, omega;
with ``obstacles``, ``observation.obstacles.position`` and ``.velocity`` (2K,) in the window frame
(slot k's x, y at 2k, 2k + 1: flat vectors with named entries, as LeRobot's states, which every
LeRobot tool handles; lerobot-doctor 0.2.0 crashes on a (K, 2) feature with a constant column),
``.kind`` (K,) int8 (0 empty, 1 critical, 2 random) and ``.radius`` (K,) m, empty slots 0. Tasks are
the sequence kinds. Episodes are ordered by split (order.py), and ``info.json`` names each split's
episode range. Data file i holds episodes [i E, (i + 1) E), E sized to keep a file under
``data_files_size_in_mb`` of uncompressed frames; its episodes' rows go to the episodes file of the
same chunk and file index; chunk c holds files c * chunks_size onwards. Both are Parquet with snappy
and dictionaries, as LeRobot's writers; the episode rows also carry ``lfhcp/sequence_id``,
``lfhcp/window_id``, ``lfhcp/sample_id`` and ``lfhcp/split``, our identity of each episode.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from rich.console import Console

from lfhcp_data.dataset.format import BEAMS, EMPTY, MM_PER_M, SEQUENCE_KINDS, STEPS
from lfhcp_data.dataset.info import DatasetInfo
from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.export import cards
from lfhcp_data.export.columns import Column, schema, table
from lfhcp_data.export.files import WrittenFile, parquet_bytes, write_parquet, write_small
from lfhcp_data.export.format import ExportFormat
from lfhcp_data.export.options import MIB, LeRobotOptions
from lfhcp_data.export.order import ExportOrder, export_order
from lfhcp_data.export.reader import ChunkReader
from lfhcp_data.export.record import ExportRecord
from lfhcp_data.export.stats import STAT_KEYS, StatsAggregate, episode_stats
from lfhcp_data.export.summary import ExportSummary, identity
from lfhcp_data.progress import progress_bar
from lfhcp_data.store.location import StorePath

CODEBASE_VERSION = "v3.0"  # src/lerobot/datasets/dataset_metadata.py line 60
FPS = 10  # scans at plan steps 0, 5, ..., 230 of the 50 Hz plan
ROBOT_TYPE = "jackal"  # the recordings' robot (Clearpath Jackal)
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
INFO_PATH, STATS_PATH, TASKS_PATH, CARD_PATH = (
    "meta/info.json",
    "meta/stats.json",
    "meta/tasks.parquet",
    "README.md",
)
VIDEO_FILE_SIZE_IN_MB = 200  # LeRobot's DEFAULT_VIDEO_FILE_SIZE_IN_MB (utils.py line 91); no videos here
EPISODES_PER_ROW_GROUP = 32  # episodes per Parquet row group: memory holds one group's frames
PARQUET_OPTIONS: dict[str, Any] = {"compression": "snappy", "use_dictionary": True}
TASKS = {
    "critical": "navigate to the goal among moving obstacles placed at the plan's critical points",
    "open_space": "navigate to the goal in open space",
}
#: The per-frame bookkeeping features every LeRobot dataset has (src/lerobot/utils/constants.py line 90).
DEFAULT_FEATURES: dict[str, dict[str, Any]] = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
READ = ("scans", "pose", "cmd", "goal")
READ_OBSTACLES = ("obstacles", "obstacle_velocity", "obstacle_kind", "obstacle_radius")


def features(k_slots: int, obstacles: bool) -> dict[str, dict[str, Any]]:
    """``info.json``'s features, in column order (ours, then LeRobot's defaults)."""
    out: dict[str, dict[str, Any]] = {
        "observation.scan": {"dtype": "float32", "shape": [BEAMS], "names": None},
        "observation.pose": {"dtype": "float32", "shape": [3], "names": ["x", "y", "yaw"]},
        "observation.goal": {"dtype": "float32", "shape": [2], "names": ["x", "y"]},
        "action": {"dtype": "float32", "shape": [2], "names": ["v", "omega"]},
    }
    if obstacles:
        slots = [f"slot_{k}" for k in range(k_slots)]
        out["observation.obstacles.position"] = {
            "dtype": "float32",
            "shape": [2 * k_slots],
            "names": [f"{s}.{a}" for s in slots for a in "xy"],
        }
        out["observation.obstacles.velocity"] = {
            "dtype": "float32",
            "shape": [2 * k_slots],
            "names": [f"{s}.v{a}" for s in slots for a in "xy"],
        }
        out["observation.obstacles.kind"] = {"dtype": "int8", "shape": [k_slots], "names": slots}
        out["observation.obstacles.radius"] = {"dtype": "float32", "shape": [k_slots], "names": slots}
    return {**out, **DEFAULT_FEATURES}


def frame_columns(feature_specs: dict[str, dict[str, Any]]) -> list[Column]:
    """The data files' columns: LeRobot stores a shape-(1,) feature as a plain value."""
    return [
        Column(name, spec["dtype"], () if spec["shape"] == [1] else tuple(spec["shape"]))
        for name, spec in feature_specs.items()
    ]


def frame_values(
    rows: dict[str, np.ndarray], positions: np.ndarray, task_index: np.ndarray, obstacles: bool
) -> dict[str, np.ndarray]:
    """Every feature's values of E episodes, name -> (E, 47, *shape).

    ``rows``: dataset.zarr rows of the episodes' sequences; ``positions`` (E,) their episode
    indices; ``task_index`` (E,) int64.
    """
    e, frame = len(positions), np.arange(STEPS, dtype=np.int64)
    values = {
        "observation.scan": rows["scans"].astype(np.float32) / np.float32(MM_PER_M),
        "observation.pose": rows["pose"],
        "observation.goal": rows["goal"],
        "action": rows["cmd"],
    }
    if obstacles:
        kind = rows["obstacle_kind"]  # (E, K)
        empty = kind == EMPTY
        for name, array in (("position", rows["obstacles"]), ("velocity", rows["obstacle_velocity"])):
            tracks = np.where(
                empty[:, None, :, None], np.float32(0), array.transpose(0, 2, 1, 3)
            )  # (E, 47, K, 2)
            values[f"observation.obstacles.{name}"] = tracks.reshape(e, STEPS, -1)
        values["observation.obstacles.kind"] = np.broadcast_to(kind[:, None, :], (e, STEPS, kind.shape[1]))
        radius = np.where(empty, np.float32(0), rows["obstacle_radius"])
        values["observation.obstacles.radius"] = np.broadcast_to(
            radius[:, None, :], (e, STEPS, kind.shape[1])
        )
    values["timestamp"] = np.broadcast_to((frame / FPS).astype(np.float32), (e, STEPS))
    values["frame_index"] = np.broadcast_to(frame, (e, STEPS))
    values["episode_index"] = np.broadcast_to(positions[:, None], (e, STEPS))
    values["index"] = positions[:, None] * STEPS + frame
    values["task_index"] = np.broadcast_to(task_index[:, None], (e, STEPS))
    return values


def export_lerobot(
    dataset: Dataset, dest: StorePath, options: LeRobotOptions, console: Console
) -> ExportSummary:
    """Export ``dataset`` into ``dest`` as LeRobot v3.0 (see the module docstring); resumes an interrupted export."""
    info, order = dataset.info, export_order(dataset)
    specs = features(info.k_slots, options.obstacles)
    columns = frame_columns(specs)
    per_file = max(1, options.data_files_size_in_mb * MIB // (STEPS * sum(c.row_bytes for c in columns)))
    n = len(order.sequences)
    n_files = -(-n // per_file)
    samples = dataset.samples(["kind", "window_id", "sample_id"])
    kinds = samples.column("kind").to_numpy(zero_copy_only=False)
    present = [k for k in SEQUENCE_KINDS if (kinds == k).any()]
    task_index = {k: i for i, k in enumerate(present)}
    task_of_sequence = np.fromiter((task_index[k] for k in kinds), dtype=np.int64, count=len(kinds))

    record = ExportRecord.open(dest, identity("lerobot", info, options.model_dump()))
    started_with = len(record.files)
    if not record.complete:
        writer = _FileWriter(
            dest,
            ChunkReader(dataset, READ + (READ_OBSTACLES if options.obstacles else ())),
            order,
            columns,
            options,
            task_of_sequence,
            samples,
            present,
        )
        with progress_bar(console, "export lerobot", n, unit="episodes") as bar:
            for i in range(n_files):
                start, stop = i * per_file, min(n, (i + 1) * per_file)
                rels = writer.paths(i)
                if not record.done(*rels):
                    record.add(*writer.write(i, start, stop))
                bar.advance(stop - start)
        stats = _aggregate(dest, [writer.paths(i)[1] for i in range(n_files)], specs)
        info_json = _info_json(n, present, order, options, specs)
        record.add(
            write_small(dest, STATS_PATH, _json(stats)),
            write_small(dest, TASKS_PATH, _tasks_parquet(present)),
            write_small(dest, CARD_PATH, _card(info, order, present, info_json).encode()),
            write_small(dest, INFO_PATH, _json(info_json)),
        )
        record.finish()
        status = "resumed" if started_with else "exported"
    else:
        status = "unchanged"
    return ExportSummary(
        str(dest),
        "lerobot",
        status,
        n,
        n * STEPS,
        order.bounds,
        len(record.files),
        record.written,
        len(record.files) - record.written,
    )


class _FileWriter:
    """Writes data file i and its episodes file."""

    def __init__(
        self,
        dest: StorePath,
        reader: ChunkReader,
        order: ExportOrder,
        columns: list[Column],
        options: LeRobotOptions,
        task_of_sequence: np.ndarray,
        samples: pa.Table,
        present: list[str],
    ):
        self.dest, self.reader, self.order, self.columns, self.options = dest, reader, order, columns, options
        self.schema = schema(columns)
        self.task_of_sequence, self.samples, self.present = task_of_sequence, samples, present

    def paths(self, i: int) -> tuple[str, str]:
        """(data file, episodes file) of file number i."""
        chunk, file = divmod(i, self.options.chunks_size)
        return DATA_PATH.format(chunk_index=chunk, file_index=file), EPISODES_PATH.format(
            chunk_index=chunk, file_index=file
        )

    def write(self, i: int, start: int, stop: int) -> tuple[WrittenFile, WrittenFile]:
        """Write the frames of episodes [start, stop) and their episode rows."""
        parts: dict[str, dict[str, list[np.ndarray]]] = {
            c.name: {key: [] for key in STAT_KEYS} for c in self.columns
        }

        def groups():
            for a in range(start, stop, EPISODES_PER_ROW_GROUP):
                positions = np.arange(a, min(stop, a + EPISODES_PER_ROW_GROUP), dtype=np.int64)
                sequences = self.order.sequences[positions]
                values = frame_values(
                    self.reader.rows(sequences),
                    positions,
                    self.task_of_sequence[sequences],
                    self.options.obstacles,
                )
                for name, v in values.items():
                    for key, stat in episode_stats(v).items():
                        parts[name][key].append(stat)
                yield table(
                    self.columns,
                    {c.name: values[c.name].reshape(-1, *c.shape) for c in self.columns},
                    self.schema,
                )

        data_rel, episodes_rel = self.paths(i)
        data = write_parquet(self.dest, data_rel, self.schema, groups(), **PARQUET_OPTIONS)
        stats = {
            name: {key: np.concatenate(v) for key, v in by_key.items()} for name, by_key in parts.items()
        }
        rows = self._episode_rows(i, np.arange(start, stop, dtype=np.int64), stats)
        return data, write_parquet(self.dest, episodes_rel, rows.schema, [rows], **PARQUET_OPTIONS)

    def _episode_rows(
        self, i: int, positions: np.ndarray, stats: dict[str, dict[str, np.ndarray]]
    ) -> pa.Table:
        """meta/episodes rows of ``positions`` (E,), in LeRobot's column order, then ours."""
        chunk, file = divmod(i, self.options.chunks_size)
        sequences = self.order.sequences[positions]

        def full(value: int) -> pa.Array:
            return pa.array(np.full(len(positions), value, dtype=np.int64))

        texts = [TASKS[self.present[t]] for t in self.task_of_sequence[sequences]]
        columns: dict[str, pa.Array] = {
            "episode_index": pa.array(positions),
            "tasks": pa.array([[t] for t in texts], pa.list_(pa.string())),
            "length": full(STEPS),
            "data/chunk_index": full(chunk),
            "data/file_index": full(file),
            "dataset_from_index": pa.array(positions * STEPS),
            "dataset_to_index": pa.array((positions + 1) * STEPS),
        }
        for name, by_key in stats.items():
            for key in STAT_KEYS:
                columns[f"stats/{name}/{key}"] = _list_column(by_key[key])
        columns["meta/episodes/chunk_index"], columns["meta/episodes/file_index"] = full(chunk), full(file)
        columns["lfhcp/sequence_id"] = pa.array(sequences)
        columns["lfhcp/window_id"] = (
            self.samples.column("window_id").take(pa.array(sequences)).combine_chunks()
        )
        columns["lfhcp/sample_id"] = (
            self.samples.column("sample_id").take(pa.array(sequences)).combine_chunks()
        )
        columns["lfhcp/split"] = pa.array(self.order.split_at(positions).tolist(), pa.string())
        return pa.table(columns)


def _list_column(stat: np.ndarray) -> pa.Array:
    """(E, D) statistics as a list column: int64 for integer values, float64 otherwise (as LeRobot's rows)."""
    e, d = stat.shape
    values = stat.astype(np.int64 if np.issubdtype(stat.dtype, np.integer) else np.float64).reshape(-1)
    return pa.ListArray.from_arrays(pa.array(np.arange(0, (e + 1) * d, d, dtype=np.int32)), pa.array(values))


def _aggregate(dest: StorePath, episode_files: list[str], specs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """``meta/stats.json`` from the episodes files' statistics, one file at a time."""
    totals = {name: StatsAggregate() for name in specs}
    for rel in episode_files:
        with (dest / rel).open("rb") as f:
            rows = pq.read_table(f, columns=[f"stats/{name}/{key}" for name in specs for key in STAT_KEYS])
        for name, total in totals.items():
            total.update({key: _stat_array(rows.column(f"stats/{name}/{key}")) for key in STAT_KEYS})
    return {name: total.to_json() for name, total in totals.items()}


def _stat_array(column: pa.ChunkedArray) -> np.ndarray:
    """A list column of equal-length lists as an (E, D) array."""
    lists = column.combine_chunks()
    return lists.flatten().to_numpy().reshape(len(lists), -1)


def _info_json(
    n: int, present: list[str], order: ExportOrder, options: LeRobotOptions, specs: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    """``meta/info.json``, keys in the order of LeRobot's ``create_empty_dataset_info``."""
    return {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": n,
        "total_frames": n * STEPS,
        "total_tasks": len(present),
        "chunks_size": options.chunks_size,
        "data_files_size_in_mb": options.data_files_size_in_mb,
        "video_files_size_in_mb": VIDEO_FILE_SIZE_IN_MB,
        "fps": FPS,
        "splits": {name: f"{a}:{b}" for name, (a, b) in order.bounds.items() if b > a},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": specs,
    }


def _json(document: dict[str, Any]) -> bytes:
    """JSON as LeRobot's ``write_json`` writes it (indent 4, UTF-8)."""
    return json.dumps(document, indent=4, ensure_ascii=False).encode()


def _tasks_parquet(present: list[str]) -> bytes:
    """``meta/tasks.parquet``: task_index, with the task text as the pandas index named "task" (what LeRobot reads)."""
    pandas = {
        "index_columns": ["task"],
        "column_indexes": [
            {
                "name": None,
                "field_name": None,
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": {"encoding": "UTF-8"},
            }
        ],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "attributes": {},
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    tasks = pa.table(
        {
            "task_index": pa.array(np.arange(len(present), dtype=np.int64)),
            "task": pa.array([TASKS[k] for k in present], pa.string()),
        }
    )
    return parquet_bytes(tasks.replace_schema_metadata({"pandas": json.dumps(pandas)}))


def _card(info: DatasetInfo, order: ExportOrder, present: list[str], info_json: dict[str, Any]) -> str:
    """README.md: a LeRobot dataset card with our provenance."""
    feature_rows = [
        [f"`{name}`", spec["dtype"], tuple(spec["shape"]), _names(spec["names"])]
        for name, spec in info_json["features"].items()
    ]
    body = [
        cards.front_matter(
            info,
            ["LeRobot", "lfhcp-data", "lidar", "motion-planning", "dynamic-obstacles"],
            [(None, "data/*/*.parquet")],
        ),
        f"# LfH-CP planner dataset {info.version} (LeRobot v3.0)",
        "Exported by lfhcp-data from a published LfH-CP dataset (Learning from Hallucinating Critical Points): "
        "each episode is one planned robot motion with one sampled set of moving obstacles, rendered as 2D LiDAR "
        f"scans. {STEPS} frames per episode at {FPS} fps: `observation.scan` holds {BEAMS} ranges in metres from -135 to "
        "+135 degrees (both ends included; 5.0 = no return), `observation.pose` the robot's x, y, yaw in the window frame "
        "(plan start = origin), `observation.goal` the unit vector to the plan's end in the robot frame, `action` the "
        "commanded v (m/s) and omega (rad/s). Obstacle slots, when exported, are 0 where empty (kind 0).",
        "## Features\n\n" + cards.table(["feature", "dtype", "shape", "names"], feature_rows),
        "## Tasks\n\n"
        + cards.table(
            ["task_index", "task", "sequence kind"], [[i, TASKS[k], k] for i, k in enumerate(present)]
        ),
        "## How to load\n\n```python\nfrom lerobot.datasets.lerobot_dataset import LeRobotDataset\n\n"
        'ds = LeRobotDataset("lfhcp/planner", root="path/to/this/folder")\n'
        'train = LeRobotDataset("lfhcp/planner", root="path/to/this/folder", episodes=list(range(*map(int, ds.meta.info["splits"]["train"].split(":")))))\n```',
        cards.provenance(info, order.bounds, "episodes"),
        "## meta/info.json\n\n```json\n" + json.dumps(info_json, indent=4) + "\n```",
    ]
    return "\n\n".join(body) + "\n"


def _names(names: list[str] | None) -> str:
    """A feature's entry names for the card: all of a short list, the ends of a long one."""
    if not names:
        return ""
    return ", ".join(names) if len(names) <= 4 else f"{names[0]} .. {names[-1]}"


LEROBOT = ExportFormat(
    LeRobotOptions, export_lerobot, "a LeRobot v3.0 dataset: one episode per sequence, 47 frames at 10 fps"
)
