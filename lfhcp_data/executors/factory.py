"""Choosing an executor: the ``--executor`` names, their checks, opening one, and one per run (:class:`ExecutorPool`)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from types import TracebackType
from typing import Literal, get_args

from rich.console import Console

from lfhcp_data.executors import dask
from lfhcp_data.executors.base import Executor, ExecutorError
from lfhcp_data.executors.local import LocalExecutor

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
        raise ExecutorError(
            "--executor dask needs the cluster's scheduler. Fix: add --scheduler tcp://HOST:PORT "
            "(or a scheduler file), or start a cluster on this machine with --executor dask-local"
        )
    if kind != "dask" and scheduler:
        raise ExecutorError(
            f"--scheduler is only used by --executor dask, not {kind}. Fix: add --executor dask, or drop --scheduler"
        )
    if kind != "local":
        dask.distributed_module()
    if connect and kind == "dask" and scheduler:
        dask.check_reachable(scheduler)


@contextmanager
def open_executor(kind: str, workers: int, scheduler: str | None, console: Console) -> Iterator[Executor]:
    """The executor ``kind`` for the duration of the block: joined or started on entry, let go on exit.

    ``workers`` sizes the local pool and dask-local's cluster; a running cluster (``dask``) has the
    workers it has. A process pool or a cluster started here (dask-local) is closed on exit.
    """
    check_executor(kind, scheduler)
    if kind == "local":
        with LocalExecutor(workers) as local:
            yield local
        return
    # checked: a scheduler is given exactly when kind is "dask"
    with dask.connect(scheduler, console) if scheduler else dask.local_cluster(workers, console) as executor:
        yield executor


class ExecutorPool:
    """One executor for a whole run: opened on the first :meth:`lease`, closed when the pool's ``with`` ends.

    Starting a Dask LocalCluster (or joining a scheduler) takes seconds; with the pool a run pays that
    once however many parallel stages it runs, and not at all when none runs. A lease taken outside
    the pool's ``with`` is its own scope: its executor is closed when the lease ends.
    """

    def __init__(self, kind: str, workers: int, scheduler: str | None, console: Console):
        self.kind, self.workers, self.scheduler, self.console = kind, workers, scheduler, console
        self._stack = ExitStack()  # holds the open executor's context, if any
        self._executor: Executor | None = None
        self._depth = 0  # nested ``with`` scopes: the outermost one closes

    def __enter__(self) -> ExecutorPool:
        self._depth += 1
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._depth -= 1
        if self._depth == 0:
            stack, self._stack, self._executor = self._stack, ExitStack(), None
            stack.__exit__(
                exc_type, exc, tb
            )  # closes the executor, if one was opened; never swallows ``exc``

    @contextmanager
    def lease(self) -> Iterator[Executor]:
        """The pool's executor for the block, opened now if it is not yet; a failed open is retried on the next lease."""
        with ExitStack() as scope:
            if not self._depth:
                scope.enter_context(self)  # outside a run's scope: this lease is the scope
            if self._executor is None:
                self._executor = self._stack.enter_context(
                    open_executor(self.kind, self.workers, self.scheduler, self.console)
                )
            yield self._executor
