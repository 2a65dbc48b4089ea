"""Small published datasets for the planner tests: the synthetic arcs of ``lfhcp_data.testing.synthetic_dataset``
and a *learnable* dataset whose commands follow what the scans show."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.dataset.format import (
    BEAMS,
    DATASET_ZARR,
    EMPTY,
    MAX_RANGE_MM,
    SAMPLES_FILE,
    SAMPLES_SCHEMA,
    STEPS,
)
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.dataset.writer import create_dataset, write_file_manifest, write_samples, write_shard
from lfhcp_data.planner import TrainingSummary, train_planner
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir
from tests.factories import NO_CODE

K_SLOTS = 2
LEFT, RIGHT = slice(420, 520), slice(200, 300)  # beams of an obstacle at about +25 deg and -25 deg
BLOCK_STEPS = 2490  # the split's default block: one window per block


def learnable_arrays(n: int, seed: int) -> dict[str, np.ndarray]:
    """Sequences with one obstacle ahead-left or ahead-right whose distance d_j (m) swings
    sinusoidally (period 8-16 scans), and commands that follow it: v = 0.3 d (m/s), omega turning
    away from the obstacle, harder when it is close. Neither the last action nor a constant
    predicts them; the scans (and their history) do."""
    rng = np.random.default_rng(seed)
    t = np.arange(STEPS)
    period, phase = rng.uniform(8, 16, (n, 1)), rng.uniform(0, 2 * np.pi, (n, 1))
    amplitude, side = rng.uniform(0.5, 1.2, (n, 1)), rng.choice([-1.0, 1.0], (n, 1))
    distance = 2.2 + amplitude * np.sin(2 * np.pi * t / period + phase)  # (n, 47) m
    scans = np.full((n, STEPS, BEAMS), MAX_RANGE_MM, np.uint16)
    mm = np.round(distance * 1000).astype(np.uint16)
    for i in range(n):
        scans[i, :, LEFT if side[i, 0] > 0 else RIGHT] = mm[i, :, None]
    cmd = np.stack([0.3 * distance, -side * 0.4 * (3.4 - distance)], -1).astype(np.float32)
    goal = np.broadcast_to(np.array([1.0, 0.0], np.float32), (n, STEPS, 2)).copy()
    return {
        "scans": scans,
        "pose": np.zeros((n, STEPS, 3), np.float32),
        "cmd": cmd,
        "goal": goal,
        "obstacles": np.full((n, K_SLOTS, STEPS, 2), np.nan, np.float32),
        "obstacle_velocity": np.full((n, K_SLOTS, STEPS, 2), np.nan, np.float32),
        "obstacle_kind": np.full((n, K_SLOTS), EMPTY, np.int8),
        "obstacle_radius": np.full((n, K_SLOTS), np.nan, np.float32),
    }


def samples_table(
    windows: int, per_window: int, kinds: Callable[[int], str] = lambda w: "critical"
) -> pa.Table:
    """samples.parquet for ``windows`` windows of ``per_window`` sequences, one split block apart."""
    s = np.arange(windows * per_window)
    w = s // per_window
    return pa.Table.from_pydict(
        {
            "sequence_id": s,
            "window_id": w,
            "sample_id": s % per_window,
            "kind": [kinds(int(x)) for x in w],
            "n_critical": np.zeros_like(s),
            "n_random": np.zeros_like(s),
            "seed": s.astype(np.uint64),
            "recording": np.zeros_like(s),
            "base_step": w * BLOCK_STEPS,
        },
        schema=SAMPLES_SCHEMA,
    )


def _commit(
    store: RunDir,
    stage: str,
    inputs: dict[str, str],
    write: Callable[[Path], object] | None = None,
    extra: dict | None = None,
) -> str:
    fp = hashlib.sha256(json.dumps([stage, inputs]).encode()).hexdigest()
    out = store.begin(stage, fp)
    if write is not None:
        write(out)
    store.commit(
        StageManifest(
            stage=stage,
            code=NO_CODE,
            fingerprint=fp,
            config={},
            inputs=inputs,
            outputs=store.list_outputs(stage),
            extra=extra or {},
            wall_time_s=0.0,
            package_version="test",
            created_at=datetime.now(UTC),
        )
    )
    return fp


def publish_arrays(
    root: Path, arrays: dict[str, np.ndarray], samples: pa.Table, rows_per_chunk: int = 8
) -> str:
    """Publish ``arrays`` (every format array, axis 0 = sequence) and ``samples`` as version 1.0.0; its URL."""
    n = len(samples)

    def render(out: Path) -> None:
        layout = create_dataset(out / DATASET_ZARR, n, K_SLOTS, rows_per_chunk, rows_per_chunk * 4)
        for shard in range(layout.n_shards):
            a, b = layout.shard_rows(shard)
            write_shard(out / DATASET_ZARR, shard, {k: v[a:b] for k, v in arrays.items()})
        write_samples(out / SAMPLES_FILE, samples)
        write_file_manifest(out)

    store = RunDir(root / "run")
    source = {"source": "test", "sha256": "test", "rows": 1, "duration_s": 1.0}
    ingest = _commit(store, "ingest", {"source0": "test"}, extra={"sources": [source]})
    window = _commit(store, "window", {"ingest": ingest})
    _commit(store, "render", {"window": window}, render)
    return publish_run(store.root, str(root / "published"), "1.0.0", command="test").url


@pytest.fixture(scope="session")
def learnable(tmp_path_factory: pytest.TempPathFactory) -> str:
    """60 windows x 2 sequences of the learnable dataset (about 48 / 6 / 6 windows in train / val / test)."""
    return publish_arrays(
        tmp_path_factory.mktemp("learnable"), learnable_arrays(120, seed=0), samples_table(60, 2)
    )


@pytest.fixture(autouse=True)
def one_thread():
    """One torch thread: small tensors run faster, and a shared machine cannot slow them down many times."""
    import torch  # here, not above: lfhcp_data is imported first (it sets OMP_WAIT_POLICY before torch loads)

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


#: A planner small enough to learn the learnable dataset in seconds (the paper's sizes are tested apart).
SMALL_MODEL = dict(embed_dim=32, feedforward=64, cnn_channels=(8, 16))


def small_config(**overrides: object) -> PlannerConfig:
    """A fast configuration: the small model, batch 64, a step schedule of ``steps``, no loader workers."""
    values: dict[str, object] = dict(
        SMALL_MODEL,
        batch_size=64,
        learning_rate=3e-3,
        steps=100,
        log_every=10,
        validate_every=50,
        checkpoint_every=50,
        val_batches=2,
        loader_workers=0,
    )
    return PlannerConfig(**{**values, **overrides})


@pytest.fixture(scope="session")
def trained(learnable: str, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, TrainingSummary]:
    """A small planner trained 100 steps on the learnable dataset: its folder and summary."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("planner") / "model"
    summary = train_planner([learnable], out, small_config())
    torch.set_num_threads(before)
    return out, summary
