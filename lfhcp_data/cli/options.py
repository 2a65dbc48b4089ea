"""The options commands share, declared once, and the one place user-facing errors become exit codes.

A command names the option groups it takes as keyword parameters typed with a group class, and
:func:`command` puts the groups' options into its signature for Typer::

    @app.command()
    @command
    def status(*, store: RunStore, choice: PipelineChoice, as_json: JsonOpt = False) -> None: ...

so a new command states only what is new. The groups: :class:`Storage` (``--storage-option``),
:class:`RunStore` (``--run`` and ``--storage-option``), :class:`PipelineChoice` (``--pipeline``,
``--set``), :class:`Wait` (``--wait``), :class:`Workers` (``--workers``), :class:`Cluster`
(``--executor``, ``--scheduler``) and :class:`Device` (``--device``): a command takes only the
groups whose options it uses.
"""

from __future__ import annotations

import functools
import inspect
import json
import os
import re
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated, Any, TypeVar, cast, get_type_hints

import typer
from rich.console import Console

from lfhcp_data.config.run_pipeline import ChosenPipeline, RunPipeline, choose_pipeline
from lfhcp_data.errors import InputError, InputWarning, LfhcpError, RenamedKeyWarning
from lfhcp_data.executors import ExecutorKind, check_executor
from lfhcp_data.layout import RUN_PIPELINE
from lfhcp_data.models.device import check_device_name, resolve_device
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.staleness import config_changes
from lfhcp_data.store.location import configure_storage
from lfhcp_data.store.run import RunDir

console = Console(stderr=True)

DEFAULT_RUN = "runs/default"
DEFAULT_WORKERS = os.cpu_count() or 1
#: --storage-option keys shown as given in recorded command lines; every other value is a secret.
PUBLIC_STORAGE_KEYS = frozenset(
    {"endpoint_url", "region_name", "anon", "use_ssl", "requester_pays", "version_aware"}
)

StorageOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--storage-option",
        help="fsspec option KEY=VALUE for every URL of the command (the run store, datasets, destinations), "
        "e.g. endpoint_url=http://127.0.0.1:9000 (repeatable). Values reach the filesystems through fsspec's configuration, "
        "never a manifest, a log or a task.",
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON for scripts instead of tables.")]


def key_values(items: list[str] | None, flag: str = "--storage-option") -> dict[str, Any]:
    """``KEY=VALUE`` strings (fsspec options) as a dict; values are read as JSON when they parse, else kept as text."""
    parsed: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(flag, item, "not KEY=VALUE", f"write {flag} KEY=VALUE")
        try:
            parsed[key] = json.loads(value)
        except json.JSONDecodeError:
            parsed[key] = value
    return parsed


def redacted(words: list[str]) -> list[str]:
    """A command line with the value of every ``--storage-option`` whose key may be a secret replaced by ``***``."""
    out = []
    for i, word in enumerate(words):
        if word.startswith("--storage-option="):
            out.append("--storage-option=" + _redact(word.partition("=")[2]))
        elif i and words[i - 1] == "--storage-option":
            out.append(_redact(word))
        else:
            out.append(word)
    return out


def _redact(item: str) -> str:
    key, sep, _ = item.partition("=")
    return item if key in PUBLIC_STORAGE_KEYS or not sep else f"{key}=***"


@dataclass(frozen=True)
class Storage:
    """``--storage-option``: fsspec options for every URL a command reads or writes."""

    options: dict[str, Any]

    def configure(self, *urls: str) -> dict[str, Any]:
        """Register the options for the filesystems of ``urls``; returns them."""
        for url in urls:
            configure_storage(url, self.options)
        return self.options


@dataclass(frozen=True)
class RunStore:
    """``--run`` and ``--storage-option``: the run store, a folder or an fsspec URL."""

    run: str
    storage_options: dict[str, Any]

    def run_dir(self) -> RunDir:
        """The run store, its URL's filesystem configured with the storage options."""
        return RunDir(self.run, self.storage_options)

    def configure(self, *urls: str) -> dict[str, Any]:
        """Register the storage options for the filesystems of ``urls`` too (datasets, destinations); returns them."""
        for url in urls:
            configure_storage(url, self.storage_options)
        return self.storage_options


