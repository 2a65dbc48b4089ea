"""Fixtures of the fault-injection suite: datasets and runs built once per session, copied per test.

- ``dataset``: a published version 1.0.0 (48 sequences of the synthetic writer, chunks of 8,
  shards of 16: 3 shards of 2 chunks per array) that a test may damage; ``dataset_run``: the run
  it was published from (its ``render/`` folder is a format-v1 folder too).
- ``tiny_run(last)``: a run of the real quick pipeline (``support.TINY``: seconds per stage) whose
  stages up to ``last`` are complete, built through the CLI.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.dataset.conftest import build_run
from tests.faults.support import STAGES, TINY, invoke
from tests.runs import one_worker


@pytest.fixture(scope="session")
def _dataset_templates(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    from lfhcp_data.dataset.publish import publish_run

    run = build_run(tmp_path_factory.mktemp("faults-template") / "run")
    version = Path(
        publish_run(run, str(tmp_path_factory.mktemp("faults-dest") / "dest"), "1.0.0", command="test").url
    )
    return run, version


@pytest.fixture
def dataset(_dataset_templates: tuple[Path, Path], tmp_path: Path) -> Path:
    """A fresh copy of the published version folder ``.../dest/1.0.0`` (48 sequences, 3 shards)."""
    return Path(shutil.copytree(_dataset_templates[1], tmp_path / "dest" / "1.0.0"))


@pytest.fixture
def dataset_run(_dataset_templates: tuple[Path, Path], tmp_path: Path) -> Path:
    """A fresh copy of the run the dataset was published from (ingest, window, render, coverage, report complete)."""
    return Path(shutil.copytree(_dataset_templates[0], tmp_path / "run"))


@pytest.fixture(scope="session")
def _tiny_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return {}


@pytest.fixture
def tiny_run(_tiny_runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """``tiny_run(last)`` -> a fresh run folder whose stages up to ``last`` are complete (built once per session)."""

    def make(last: str) -> Path:
        if last not in _tiny_runs:
            run = tmp_path_factory.mktemp(f"tiny-{last}") / "run"
            for stage in STAGES[: STAGES.index(last) + 1]:
                outcome = invoke(stage, "--run", str(run), *TINY, *one_worker(stage))
                assert outcome.code == 0 and outcome.exception is None, (
                    f"building the tiny run failed at {stage}:\n{outcome.output[-3000:]}"
                )
            _tiny_runs[last] = run
        return Path(shutil.copytree(_tiny_runs[last], tmp_path_factory.mktemp(f"run-{last}") / "run"))

    return make
