"""Dask executors: join a running cluster (``--executor dask --scheduler ADDRESS``) or start a
LocalCluster on 127.0.0.1 (``--executor dask-local``), and run the stages' tasks there as futures.

Dask is an optional extra (``pip install 'lfhcp-data[dask]'``): it is imported only here, and only
when a Dask executor is asked for; without it the error says which extra to install.

Faults. A worker that dies mid-task (killed, out of memory, node lost) has its task rescheduled by
the scheduler on another worker, until more than ``distributed.scheduler.allowed-failures`` (3)
workers died running it; an exception raised by a task is retried ``RETRIES`` times (a shared file system's hiccup).
Either way the task runs again from its start: the stages' task functions write atomically
(``write_shard``: each file whole, renamed into place on disk or one object write), so a dead attempt leaves
no half-written file under a name a reader trusts, and the retry writes the same bytes.

Every task checks, on its worker, that the worker's lfhcp-data is the driver's version: a worker
with other code could write other bytes, which the manifests would then record as the run's.
"""

from __future__ import annotations

import functools
import importlib.util
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from itertools import islice
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypeVar

from rich.console import Console

from lfhcp_data.executors.base import ExecutorError
from lfhcp_data.version import __version__

if TYPE_CHECKING:
    from distributed import Client, Future

T = TypeVar("T")
R = TypeVar("R")

CONNECT_TIMEOUT_S = 10.0  # an unreachable scheduler is an error after this long
RETRIES = 2  # re-runs of a task that raised (a worker's death is retried by the scheduler anyway)
IN_FLIGHT_PER_THREAD = 2  # tasks submitted per worker thread: enough to keep workers busy, bounded memory
THREADS_REFRESH_S = 1.0  # how often the bound re-reads the cluster's size (workers come and go)
LOCAL_DASHBOARD = "127.0.0.1:8787"  # dask-local's dashboard, never on a public interface
INSTALL = "pip install 'lfhcp-data[dask]'"
PRELOAD = "lfhcp_data.executors.dask_preload"  # run in every dask-local worker: it dies with the driver


def distributed_module() -> ModuleType:
    """``dask.distributed``, or an ExecutorError naming the extra that provides it."""
    try:
        import distributed
    except ImportError as exc:
        raise ExecutorError(
            f"the Dask executors need dask[distributed], which is not installed ({exc}). "
            f"Fix: {INSTALL}, or use --executor local"
        ) from None
    return distributed


class DaskExecutor:
    """Tasks as futures on a Dask cluster, at most ``IN_FLIGHT_PER_THREAD`` per worker thread at once.

    The bound keeps the driver's memory (every submitted task's arguments) and the scheduler's queue
    small whatever the number of tasks; it follows the cluster's size as workers come and go.
    """

    def __init__(self, client: Client, retries: int = RETRIES):
        self.client, self.retries = client, retries

    def run(self, fn: Callable[[T], R], tasks: Iterable[T], on_result: Callable[[T, R], Any]) -> None:
        """Submit the tasks, bounded, and hand each result to ``on_result`` as it completes."""
        distributed = distributed_module()
        call = functools.partial(run_on_worker, __version__, fn)
        name = getattr(fn, "__name__", "task")  # unique keys named after the task function, for the dashboard
        tasks = iter(tasks)
        pending: dict[Future, T] = {}
        finished = distributed.as_completed(loop=self.client.loop)  # this client is not the default one

        threads = {"count": 0, "asked": -THREADS_REFRESH_S}

        def top_up() -> None:
            if (
                time.monotonic() - threads["asked"] >= THREADS_REFRESH_S
            ):  # a scheduler round trip: not after every task
                threads.update(count=sum(self.client.nthreads().values()), asked=time.monotonic())
            room = max(IN_FLIGHT_PER_THREAD * int(threads["count"]), IN_FLIGHT_PER_THREAD) - len(pending)
            for task in islice(tasks, max(room, 0)):
                future = self.client.submit(
                    call, task, key=f"{name}-{uuid.uuid4().hex}", retries=self.retries
                )
                pending[future] = task
                finished.add(future)

        try:
            top_up()
            for future in finished:
                task = pending.pop(future)
                on_result(task, self._result(future, distributed))
                top_up()
        except BaseException:
            self.client.cancel(list(pending))
            raise

    def _result(self, future: Future, distributed: ModuleType) -> Any:
        """The task's result; its own exception as raised; a cluster failure as an ExecutorError."""
        try:
            return future.result()
        except distributed.KilledWorker as exc:
            raise ExecutorError(
                f"Dask gave up on task {future.key}: {exc} Fix: read that worker's log (out of memory is the usual cause: "
                "give workers more memory or lower render.rows_per_shard), then re-run the same command; finished work is kept"
            ) from None
        except distributed.client.FutureCancelledError as exc:
            raise ExecutorError(
                f"Dask cancelled task {future.key} ({exc}). Fix: check that the scheduler at {scheduler_address(self.client)} is up, "
                "then re-run the same command; finished work is kept"
            ) from None


