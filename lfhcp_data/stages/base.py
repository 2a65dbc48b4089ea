"""What a stage is: a name, a code version, its upstream stages and a ``run`` over a context."""

from __future__ import annotations

from abc import ABC, abstractmethod
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from collections.abc import Mapping
from typing import Any, ClassVar

from rich.console import Console

from ..config.base import StrictModel
from ..config.pipeline import PipelineConfig
from ..executors import Executor, ExecutorPool
from ..store.hashing import Hashed
from ..store.manifest import StageManifest
from ..store.location import StorePath
from ..store.paths import SCRATCH
from ..store.run import RunDir


@dataclass(frozen=True)
class RunOptions:
    """How to run (not what to compute): never part of a fingerprint, never changes output bytes."""

    sources: tuple[str, ...] | None = None  # ingest sources; None = reuse the run's, else synthetic
    workers: int = 1
    device: str = "cpu"
    wait_s: float = 0.0  # how long to wait for another process's lock on the run
    console: Console = field(default_factory=lambda: Console(stderr=True))
    executor: str = "local"  # where parallel tasks run: local (processes), dask (a running cluster) or dask-local
    scheduler: str | None = None  # the Dask scheduler of executor "dask": tcp://HOST:PORT or a scheduler file
    #: the executor shared by the stages of one run (``run_stages`` holds its scope); new for every RunOptions
    pool: ExecutorPool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pool", ExecutorPool(self.executor, self.workers, self.scheduler, self.console))

    def open_executor(self) -> AbstractContextManager[Executor]:
        """The executor of these options for one stage's tasks: the run's shared one inside ``run_stages``
        (a Dask cluster is started or joined once per run), else one opened for this block alone."""
        return self.pool.lease()


@dataclass
class StageContext:
    """Everything a running stage may touch."""

    run: RunDir
    out: StorePath  # the stage's own folder (on disk or at a URL): the only place it writes
    config: StrictModel  # the stage's table of the pipeline
    upstream: dict[str, StageManifest]
    options: RunOptions
    inputs: dict[str, str] = field(default_factory=dict)  # the fingerprints of what it reads, as planned

    @property
    def scratch(self) -> StorePath:
        """A folder for resumable work in progress: kept while the stage is partial for this
        fingerprint, never listed as an output, removed when the stage completes."""
        return self.out / SCRATCH

    def upstream_dir(self, stage: str) -> StorePath:
        """The folder of an upstream stage (read-only for this stage)."""
        return self.run.stage_dir(stage)


@dataclass
class StageResult:
    """What a stage reports for its manifest besides its files."""

    rows: dict[str, int] = field(default_factory=dict)
    counts: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    #: output files the stage has hashed already (path relative to its folder -> row): not read again
    hashed: Mapping[str, Hashed] = field(default_factory=dict)


class Stage(ABC):
    """One step of the pipeline. Subclasses set the class variables and implement :meth:`run`."""

    name: ClassVar[str]
    code_version: ClassVar[str]  # bump whenever the stage's output bytes would change
    upstream: ClassVar[tuple[str, ...]] = ()

    def config(self, pipeline: PipelineConfig) -> StrictModel:
        """This stage's table of the pipeline configuration."""
        return getattr(pipeline, self.name)

    def input_fingerprints(
        self, run: RunDir, upstream_fingerprints: dict[str, str], options: RunOptions
    ) -> dict[str, str] | None:
        """Fingerprints of what the stage reads; None when they cannot be known yet."""
        return dict(upstream_fingerprints)

    @abstractmethod
    def run(self, ctx: StageContext) -> StageResult:
        """Compute the stage's outputs into ``ctx.out``, each file written atomically."""
