"""A synthetic format-v1 dataset: for tests, benchmarks, and trying the loader without a pipeline run.

Each window is a robot driving an arc (constant v, omega) for 47 scans at 10 Hz; each sample adds
1-7 "critical" and 0-20 random circles moving at constant velocity (open-space windows get none),
and the scans come from the pipeline's own ray caster (``kernels.raycast``). It is not the LfH-CP method (no hallucination, no
clearance rules): only data with the format's shapes, dtypes and statistics roughly like it.
Every sequence depends only on (seed, window, sample), so any shard can be made on its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from lfhcp_data.dataset.format import (
    BEAMS,
    CRITICAL,
    DEFAULT_K_SLOTS,
    EMPTY,
    MAX_RANGE_MM,
    RANDOM,
    SAMPLES_SCHEMA,
    STEPS,
    Layout,
)
from lfhcp_data.dataset.writer import (
    create_dataset,
    missing_shards,
    write_file_manifest,
    write_samples,
    write_shard,
)
from lfhcp_data.kernels.frames import to_robot_frame
from lfhcp_data.kernels.raycast import render_scans_mm
from lfhcp_data.layout import DATASET_ZARR, SAMPLES_FILE

SCAN_DT = 0.1  # s between scans
PLAN_END_S = 4.64  # plan step 232 at 50 Hz: where the goal points


@dataclass(frozen=True)
class SyntheticSpec:
    """Size and seed of a synthetic dataset; sequence s is sample s % samples_per_window of window s // samples_per_window."""

    windows: int = 8
    samples_per_window: int = 4
    recordings: int = 2
    stride: int = 60  # odometry steps between consecutive windows' base steps
    k_slots: int = DEFAULT_K_SLOTS
    open_space_every: int = 5  # every n-th window is an open-space window
    seed: int = 0

    @property
    def n_sequences(self) -> int:
        """Windows x samples per window."""
        return self.windows * self.samples_per_window

    def window_origin(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(recording, base_step) of windows ``w``: recordings hold consecutive runs of windows."""
        per = -(-self.windows // self.recordings)
        return w // per, (w % per) * self.stride

    def is_open_space(self, w: int) -> bool:
        """Whether window ``w`` is an open-space window (no obstacles)."""
        return w % self.open_space_every == self.open_space_every - 1


def _counts(spec: SyntheticSpec, w: int, j: int) -> tuple[np.random.Generator, int, int]:
    rng = np.random.default_rng([spec.seed, w, j])
    if spec.is_open_space(w):
        return rng, 0, 0
    n_crit = min(int(rng.integers(1, 8)), spec.k_slots)
    return rng, n_crit, min(int(rng.integers(0, 21)), spec.k_slots - n_crit)


def synthetic_samples(spec: SyntheticSpec) -> pa.Table:
    """``samples.parquet``'s table (SAMPLES_SCHEMA) for every sequence of ``spec``."""
    s = np.arange(spec.n_sequences)
    w, j = s // spec.samples_per_window, s % spec.samples_per_window
    rec, base = spec.window_origin(w)
    counts = [_counts(spec, int(a), int(b))[1:] for a, b in zip(w, j)]
    return pa.Table.from_pydict(
        {
            "sequence_id": s,
            "window_id": w,
            "sample_id": j,
            "kind": ["open_space" if spec.is_open_space(int(a)) else "critical" for a in w],
            "n_critical": [c[0] for c in counts],
            "n_random": [c[1] for c in counts],
            "seed": [
                int(np.random.SeedSequence([spec.seed, int(a), int(b)]).generate_state(1, np.uint64)[0])
                for a, b in zip(w, j)
            ],
            "recording": rec,
            "base_step": base,
        },
        schema=SAMPLES_SCHEMA,
    )


def synthetic_arrays(spec: SyntheticSpec, start: int, stop: int) -> dict[str, np.ndarray]:
    """Every array of the format for sequences ``[start, stop)`` (axis 0 of length stop - start)."""
    m, k = stop - start, spec.k_slots
    out: dict[str, np.ndarray] = {
        "scans": np.full((m, STEPS, BEAMS), MAX_RANGE_MM, np.uint16),
        "pose": np.empty((m, STEPS, 3), np.float32),
        "cmd": np.empty((m, STEPS, 2), np.float32),
        "goal": np.empty((m, STEPS, 2), np.float32),
        "obstacles": np.full((m, k, STEPS, 2), np.nan, np.float32),
        "obstacle_velocity": np.full((m, k, STEPS, 2), np.nan, np.float32),
        "obstacle_kind": np.full((m, k), EMPTY, np.int8),
        "obstacle_radius": np.full((m, k), np.nan, np.float32),
    }
    t = np.arange(STEPS) * SCAN_DT
    for i, s in enumerate(range(start, stop)):
        w, j = divmod(s, spec.samples_per_window)
        robot = np.random.default_rng([spec.seed, w])
        v, omega = robot.uniform(0.6, 1.2), robot.uniform(-0.3, 0.3)
        pose = _arc(v, omega, t)
        end = _arc(v, omega, np.array([PLAN_END_S]))[0]
        to_end = _to_robot(end[None, None, :2] - pose[None, :, :2], pose[:, 2])[0]
        out["pose"][i] = pose
        out["cmd"][i] = np.stack([np.full(STEPS, v), np.full(STEPS, omega)], 1) + robot.normal(
            0, 0.01, (STEPS, 2)
        )
        out["goal"][i] = to_end / np.linalg.norm(to_end, axis=1, keepdims=True)

        rng, n_crit, n_rand = _counts(spec, w, j)
        n = n_crit + n_rand
        if n == 0:
            continue
        at = pose[rng.integers(0, STEPS, n), :2]
        start_pos = at + rng.uniform(-3, 3, (n, 2))
        heading, speed = rng.uniform(-np.pi, np.pi, n), rng.uniform(1, 2, n)
        vel = np.stack([np.cos(heading), np.sin(heading)], 1) * speed[:, None]
        track = start_pos[:, None] + vel[:, None] * (t[None, :, None] - t[STEPS // 2])  # (n, 47, 2)
        radius = np.where(np.arange(n) < n_crit, 0.5, rng.uniform(0.2, 0.5, n))
        out["obstacles"][i, :n] = track
        out["obstacle_velocity"][i, :n] = np.broadcast_to(vel[:, None], (n, STEPS, 2))
        out["obstacle_kind"][i, :n] = np.where(np.arange(n) < n_crit, CRITICAL, RANDOM)
        out["obstacle_radius"][i, :n] = radius
        out["scans"][i] = render_scans_mm(
            pose, track.transpose(1, 0, 2), radius, n_beams=BEAMS, max_range=MAX_RANGE_MM / 1000
        )
    return out


def _arc(v: float, omega: float, t: np.ndarray) -> np.ndarray:
    """(len(t), 3) x, y, yaw of a unicycle starting at the origin facing +x."""
    yaw = omega * t
    if abs(omega) < 1e-9:
        return np.stack([v * t, np.zeros_like(t), yaw], 1)
    return np.stack([v / omega * np.sin(yaw), v / omega * (1 - np.cos(yaw)), yaw], 1)


def _to_robot(vectors: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(..., T, 2) window-frame vectors rotated into the robot frame of each step (yaw (T,))."""
    return np.stack(to_robot_frame(vectors[..., 0], vectors[..., 1], yaw), -1)


def write_synthetic(
    folder: Path | str, spec: SyntheticSpec, rows_per_chunk: int = 32, rows_per_shard: int = 2048
) -> Layout:
    """Write a render-stage folder (dataset.zarr, samples.parquet, manifest.parquet) for ``spec``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    zarr_path = folder / DATASET_ZARR
    layout = create_dataset(zarr_path, spec.n_sequences, spec.k_slots, rows_per_chunk, rows_per_shard)
    for i in missing_shards(zarr_path):
        write_shard(zarr_path, i, synthetic_arrays(spec, *layout.shard_rows(i)))
    write_samples(folder / SAMPLES_FILE, synthetic_samples(spec))
    write_file_manifest(folder)
    return layout
