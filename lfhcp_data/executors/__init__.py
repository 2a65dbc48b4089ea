"""Where the stages' parallel tasks run: a local process pool (the default) or a Dask cluster.

Modules: ``base`` (the :class:`Executor` protocol every stage codes against, and
:class:`ExecutorError`), ``local`` (the process pool), ``dask`` (joining a running cluster or
starting a LocalCluster on 127.0.0.1; Dask is imported only there), ``factory`` (the
``--executor`` names, :func:`open_executor`, and :class:`ExecutorPool`: one executor shared by a
run's stages). Executors never change what is computed: tasks are deterministic, so the bytes are
the same on one core, a pool or a cluster.
"""

from __future__ import annotations

from lfhcp_data.executors.base import Executor, ExecutorError
from lfhcp_data.executors.factory import EXECUTORS, ExecutorKind, ExecutorPool, check_executor, open_executor
from lfhcp_data.executors.local import LocalExecutor

__all__ = [
    "EXECUTORS",
    "Executor",
    "ExecutorError",
    "ExecutorKind",
    "ExecutorPool",
    "LocalExecutor",
    "check_executor",
    "open_executor",
]
