"""Workers die with their parent: a worker process whose driver is gone stops at once.

A driver killed with ``kill -9`` (or SIGTERM) cannot tell its workers to stop, and an orphaned
worker would go on writing shards or part files into a run that someone else may already be
rebuilding. :func:`die_with_parent` runs first in every worker process (the local pool's
initializer, a Dask LocalCluster worker's preload): on Linux it asks the kernel to SIGKILL the
worker when its parent dies (``prctl(PR_SET_PDEATHSIG)``); everywhere, a daemon thread checks the
parent once a second and ends the process when it has changed, and a worker whose parent is
already gone exits before doing anything.

It is a module of its own at the top of the package, importing nothing of it: a spawned worker
unpickles its initializer before anything else of ours, so the tie to the parent is made before the
worker imports the heavy modules its tasks need (numpy, zarr, torch), and a driver killed while its
workers start leaves none behind.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
POLL_S = 1.0  # how often the fallback thread checks the parent


def die_with_parent(parent: int) -> None:
    """Make this process end when ``parent`` (its parent's pid when it started) is no longer its parent."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch, args=(parent,), name="lfhcp-parent-watch", daemon=True).start()


def _watch(parent: int) -> None:
    stop = threading.Event()
    while not stop.wait(POLL_S):
        if os.getppid() != parent:
            os._exit(1)
