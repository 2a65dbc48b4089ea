"""Export to Parquet for Hugging Face ``datasets``: one row per sequence, one set of files per split.

Files are ``data/{split}-NNNNN-of-NNNNN.parquet``, the layout ``push_to_hub`` writes, which
``datasets.load_dataset("parquet", data_dir=DEST)`` maps to splits by name (train, val, test and
gap, see order.py); ``README.md`` names them again in its ``configs`` so ``load_dataset(DEST)`` and
the Hub find them too. Every file declares its features under the schema metadata key
``huggingface`` exactly as ``datasets`` writes them (columns.py):

    every column of samples.parquet   Value (sequence_id, window_id, sample_id, kind, ...)
    scans                             Array2D (47, 720) float32, m (5.0 = no return)
    pose, cmd, goal                   Array2D (47, 3), (47, 2), (47, 2) float32
    obstacles, obstacle_velocity      Array3D (K, 47, 2) float32, window frame; NaN in empty slots
    obstacle_kind, obstacle_radius    List (K,) int8 and float32 (m)

Row groups hold ``row_group_mb`` MiB of Arrow data (128 by default: the Hub's viewer reads row
groups of up to about 286 MiB), ``row_groups_per_file`` of them per file, zstd-compressed. Memory
holds one row group.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pyarrow as pa
from rich.console import Console

from lfhcp_data.dataset.format import ARRAY_SPECS, MM_PER_M, SAMPLES_SCHEMA, STEPS
from lfhcp_data.dataset.info import DatasetInfo
from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.export import cards
from lfhcp_data.export.columns import Column, schema, table
from lfhcp_data.export.files import write_parquet, write_small
from lfhcp_data.export.format import ExportFormat
from lfhcp_data.export.options import MIB, HfOptions
from lfhcp_data.export.order import EXPORT_SPLITS, ExportOrder, export_order
from lfhcp_data.export.reader import ChunkReader
from lfhcp_data.export.record import ExportRecord
from lfhcp_data.export.summary import ExportSummary, identity
from lfhcp_data.progress import progress_bar
from lfhcp_data.store.location import StorePath

FILE_NAME = "data/{split}-{index:05d}-of-{count:05d}.parquet"
CARD_PATH = "README.md"
PARQUET_OPTIONS = {"compression": "zstd"}
ARRAYS = ("scans", "pose", "cmd", "goal")
OBSTACLE_ARRAYS = ("obstacles", "obstacle_velocity", "obstacle_kind", "obstacle_radius")


def hf_columns(k_slots: int, obstacles: bool) -> list[Column]:
    """The columns of every file: samples.parquet's, then the arrays (scans in metres, as float32)."""
    columns = [
        Column(f.name, "string" if f.type == pa.string() else np.dtype(f.type.to_pandas_dtype()).name)
        for f in SAMPLES_SCHEMA
    ]
    for name in ARRAYS + (OBSTACLE_ARRAYS if obstacles else ()):
        spec = ARRAY_SPECS[name]
        columns.append(Column(name, "float32" if name == "scans" else spec.dtype, spec.shape(1, k_slots)[1:]))
    return columns