@dataclass(frozen=True)
class PipelineChoice:
    """``--pipeline`` and ``--set``: the pipeline asked for (None: the run's recorded one, else the default)."""

    pipeline: str | None
    overrides: tuple[str, ...]

    def resolve(self, run: RunDir, announce: bool = True) -> ChosenPipeline:
        """The pipeline this command uses on ``run``; with ``announce``, say which keys differ from the
        run's record before anything is written."""
        chosen = choose_pipeline(
            run.pipeline_record(), str(run.root / RUN_PIPELINE), self.pipeline, self.overrides
        )
        if announce and chosen.differs and chosen.recorded is not None:
            changes = config_changes(chosen.recorded.config, chosen.pipeline.config.model_dump(mode="json"))
            shown = "; ".join(f"{c.key} {c.old!r} -> {c.new!r}" for c in changes[:8]) + (
                f"; and {len(changes) - 8} more" if len(changes) > 8 else ""
            )
            console.print(
                f"[yellow]note:[/] run {run.root} was made with pipeline {_described(chosen.recorded)}; this command uses "
                f"{_described(RunPipeline.of(chosen.pipeline))}, which differs in {len(changes)} key(s): {shown}",
                highlight=False,
                soft_wrap=True,
            )
        return chosen


def _described(record: RunPipeline) -> str:
    return record.pipeline + "".join(f" --set {o}" for o in record.overrides)


@dataclass(frozen=True)
class Wait:
    """``--wait``: how long a command that writes a run waits for another process holding it."""

    wait_s: float


@dataclass(frozen=True)
class Workers:
    """``--workers``: worker processes for parallel tasks."""

    n_workers: int


@dataclass(frozen=True)
class Cluster:
    """``--executor`` and ``--scheduler``: where parallel stage tasks run."""

    executor_kind: str
    scheduler_address: str | None


@dataclass(frozen=True)
class Device:
    """``--device``: the torch device of training and decoding."""

    device_name: str


def run_options(
    wait: Wait,
    workers: Workers | None = None,
    cluster: Cluster | None = None,
    device: Device | None = None,
    **extra: Any,
) -> RunOptions:
    """Run options with the CLI's console from the groups a command takes (the others at their defaults);
    a device or executor that cannot work fails here, before any stage runs."""
    values: dict[str, Any] = {"wait_s": wait.wait_s, **extra}
    if workers is not None:
        values["workers"] = workers.n_workers
    if device is not None:
        values["device"] = checked_device(device.device_name)
    if cluster is not None:
        check_executor(cluster.executor_kind, cluster.scheduler_address, connect=True)
        values.update(executor=cluster.executor_kind, scheduler=cluster.scheduler_address)
    return RunOptions(console=console, **values)


def checked_device(device: str) -> str:
    """``device`` once it names a device this machine has (torch is imported only for a CUDA one)."""
    if check_device_name(device) != "cpu":
        resolve_device(device)
    return device


def _param(name: str, annotation: Any, default: Any) -> inspect.Parameter:
    return inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=annotation, default=default)


