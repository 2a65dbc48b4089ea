"""What an executor is: something that runs independent tasks and hands every result back to the driver.

The stages split their heavy work into tasks (a chunk of windows for ``sample``, a shard for
``render`` and ``coverage``) and give each finished task's result to a callback in the driver,
which feeds the progress bar and writes whatever the driver owns (part files, merged grids, the
manifests, last). Where the tasks run is the executor's business and never changes the bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, Protocol, TypeVar

from lfhcp_data.errors import LfhcpError

T = TypeVar("T")
R = TypeVar("R")


class ExecutorError(LfhcpError):
    """The executor could not start, reach its cluster, or get a task done (a setup problem, not bad data)."""


class Executor(Protocol):
    """Runs ``fn`` over tasks and calls ``on_result(task, result)`` in the driver as each one finishes.

    The contract the stages rely on: tasks are picklable and deterministic (a result depends on its
    task only), so neither the worker that ran a task, nor the order, nor how many times it ran
    (a retry after a worker died) changes the output; anything a task writes must therefore be
    atomic and idempotent. Results arrive in completion order. ``run`` returns once every task is
    done and its ``on_result`` has returned; the first failure cancels what has not started and is
    raised.
    """

    def run(self, fn: Callable[[T], R], tasks: Iterable[T], on_result: Callable[[T, R], Any]) -> None:
        """Run every task (see the class notes)."""
        ...
