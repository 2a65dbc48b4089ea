"""Choosing an executor: the ``--executor`` names, their checks, and opening one for a stage."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Literal, get_args

from rich.console import Console

from . import dask
from .base import Executor, ExecutorError
from .local import LocalExecutor

ExecutorKind = Literal["local", "dask", "dask-local"]
EXECUTORS: tuple[str, ...] = get_args(ExecutorKind)


def check_executor(kind: str, scheduler: str | None, connect: bool = False) -> None:
    """An ExecutorError for a choice that cannot work; with ``connect``, also an unreachable scheduler.

    Commands check before any stage runs, so a wrong address fails in seconds instead of after
    the stages that come before the first parallel one (training, for ``generate``).
    """
    if kind not in EXECUTORS:
        raise ExecutorError(f"unknown executor {kind!r}. Fix: use one of {', '.join(EXECUTORS)}")
    if kind == "dask" and not scheduler:
        raise ExecutorError("--executor dask needs the cluster's scheduler. Fix: add --scheduler tcp://HOST:PORT "
                            "(or a scheduler file), or start a cluster on this machine with --executor dask-local")
    if kind != "dask" and scheduler:
        raise ExecutorError(f"--scheduler is only used by --executor dask, not {kind}. Fix: add --executor dask, or drop --scheduler")
    if kind != "local":
        dask.distributed_module()
    if connect and kind == "dask" and scheduler:
        dask.check_reachable(scheduler)


@contextmanager
def open_executor(kind: str, workers: int, scheduler: str | None, console: Console) -> Iterator[Executor]:
    """The executor ``kind`` for the duration of the block: joined or started on entry, let go on exit.

    ``workers`` sizes the local pool and dask-local's cluster; a running cluster (``dask``) has the
    workers it has. A cluster started here (dask-local) is closed on exit.
    """
    check_executor(kind, scheduler)
    if kind == "local":
        yield LocalExecutor(workers)
        return
    # checked: a scheduler is given exactly when kind is "dask"
    with dask.connect(scheduler, console) if scheduler else dask.local_cluster(workers, console) as executor:
        yield executor
