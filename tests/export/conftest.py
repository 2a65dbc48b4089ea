"""Published datasets to export, built once per session through the real writer and publish, and
helpers to compare export trees."""

from __future__ import annotations

from pathlib import Path

import pytest

from lfhcp_data.dataset.info import SplitDefaults
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec
from tests.dataset.conftest import build_run

#: 160 sequences of 40 windows in 2 recordings; blocks of 2 windows, so train, val, test and the gap all hold some.
SPLIT_SPEC = SyntheticSpec(windows=40, samples_per_window=4, recordings=2, stride=60)
SPLITS = SplitDefaults(block_steps=120)


def publish(root: Path, spec: SyntheticSpec, splits: SplitDefaults = SPLITS) -> str:
    """Publish a synthetic run of ``spec`` under ``root``; the version folder's URL."""
    return publish_run(
        build_run(root / "run", spec, report=False),
        str(root / "dest"),
        "1.0.0",
        command="test",
        splits=splits,
    ).url


@pytest.fixture(scope="session")
def split_dataset(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A published dataset (read-only for tests) whose four export splits are all non-empty."""
    return publish(tmp_path_factory.mktemp("split-dataset"), SPLIT_SPEC)


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder``: relative POSIX path -> bytes."""
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }
