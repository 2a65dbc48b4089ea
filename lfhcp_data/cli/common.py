"""Options every command shares, and the one place user-facing errors become exit codes."""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console

from ..config.pipeline import DEFAULT_PIPELINE, PipelineConfig, load_pipeline
from ..errors import InputError, LfhcpError
from ..executors import ExecutorKind, check_executor
from ..stages.base import RunOptions
from ..store.run import RunDir

console = Console(stderr=True)

RunOpt = Annotated[str, typer.Option("--run", help="Run store holding one folder per stage: a folder, or an fsspec URL every worker can reach (s3://bucket/runs/x).")]
RunOptionOpt = Annotated[
    list[str] | None,
    typer.Option("--run-option", help="fsspec option KEY=VALUE for a --run URL, e.g. endpoint_url=http://127.0.0.1:9000 (repeatable)."),
]
PipelineOpt = Annotated[str, typer.Option("--pipeline", help="Pipeline TOML: a name (quick, paper) or a path.")]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override one parameter, e.g. --set window.stride=1 (repeatable)."),
]
WaitOpt = Annotated[float, typer.Option("--wait", help="Seconds to wait if another process holds the run.")]
WorkersOpt = Annotated[int, typer.Option("--workers", min=1, help="Worker processes for parallel stages (default: all cores).")]
DeviceOpt = Annotated[str, typer.Option("--device", help="Torch device for training and decoding: cpu, or cuda when present.")]
ExecutorOpt = Annotated[ExecutorKind, typer.Option("--executor", help="Where sample, render and coverage run their tasks: local processes, "
                                                   "a running Dask cluster (with --scheduler), or a Dask LocalCluster of --workers workers on 127.0.0.1.")]
SchedulerOpt = Annotated[str | None, typer.Option("--scheduler", help="The Dask scheduler of --executor dask: tcp://HOST:PORT, or a scheduler file.")]
DEFAULT_WORKERS = os.cpu_count() or 1
DEFAULT_RUN = "runs/default"

F = TypeVar("F", bound=Callable[..., Any])


def reports_errors(func: F) -> F:
    """Print an LfhcpError as one red line and exit 1, instead of a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except LfhcpError as exc:
            console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def key_values(items: list[str] | None, flag: str = "--storage-option") -> dict[str, Any]:
    """``KEY=VALUE`` strings (fsspec options) as a dict; values are read as JSON when they parse, else kept as text."""
    parsed: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(flag, item, "not KEY=VALUE", f"write e.g. {flag} endpoint_url=http://127.0.0.1:9000")
        try:
            parsed[key] = json.loads(value)
        except json.JSONDecodeError:
            parsed[key] = value
    return parsed


def resolve(run: str, run_option: list[str] | None, pipeline: str, overrides: list[str] | None) -> tuple[RunDir, PipelineConfig]:
    """The run store (folder or URL, with its ``--run-option``s) and the validated pipeline configuration."""
    config, _ = load_pipeline(pipeline or DEFAULT_PIPELINE, overrides or [])
    return RunDir(run, key_values(run_option, "--run-option")), config


def options(**kwargs: Any) -> RunOptions:
    """Run options with the CLI's console; an executor that cannot work (an unreachable scheduler) fails here, before any stage runs."""
    run_options = RunOptions(console=console, **kwargs)
    check_executor(run_options.executor, run_options.scheduler, connect=True)
    return run_options