def export_hf(dataset: Dataset, dest: StorePath, options: HfOptions, console: Console) -> ExportSummary:
    """Export ``dataset`` into ``dest`` as Hugging Face Parquet (see the module docstring); resumes an interrupted export."""
    info, order = dataset.info, export_order(dataset)
    columns = hf_columns(info.k_slots, options.obstacles)
    rows_per_group = max(1, options.row_group_mb * MIB // sum(c.row_bytes for c in columns))
    rows_per_file = rows_per_group * options.row_groups_per_file
    files = [
        (split, index, count, start + index * rows_per_file, min(stop, start + (index + 1) * rows_per_file))
        for split, (start, stop) in order.bounds.items()
        for count in [-(-(stop - start) // rows_per_file)]
        for index in range(count)
    ]
    n = len(order.sequences)

    record = ExportRecord.open(dest, identity("hf", info, options.model_dump()))
    started_with = len(record.files)
    if not record.complete:
        reader = ChunkReader(dataset, ARRAYS + (OBSTACLE_ARRAYS if options.obstacles else ()))
        samples = dataset.samples()
        file_schema = schema(columns)
        with progress_bar(console, "export hf", n, unit="sequences") as bar:
            for split, index, count, start, stop in files:
                rel = FILE_NAME.format(split=split, index=index, count=count)
                if not record.done(rel):
                    groups = _groups(
                        reader, samples, order, columns, file_schema, start, stop, rows_per_group
                    )
                    record.add(write_parquet(dest, rel, file_schema, groups, **PARQUET_OPTIONS))
                bar.advance(stop - start)
        record.add(write_small(dest, CARD_PATH, _card(info, order, columns).encode()))
        record.finish()
        status = "resumed" if started_with else "exported"
    else:
        status = "unchanged"
    return ExportSummary(
        str(dest),
        "hf",
        status,
        n,
        n * STEPS,
        order.bounds,
        len(record.files),
        record.written,
        len(record.files) - record.written,
    )


def _groups(
    reader: ChunkReader,
    samples: pa.Table,
    order: ExportOrder,
    columns: list[Column],
    file_schema: pa.Schema,
    start: int,
    stop: int,
    rows_per_group: int,
) -> Iterator[pa.Table]:
    """The row groups of export positions [start, stop), one table of rows_per_group rows at a time."""
    for a in range(start, stop, rows_per_group):
        sequences = order.sequences[a : min(stop, a + rows_per_group)]
        rows = reader.rows(sequences)
        rows["scans"] = rows["scans"].astype(np.float32) / np.float32(MM_PER_M)
        picked = samples.take(pa.array(sequences))
        for field in SAMPLES_SCHEMA:
            column = picked.column(field.name)
            rows[field.name] = column.to_pylist() if field.type == pa.string() else column.to_numpy()
        yield table(columns, rows, file_schema)


def _card(info: DatasetInfo, order: ExportOrder, columns: list[Column]) -> str:
    """README.md: a Hugging Face dataset card with the split files, the features and our provenance."""
    splits = [name for name in EXPORT_SPLITS if order.bounds[name][1] > order.bounds[name][0]]
    described = {f.name: (f.metadata or {}).get(b"description", b"").decode() for f in SAMPLES_SCHEMA}
    described.update(
        {
            name: spec.description + (f" ({spec.unit})" if spec.unit else "")
            for name, spec in ARRAY_SPECS.items()
        }
    )
    described["scans"] = (
        "range per beam, m (5.0 = no return), 720 beams from -135 to +135 degrees, scans at 10 Hz"
    )
    feature_rows = [
        [f"`{c.name}`", c.feature["_type"], c.dtype, c.shape or "", described.get(c.name, "")]
        for c in columns
    ]
    body = [
        cards.front_matter(
            info,
            ["lfhcp-data", "lidar", "motion-planning", "dynamic-obstacles"],
            [(s, f"data/{s}-*") for s in splits],
        ),
        f"# LfH-CP planner dataset {info.version} (Parquet)",
        "Exported by lfhcp-data from a published LfH-CP dataset (Learning from Hallucinating Critical Points). One row per "
        "sequence: one planned robot motion (window) with one sampled set of moving obstacles, rendered as 47 LiDAR scans at 10 Hz "
        "with the robot's pose, commands and goal at each scan.",
        "## How to load\n\n```python\nfrom datasets import load_dataset\n\n"
        'splits = load_dataset("parquet", data_dir="path/to/this/folder")  # train, val, test (and gap)\n'
        'train = splits["train"].with_format("numpy")  # train[0]["scans"]: (47, 720) float32 m\n```',
        "## Features\n\n" + cards.table(["column", "feature", "dtype", "shape", "meaning"], feature_rows),
        cards.provenance(info, order.bounds, "rows"),
    ]
    return "\n\n".join(body) + "\n"


HF = ExportFormat(
    HfOptions, export_hf, "Parquet files for Hugging Face datasets: one row per sequence, scans as Array2D"
)
