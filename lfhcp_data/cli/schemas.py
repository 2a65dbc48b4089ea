"""The JSON Schemas of everything we write, shipped in ``lfhcp_data/schemas/``; a test keeps them in sync.

``lfhcp-data schemas`` lists the shipped files; ``lfhcp-data schemas DIR`` writes them there (``make
schemas`` regenerates the package's copy after a model changes).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import pyarrow as pa
import typer

from lfhcp_data.config.pipeline import PipelineConfig
from lfhcp_data.dataset.format import MANIFEST_SCHEMA, SAMPLES_SCHEMA
from lfhcp_data.dataset.info import DatasetInfo
from lfhcp_data.evaluate.results import EPISODES_SCHEMA, TRAJECTORIES_SCHEMA
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.evaluate.worlds import WorldsFile
from lfhcp_data.layout import EVALUATION_EPISODES, EVALUATION_TRAJECTORIES
from lfhcp_data.stages.coverage.document import COVERAGE_SCHEMA, Coverage
from lfhcp_data.stages.ingest import ODOMETRY_TABLE_SCHEMA
from lfhcp_data.stages.window import INDEX_SCHEMA
from lfhcp_data.store.manifest import StageManifest

app = typer.Typer()


def shipped_schemas() -> Any:
    """The folder of the schemas shipped as package data (a Traversable)."""
    return resources.files("lfhcp_data") / "schemas"


def arrow_schema_json(schema: pa.Schema, title: str) -> dict[str, Any]:
    """A JSON description of a Parquet table's columns: name, Arrow type, nullability, metadata."""
    columns = []
    for f in schema:
        meta = {k.decode(): v.decode() for k, v in (f.metadata or {}).items()}
        columns.append({"name": f.name, "type": str(f.type), "nullable": f.nullable, **meta})
    return {"title": title, "kind": "parquet-table", "columns": columns}


def _exports() -> dict[str, Callable[[], dict[str, Any]]]:
    return {
        "stage-manifest.schema.json": StageManifest.model_json_schema,
        "pipeline.schema.json": PipelineConfig.model_json_schema,
        "odometry.schema.json": lambda: arrow_schema_json(ODOMETRY_TABLE_SCHEMA, "ingest/odometry.parquet"),
        "window-index.schema.json": lambda: arrow_schema_json(INDEX_SCHEMA, "window/index.parquet"),
        "dataset.schema.json": DatasetInfo.model_json_schema,
        "dataset-samples.schema.json": lambda: arrow_schema_json(SAMPLES_SCHEMA, "samples.parquet"),
        "dataset-manifest.schema.json": lambda: arrow_schema_json(MANIFEST_SCHEMA, "manifest.parquet"),
        "coverage.schema.json": Coverage.model_json_schema,
        "coverage-table.schema.json": lambda: arrow_schema_json(COVERAGE_SCHEMA, "coverage/coverage.parquet"),
        "worlds.schema.json": WorldsFile.model_json_schema,
        "evaluation-summary.schema.json": EvaluationSummary.model_json_schema,
        "evaluation-episodes.schema.json": lambda: arrow_schema_json(EPISODES_SCHEMA, EVALUATION_EPISODES),
        "evaluation-trajectories.schema.json": lambda: arrow_schema_json(
            TRAJECTORIES_SCHEMA, EVALUATION_TRAJECTORIES
        ),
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


@app.command()
def schemas(
    folder: Annotated[
        Path | None,
        typer.Argument(
            help="Where to write every schema; without it, list the shipped ones.", show_default=False
        ),
    ] = None,
) -> None:
    """The JSON Schemas of manifests, configuration, tables and documents: list them, or write them to FOLDER."""
    if folder is None:
        for entry in sorted(shipped_schemas().iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".json"):
                typer.echo(entry)
        return
    for path in write_all(folder):
        typer.echo(path)
