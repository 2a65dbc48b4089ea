"""Factories for small synthetic v1 datasets: a run with render (and coverage, report) stages, written
through the real writer and stage store, and a published version of it."""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import pytest

from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec, write_synthetic
from tests.factories import NO_CODE

SMALL = SyntheticSpec(windows=12, samples_per_window=4, recordings=2, stride=60)
CHUNK, SHARD = 8, 16  # 48 sequences: 3 shards of 2 chunks each
COVERAGE = {
    "subsets": [{"components": ["r", "theta", "s", "psi"], "dcs": 61.5}, {"components": ["r"], "dcs": 100.0}],
    "curve": [{"samples": 2, "dcs": 30.0}, {"samples": 4, "dcs": 61.5}],
    "points": {"count": 1234},
}


def _stage(
    store: RunDir,
    stage: str,
    config: dict,
    inputs: dict[str, str],
    write: Callable[[Path], object] | None = None,
    extra: dict | None = None,
) -> str:
    """Build one stage folder the way the runner does (begin, write, commit); returns its fingerprint."""
    fp = hashlib.sha256(json.dumps([stage, config, inputs], sort_keys=True).encode()).hexdigest()
    out = store.begin(stage, fp)
    if write is not None:
        write(out)
    store.commit(
        StageManifest(
            stage=stage,
            code=NO_CODE,
            fingerprint=fp,
            config=config,
            inputs=inputs,
            outputs=store.list_outputs(stage),
            extra=extra or {},
            wall_time_s=0.1,
            package_version="test",
            created_at=datetime.now(UTC),
        )
    )
    return fp


def build_run(
    root: Path,
    spec: SyntheticSpec = SMALL,
    *,
    coverage: bool = True,
    report: bool = True,
    licence: str | None = None,
) -> Path:
    """A run directory whose ingest, window, render (and coverage, report) stages are complete."""
    store = RunDir(root)
    source = {"source": "synthetic", "sha256": "synthetic", "rows": 3000, "duration_s": 60.0}
    ingest = _stage(store, "ingest", {"rate_hz": 50}, {"source0": "synthetic"}, extra={"sources": [source]})
    window = _stage(store, "window", {"stride": spec.stride}, {"ingest": ingest})
    render_config: dict = {"seed": spec.seed, "windows": spec.windows, "samples": spec.samples_per_window}
    if licence:
        render_config["licence"] = licence
    render = _stage(
        store,
        "render",
        render_config,
        {"window": window},
        lambda out: write_synthetic(out, spec, rows_per_chunk=CHUNK, rows_per_shard=SHARD),
    )
    if coverage:
        _stage(
            store,
            "coverage",
            {},
            {"render": render},
            lambda out: (out / "coverage.json").write_text(json.dumps(COVERAGE)),
        )
    if report:
        _stage(
            store,
            "report",
            {},
            {"render": render},
            lambda out: (out / "report.html").write_text("<html><body>report</body></html>\n"),
        )
    return root


@pytest.fixture(scope="session")
def _built_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple, Path]:
    return {}


@pytest.fixture
def make_run(tmp_path_factory: pytest.TempPathFactory, _built_runs: dict[tuple, Path]) -> Callable[..., Path]:
    """``make_run(spec=SMALL, coverage=True, report=True, licence=None)`` -> a fresh run directory
    (a copy of one built once per session for those arguments, so tests may damage it)."""

    def make(spec: SyntheticSpec = SMALL, **kw: object) -> Path:
        key = (spec, tuple(sorted(kw.items())))
        if key not in _built_runs:
            _built_runs[key] = build_run(tmp_path_factory.mktemp("template") / "run", spec, **kw)  # type: ignore[arg-type]
        return Path(shutil.copytree(_built_runs[key], tmp_path_factory.mktemp("run") / "run"))

    return make


@pytest.fixture
def published(make_run: Callable[..., Path], tmp_path: Path) -> str:
    """A version 1.0.0 of the SMALL run, published to a local folder; its URL (the version folder)."""
    return publish_run(make_run(), str(tmp_path / "dest"), "1.0.0", command="test").url
