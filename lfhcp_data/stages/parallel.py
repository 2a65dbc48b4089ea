"""``run_tasks``: the local process pool under its original name, for code that needs no executor choice.

The stages themselves run their tasks on ``ctx.options.open_executor()`` (:mod:`lfhcp_data.executors`),
which may be this same pool or a Dask cluster; unit tests of task functions call this.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from ..executors import LocalExecutor

T = TypeVar("T")
R = TypeVar("R")


def run_tasks(
    fn: Callable[[T], R], tasks: Iterable[T], workers: int, on_result: Callable[[T, R], Any]
) -> None:
    """Call ``fn(task)`` for every task and ``on_result(task, result)`` in the parent as each finishes.

    Runs on :class:`~lfhcp_data.executors.LocalExecutor` (spawned processes, bounded in flight;
    inline for one worker); the first exception cancels what has not started and is re-raised.
    """
    LocalExecutor(workers).run(fn, tasks, on_result)
