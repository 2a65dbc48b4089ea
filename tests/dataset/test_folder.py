"""DatasetFolder across processes: a forked worker must not reuse its parent's filesystem object."""

from __future__ import annotations

import json
import os
from pathlib import Path

from upath import UPath

from lfhcp_data.dataset.folder import DatasetFolder


def test_a_forked_process_gets_its_own_filesystem_with_the_same_options(tmp_path: Path):
    """s3fs refuses an instance made before a fork ("not fork-safe"), as DataLoader workers are; the
    child's root must be a new filesystem, with the options the path carried (not fsspec's defaults)."""
    folder = DatasetFolder(
        UPath("s3://bucket/dataset", endpoint_url="http://127.0.0.1:9", anon=True)
    )  # never contacted
    parent_fs = folder.root.fs
    report = tmp_path / "child.json"
    pid = os.fork()
    if pid == 0:  # the child: write what it sees, then leave without running the parent's cleanup
        try:
            root = folder.root
            report.write_text(
                json.dumps(
                    {"options": dict(root.storage_options), "same_fs": root.fs is parent_fs, "url": str(root)}
                )
            )
        finally:
            os._exit(0)
    os.waitpid(pid, 0)
    seen = json.loads(report.read_text())
    assert seen == {
        "options": {"endpoint_url": "http://127.0.0.1:9", "anon": True},
        "same_fs": False,
        "url": "s3://bucket/dataset",
    }
    assert folder.root.fs is parent_fs  # the parent keeps its own


def test_a_local_folder_stays_the_same_path_in_another_process(tmp_path: Path):
    folder = DatasetFolder(tmp_path)
    folder._pid = -1  # as if unpickled or forked into another process
    assert folder.root == tmp_path