def run_on_worker(version: str, fn: Callable[[T], R], task: T) -> R:
    """Run one task on a Dask worker, refusing a worker whose lfhcp-data is not the driver's ``version``."""
    if __version__ != version:
        worker = distributed_module().get_worker().address
        raise ExecutorError(
            f"Dask worker {worker} runs lfhcp-data {__version__} but the driver runs {version}, so their bytes could differ. "
            f"Fix: install lfhcp-data {version} on every worker"
        )
    return fn(task)


def client_for(address: str) -> Client:
    """A client of the scheduler at ``address`` (tcp://HOST:PORT, or a ``--scheduler-file``), within CONNECT_TIMEOUT_S."""
    distributed = distributed_module()
    target = (
        {"scheduler_file": address}
        if "://" not in address and Path(address).is_file()
        else {"address": address}
    )
    try:
        return distributed.Client(**target, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ExecutorError(
            f"cannot reach the Dask scheduler at {address} within {CONNECT_TIMEOUT_S:.0f} s ({exc}). Fix: start one "
            f"(`dask scheduler` on one node, `dask worker {address if '://' in address else 'tcp://HOST:8786'}` on the others), "
            "check the address, port and firewall, or run on this machine with --executor dask-local"
        ) from None


def check_reachable(address: str) -> None:
    """Connect to the scheduler at ``address`` and let go: an ExecutorError now, not after the first stages."""
    client_for(address).close()


@contextmanager
def connect(address: str, console: Console) -> Iterator[DaskExecutor]:
    """An executor on the running cluster of the scheduler at ``address``, for the duration of the block."""
    with client_for(address) as client:
        served = "dashboard" in client.scheduler_info(n_workers=0).get("services", {})
        announce(client, console, f"dashboard {client.dashboard_link}" if served else "no dashboard")
        yield DaskExecutor(client)


@contextmanager
def local_cluster(workers: int, console: Console) -> Iterator[DaskExecutor]:
    """An executor on a fresh LocalCluster of ``workers`` single-threaded worker processes on 127.0.0.1.

    Processes, not threads: the kernels are numpy code that holds the GIL. The scheduler, the
    workers and the scheduler's HTTP server (the dashboard, with bokeh installed) listen on
    127.0.0.1 only. The workers die with this process (:mod:`.dask_preload`).
    """
    distributed = distributed_module()
    bokeh = importlib.util.find_spec("bokeh") is not None
    with (
        distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=LOCAL_DASHBOARD if bokeh else None,
            preload=[PRELOAD],
        ) as cluster,
        distributed.Client(cluster, set_as_default=False) as client,
    ):
        announce(
            client,
            console,
            f"dashboard {client.dashboard_link}" if bokeh else "no dashboard (pip install bokeh for one)",
        )
        yield DaskExecutor(client)


def scheduler_address(client: Client) -> str:
    """The address of the client's scheduler, or "unknown" once the client has lost it."""
    address = client.scheduler.address if client.scheduler is not None else None
    return address or "unknown"


def announce(client: Client, console: Console, dashboard: str) -> None:
    """One line: the cluster's workers and threads, its scheduler, and the dashboard (its link when one is up)."""
    threads = client.nthreads()
    console.print(
        f"dask: {len(threads)} workers, {sum(threads.values())} threads, scheduler {scheduler_address(client)}, {dashboard}",
        highlight=False,
        soft_wrap=True,
    )
