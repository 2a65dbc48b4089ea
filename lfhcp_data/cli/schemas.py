"""Export the JSON Schemas of everything we write to ``schemas/``; a test keeps them in sync.

Run ``lfhcp-data schemas`` (or ``make schemas``) after changing a model.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import pyarrow as pa
import typer

from ..config.pipeline import PipelineConfig
from ..dataset.format import MANIFEST_SCHEMA, SAMPLES_SCHEMA
from ..dataset.info import DatasetInfo
from ..stages.coverage.document import COVERAGE_SCHEMA, Coverage
from ..stages.ingest import ODOMETRY_TABLE_SCHEMA
from ..stages.window import INDEX_SCHEMA
from ..store.manifest import StageManifest

SCHEMAS_DIR = Path(__file__).resolve().parents[2] / "schemas"


def arrow_schema_json(schema: pa.Schema, title: str) -> dict[str, Any]:
    """A JSON description of a Parquet table's columns: name, Arrow type, nullability, metadata."""
    columns = []
    for f in schema:
        meta = {k.decode(): v.decode() for k, v in (f.metadata or {}).items()}
        columns.append({"name": f.name, "type": str(f.type), "nullable": f.nullable, **meta})
    return {"title": title, "kind": "parquet-table", "columns": columns}


def _exports() -> dict[str, Callable[[], dict[str, Any]]]:
    return {
        "stage-manifest.schema.json": lambda: StageManifest.model_json_schema(),
        "pipeline.schema.json": lambda: PipelineConfig.model_json_schema(),
        "odometry.schema.json": lambda: arrow_schema_json(ODOMETRY_TABLE_SCHEMA, "ingest/odometry.parquet"),
        "window-index.schema.json": lambda: arrow_schema_json(INDEX_SCHEMA, "window/index.parquet"),
        "dataset.schema.json": lambda: DatasetInfo.model_json_schema(),
        "dataset-samples.schema.json": lambda: arrow_schema_json(SAMPLES_SCHEMA, "samples.parquet"),
        "dataset-manifest.schema.json": lambda: arrow_schema_json(MANIFEST_SCHEMA, "manifest.parquet"),
        "coverage.schema.json": lambda: Coverage.model_json_schema(),
        "coverage-table.schema.json": lambda: arrow_schema_json(COVERAGE_SCHEMA, "coverage/coverage.parquet"),
    }


def render_all() -> dict[str, str]:
    """File name -> JSON text of every exported schema (stable formatting)."""
    return {name: json.dumps(make(), indent=2, sort_keys=True) + "\n" for name, make in _exports().items()}


def write_all(folder: Path) -> list[Path]:
    """Write every schema into ``folder``; returns the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in render_all().items():
        (folder / name).write_text(text)
        written.append(folder / name)
    return written


def register(app: typer.Typer) -> None:
    """Add ``schemas`` to ``app``."""

    @app.command()
    def schemas(folder: Annotated[Path, typer.Argument(help="Where to write the schemas.")] = SCHEMAS_DIR) -> None:
        """Export the JSON Schemas of manifests, configuration and tables (keeps schemas/ current)."""
        for path in write_all(folder):
            typer.echo(path)
