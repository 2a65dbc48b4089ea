"""Dask worker preload of ``--executor dask-local``: the LocalCluster's workers die with the driver.

Dask imports this module in every worker process it starts (``LocalCluster(preload=[...])``) and
calls :func:`dask_setup` before the worker takes tasks.
"""

from __future__ import annotations

import os
from typing import Any

from lfhcp_data.lifetime import die_with_parent


def dask_setup(worker: Any) -> None:
    """End this worker process when the process that started it (the driver) dies."""
    die_with_parent(os.getppid())
