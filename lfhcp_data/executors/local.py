"""The default executor: a process pool on this machine, or inline in this process for one worker."""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from itertools import chain, islice
from typing import Any, TypeVar

from lfhcp_data.executors.base import ExecutorError
from lfhcp_data.lifetime import die_with_parent

T = TypeVar("T")
R = TypeVar("R")


class LocalExecutor:
    """Tasks in a spawn-started pool of ``workers`` processes, with at most ``2 * workers`` in flight.

    Spawn, not fork: the driver may hold torch's thread pool, which a forked child would inherit
    broken. The pool starts with the first ``run`` that needs it and serves every later one (the
    stages of a run, render's two phases) until :meth:`close`: a child that imports the package
    takes seconds to start. The in-flight bound keeps memory at a few tasks' worth however many
    tasks there are. With one worker, or fewer than two tasks, everything runs inline. Workers die
    with the driver (:func:`.lifetime.die_with_parent`), so a killed run leaves no orphan writing.
    """

    def __init__(self, workers: int = 1):
        if workers < 1:
            raise ExecutorError(f"workers is {workers}. Fix: pass --workers 1 or more")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def run(self, fn: Callable[[T], R], tasks: Iterable[T], on_result: Callable[[T, R], Any]) -> None:
        """Call ``fn(task)`` for every task and ``on_result(task, result)`` here as each finishes."""
        tasks = iter(tasks)
        head = list(islice(tasks, 2))
        if self.workers <= 1 or len(head) < 2:
            for task in chain(head, tasks):
                on_result(task, fn(task))
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=mp.get_context("spawn"),
                initializer=die_with_parent,
                initargs=(os.getpid(),),
            )
        pending: dict[Future, T] = {}
        try:
            for task in chain(head, tasks):
                pending[self._pool.submit(fn, task)] = task
                while len(pending) >= 2 * self.workers:
                    _drain(pending, on_result)
            while pending:
                _drain(pending, on_result)
        except BaseException:
            for future in pending:
                future.cancel()
            self.close()  # a failed or interrupted run leaves no busy workers behind
            raise

    def close(self) -> None:
        """Stop the worker processes (waiting for none of the cancelled tasks)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _drain(pending: dict[Future, Any], on_result: Callable[[Any, Any], Any]) -> None:
    """Wait for at least one pending task and hand over every finished one."""
    done, _ = wait(pending, return_when=FIRST_COMPLETED)
    for future in done:
        task = pending.pop(future)
        on_result(task, future.result())
