"""How to run stages (not what to compute): never part of a fingerprint, never changes output bytes."""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass, field

from rich.console import Console

from lfhcp_data.executors import Executor, ExecutorPool


@dataclass(frozen=True)
class RunOptions:
    """Where and how a run's stages execute: sources, workers, device, lock wait, console, executor."""

    sources: tuple[str, ...] | None = None  # ingest sources; None = reuse the run's, else synthetic
    workers: int = 1
    device: str = "cpu"
    wait_s: float = 0.0  # how long to wait for another process's lock on the run
    console: Console = field(default_factory=lambda: Console(stderr=True))
    executor: str = (
        "local"  # where parallel tasks run: local (processes), dask (a running cluster) or dask-local
    )
    scheduler: str | None = None  # the Dask scheduler of executor "dask": tcp://HOST:PORT or a scheduler file
    #: the executor shared by the stages of one run (``run_stages`` holds its scope); new for every RunOptions
    pool: ExecutorPool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "pool", ExecutorPool(self.executor, self.workers, self.scheduler, self.console)
        )

    def open_executor(self) -> AbstractContextManager[Executor]:
        """The executor of these options for one stage's tasks: the run's shared one inside ``run_stages``
        (a Dask cluster is started or joined once per run), else one opened for this block alone."""
        return self.pool.lease()
