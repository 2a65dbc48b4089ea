"""A published dataset for the viewer (read-only for tests) and a running viewer of it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from lfhcp_data.view import Viewer, serve
from tests.export.conftest import SPLIT_SPEC, publish


@pytest.fixture(scope="session")
def viewed_dataset(tmp_path_factory: pytest.TempPathFactory) -> str:
    """160 sequences in chunks of 8, with all four splits non-empty."""
    return publish(tmp_path_factory.mktemp("viewed"), SPLIT_SPEC)


@pytest.fixture
def viewer(viewed_dataset: str) -> Iterator[Viewer]:
    with serve(viewed_dataset) as running:
        yield running
