"""A render task that kills its own Dask worker on purpose, importable by the workers by module name."""

from __future__ import annotations

import os

from lfhcp_data.layout import TMP_PREFIX
from lfhcp_data.stages.render import ShardTask, render_shard


def render_dying_once(marker: str, shard: int, task: ShardTask) -> int:
    """``render_shard``, except that the first attempt at ``shard`` kills its worker process mid-write.

    The attempt encodes the shard, renames the first of its files into the dataset and then exits
    the process (no cleanup, as under ``kill -9``), leaving a shard with
    some arrays missing. ``marker`` (created exclusively) makes it the first attempt only, on
    whichever worker it lands.
    """
    if task.index == shard and _first(marker):
        rename = os.replace

        def rename_then_die(src: str, dst: str) -> None:
            rename(src, dst)
            if TMP_PREFIX not in str(dst):  # a file went into the real store; the others never will
                os._exit(1)

        os.replace = rename_then_die  # this process is about to end: nothing else sees the change
    return render_shard(task)


def _first(marker: str) -> bool:
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True