#: Each group: its CLI parameters (name, annotated type, default) and how their values make the group.
GROUPS: dict[type, tuple[list[inspect.Parameter], Callable[..., Any]]] = {
    Storage: (
        [_param("storage_option", StorageOpt, None)],
        lambda storage_option: Storage(key_values(storage_option)),
    ),
    RunStore: (
        [
            _param(
                "run",
                Annotated[
                    str,
                    typer.Option(
                        "--run",
                        help="Run store holding one folder per stage: a folder, or an fsspec URL every worker can reach (s3://bucket/runs/x).",
                    ),
                ],
                DEFAULT_RUN,
            ),
            _param("storage_option", StorageOpt, None),
        ],
        lambda run, storage_option: RunStore(run, key_values(storage_option)),
    ),
    PipelineChoice: (
        [
            _param(
                "pipeline",
                Annotated[
                    str | None,
                    typer.Option(
                        "--pipeline",
                        help="Pipeline TOML: a name (lfhcp-data pipelines lists them) or a path. "
                        "Default: the one the run was made with, else quick.",
                        show_default=False,
                    ),
                ],
                None,
            ),
            _param(
                "set_",
                Annotated[
                    list[str] | None,
                    typer.Option(
                        "--set", help="Override one parameter, e.g. --set window.stride=1 (repeatable)."
                    ),
                ],
                None,
            ),
        ],
        lambda pipeline, set_: PipelineChoice(pipeline, tuple(set_ or ())),
    ),
    Wait: (
        [
            _param(
                "wait_s",
                Annotated[
                    float,
                    typer.Option("--wait", min=0, help="Seconds to wait if another process holds the run."),
                ],
                0.0,
            )
        ],
        Wait,
    ),
    Workers: (
        [
            _param(
                "n_workers",
                Annotated[
                    int,
                    typer.Option(
                        "--workers",
                        min=1,
                        help="Worker processes for parallel tasks.",
                        show_default="all cores",
                    ),
                ],
                DEFAULT_WORKERS,
            )
        ],
        Workers,
    ),
    Cluster: (
        [
            _param(
                "executor_kind",
                Annotated[
                    ExecutorKind,
                    typer.Option(
                        "--executor",
                        help="Where parallel tasks run: local processes, a running Dask "
                        "cluster (with --scheduler), or a Dask LocalCluster of --workers workers on 127.0.0.1.",
                    ),
                ],
                "local",
            ),
            _param(
                "scheduler_address",
                Annotated[
                    str | None,
                    typer.Option(
                        "--scheduler",
                        help="The Dask scheduler of --executor dask: tcp://HOST:PORT, or a scheduler file.",
                    ),
                ],
                None,
            ),
        ],
        Cluster,
    ),
    Device: (
        [
            _param(
                "device_name",
                Annotated[
                    str,
                    typer.Option(
                        "--device", help="Torch device of training and decoding: cpu, cuda or cuda:N."
                    ),
                ],
                "cpu",
            )
        ],
        Device,
    ),
}

F = TypeVar("F", bound=Callable[..., Any])


#: reStructuredText roles (:class:`X`, :func:`x`) and inline literals (``x``) of docstrings.
_RST_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_RST_LITERAL = re.compile(r"``([^`]+)``")


def plain_text(doc: str) -> str:
    """A docstring as help text: reStructuredText markup removed (``x`` and :class:`x` become x), and
    each paragraph on one line, for the help to wrap at the terminal's width."""
    paragraphs = inspect.cleandoc(doc).split("\n\n")
    text = "\n\n".join(" ".join(line.strip() for line in paragraph.splitlines()) for paragraph in paragraphs)
    return _RST_LITERAL.sub(r"\1", _RST_ROLE.sub(r"\1", text))


_default_showwarning = warnings.showwarning


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """Our own warnings as one yellow line on the console (no source line); any other as Python shows it."""
    if issubclass(category, RenamedKeyWarning | InputWarning):
        console.print(f"[yellow]warning:[/] {message}", highlight=False, soft_wrap=True)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


def command(func: F, groups: Mapping[str, type] | None = None) -> F:
    """Give ``func`` the options of every group it asks for (by parameter type, and ``groups``: parameter
    name -> group, passed as keywords to a ``**kwargs`` function), report LfhcpErrors as one red line
    (exit 1), and give Typer its docstring as plain text."""
    hints = get_type_hints(func, include_extras=True)
    own = {
        name: p
        for name, p in inspect.signature(func).parameters.items()
        if p.kind is not inspect.Parameter.VAR_KEYWORD
    }
    wanted = {name: hints[name] for name in own if hints.get(name) in GROUPS} | dict(groups or {})
    params = [
        p.replace(annotation=hints.get(name, p.annotation)) for name, p in own.items() if name not in wanted
    ]
    for group in wanted.values():
        params += GROUPS[group][0]

    @functools.wraps(func)
    def wrapper(**kwargs: Any) -> Any:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("always", RenamedKeyWarning)
                warnings.showwarning = _show_warning
                for name, group in wanted.items():
                    group_params, build = GROUPS[group]
                    kwargs[name] = build(**{p.name: kwargs.pop(p.name) for p in group_params})
                return func(**kwargs)
        except LfhcpError as exc:
            console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            raise typer.Exit(130) from None

    params.sort(key=lambda p: p.kind)  # Typer's arguments (positional) first, then the options
    wrapper.__doc__ = plain_text(func.__doc__ or "")
    typed = cast(F, wrapper)  # functools.wraps keeps func's type at run time; mypy cannot see that
    typed.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
    typed.__annotations__ = {p.name: p.annotation for p in params}
    return typed
