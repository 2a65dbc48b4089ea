"""Run independent tasks in worker processes (or inline for one worker), results back in the parent.

Tasks must be picklable and deterministic: a result depends on its task only, never on which
worker ran it or when, so the output bytes do not depend on ``workers``.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def run_tasks(
    fn: Callable[[T], R], tasks: Iterable[T], workers: int, on_result: Callable[[T, R], Any]
) -> None:
    """Call ``fn(task)`` for every task and ``on_result(task, result)`` in the parent as each finishes.

    With ``workers > 1`` the tasks run in a spawn-started process pool (no fork of a process that
    may hold torch's thread pool) with at most ``2 * workers`` tasks in flight, so memory stays
    bounded. The first exception cancels what has not started and is re-raised.
    """
    tasks = iter(tasks)
    if workers <= 1:
        for task in tasks:
            on_result(task, fn(task))
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        pending: dict[Future, T] = {}
        try:
            for task in tasks:
                pending[pool.submit(fn, task)] = task
                while len(pending) >= 2 * workers:
                    _drain(pending, on_result, FIRST_COMPLETED)
            while pending:
                _drain(pending, on_result, FIRST_COMPLETED)
        except BaseException:
            for future in pending:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)
            raise


def _drain(pending: dict, on_result: Callable, return_when: str) -> None:
    done, _ = wait(pending, return_when=return_when)
    for future in done:
        task = pending.pop(future)
        on_result(task, future.result())
