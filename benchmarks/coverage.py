"""DCS for all 15 component subsets over 10 million obstacle-steps, streamed in chunks (target < 5 s).

Random components straddling the paper's bounds (r uniform in 0 ... 3 m and s in 0.9 ... 2.1 m/s,
so about 51 % of points in bounds, as in a real recording where far obstacles fall outside
r <= 2 m; the script prints the count it kept) with sample ids 0 ... S2 - 1 are fed to a
`CoverageAccumulator` in chunks, as the coverage stage streams shards. Timed: bins + update over
all chunks, the 15-subset table, and the samples-vs-coverage curve; then, as the peer (skip it with
``--skip-peer``), the authors' method (`np.histogramdd` per chunk, summed, then projected), whose
table must agree, and the ratio of its time to ours for the same work (bins, update and table);
optionally the step before (`obstacle_components` from poses, positions and velocities). Times are
medians of ``--repeats`` runs.

With ``--stage``, the same number of critical obstacle-steps is also written as a dataset of
format v1 (27 slots a sequence, 21 critical and 6 random, 47 steps; scans left at max range) and
streamed by the coverage stage's pass (``dataset_coverage``: read the obstacle arrays shard by shard,
components, every grid, merge, summary), with one and with two worker processes.

    .venv/bin/python benchmarks/coverage.py [--points 10000000] [--chunk 1000000] [--repeats 1] [--skip-peer] [--stage [--dataset DIR]]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.dataset.format import BEAMS, CRITICAL, MAX_RANGE_MM, RANDOM, SAMPLES_SCHEMA, STEPS
from lfhcp_data.dataset.writer import create_dataset, write_samples, write_shard
from lfhcp_data.kernels.coverage import COMPONENTS, PAPER_BINS, CoverageAccumulator, obstacle_components
from lfhcp_data.stages.coverage.stream import dataset_coverage

CURVE = (1, 2, 5, 10, 20, 50)
SLOTS, CRITICAL_SLOTS = 27, 21  # obstacle slots a sequence in the --stage dataset, the first 21 critical


def random_chunk(rng: np.random.Generator, n: int, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Components (n, 4) r, theta, s, psi and sample ids (n,) int32."""
    points = np.column_stack(
        [
            rng.uniform(0.0, 3.0, n),
            rng.uniform(-180.0, 180.0, n),
            rng.uniform(0.9, 2.1, n),
            rng.uniform(-180.0, 180.0, n),
        ]
    )
    return points, rng.integers(0, samples, n, dtype=np.int32)


def random_geometry(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Robot poses (n, 3), obstacle centres (n, 2) and velocities (n, 2), radii (n,)."""
    pose = np.column_stack([rng.normal(0, 1, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    heading, speed = rng.uniform(-np.pi, np.pi, n), rng.uniform(1, 2, n)
    return (
        pose,
        pose[:, :2] + rng.normal(0, 2, (n, 2)),
        np.column_stack([speed * np.cos(heading), speed * np.sin(heading)]),
        np.full(n, 0.5),
    )


def write_dataset(folder: Path, critical_steps: int, samples: int, seed: int) -> int:
    """A v1 dataset with at least ``critical_steps`` critical obstacle-steps; returns its sequences.

    Robot poses random per step; obstacles within 3.5 m of the robot at 1 ... 2 m/s, any heading.
    """
    n = -(-critical_steps // (CRITICAL_SLOTS * STEPS))
    layout = create_dataset(folder / "dataset.zarr", n, SLOTS)
    kind = np.where(np.arange(SLOTS) < CRITICAL_SLOTS, CRITICAL, RANDOM).astype(np.int8)
    for i in range(layout.n_shards):
        a, b = layout.shard_rows(i)
        rng = np.random.default_rng([seed, i])
        m = b - a
        pose = np.concatenate(
            [rng.uniform(-2, 2, (m, STEPS, 2)), rng.uniform(-np.pi, np.pi, (m, STEPS, 1))], axis=-1
        )
        bearing, dist = (
            rng.uniform(-np.pi, np.pi, (m, SLOTS, STEPS)),
            rng.uniform(0.5, 3.5, (m, SLOTS, STEPS)),
        )
        heading, speed = rng.uniform(-np.pi, np.pi, (m, SLOTS, 1)), rng.uniform(1, 2, (m, SLOTS, 1))
        write_shard(
            folder / "dataset.zarr",
            i,
            {
                "scans": np.full((m, STEPS, BEAMS), MAX_RANGE_MM, np.uint16),
                "pose": pose,
                "cmd": np.zeros((m, STEPS, 2)),
                "goal": np.zeros((m, STEPS, 2)),
                "obstacles": pose[:, None, :, :2]
                + dist[..., None] * np.stack([np.cos(bearing), np.sin(bearing)], -1),
                "obstacle_velocity": np.broadcast_to(
                    speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], -1), (m, SLOTS, STEPS, 2)
                ),
                "obstacle_kind": np.broadcast_to(kind, (m, SLOTS)),
                "obstacle_radius": np.full((m, SLOTS), 0.5),
            },
        )
    ids = np.arange(n)
    write_samples(
        folder / "samples.parquet",
        pa.table(
            {
                "sequence_id": ids,
                "window_id": ids // samples,
                "sample_id": ids % samples,
                "kind": ["critical"] * n,
                "n_critical": np.full(n, CRITICAL_SLOTS),
                "n_random": np.full(n, SLOTS - CRITICAL_SLOTS),
                "seed": np.zeros(n, np.uint64),
                "recording": np.zeros(n, np.int32),
                "base_step": ids,
            }
        ).cast(SAMPLES_SCHEMA),
    )
    return n


def stage_benchmark(points: int, samples: int, seed: int, folder: Path) -> None:
    """Time the coverage stage's streamed pass over a dataset of ``points`` critical obstacle-steps."""
    if not (folder / "samples.parquet").is_file():
        t0 = time.perf_counter()
        n = write_dataset(folder, points, samples, seed)
        print(f"wrote {n:,} sequences to {folder} in {time.perf_counter() - t0:.1f} s (not timed below)")
    for label, config, workers in (
        ("headline only", CoverageConfig(pairs=False, random_obstacles=False, authors_grid=False), 1),
        ("every grid   ", CoverageConfig(), 1),
        ("every grid   ", CoverageConfig(), 2),
    ):
        t0 = time.perf_counter()
        doc = dataset_coverage(str(folder), config, workers=workers)
        wall = time.perf_counter() - t0
        print(
            f"stage pass, {label}, {workers} worker(s): {wall:7.3f} s  ({doc.points['seen']:,} critical obstacle-steps, "
            f"{doc.points['seen'] / wall / 1e6:.1f} M/s; DCS {doc.dcs():.3f} %)"
        )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=10_000_000, help="obstacle-steps in all")
    parser.add_argument("--chunk", type=int, default=1_000_000, help="obstacle-steps per update")
    parser.add_argument("--samples", type=int, default=50, help="sample ids 0 ... samples - 1 (S2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--geometry", action="store_true", help="also time obstacle_components")
    parser.add_argument("--repeats", type=int, default=1, help="timed runs of each part; medians are printed")
    parser.add_argument(
        "--skip-peer", action="store_true", help="do not time np.histogramdd (the peer, run by default)"
    )
    parser.add_argument(
        "--stage", action="store_true", help="also time the coverage stage's pass over a written dataset"
    )
    parser.add_argument(
        "--dataset",
        type=Path,
        help="folder for the --stage dataset (kept and reused); default a temporary one",
    )
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    sizes = [min(args.chunk, args.points - start) for start in range(0, args.points, args.chunk)]
    chunks = [random_chunk(rng, n, args.samples) for n in sizes]  # generated up front, not timed

    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    runs = []
    for _ in range(args.repeats):
        acc = CoverageAccumulator()
        t0 = time.perf_counter()
        for points, ids in chunks:
            acc.update(points, ids)
        t1 = time.perf_counter()
        table = acc.dcs_table()
        t2 = time.perf_counter()
        curve = acc.curve(CURVE)
        runs.append((t1 - t0, t2 - t1, time.perf_counter() - t2))
    t_update, t_table, t_curve = (statistics.median(r[i] for r in runs) for i in range(3))

    points = acc.points()
    print(
        f"{args.points:,} obstacle-steps in {len(chunks)} chunks of {args.chunk:,}; "
        f"kept {points['kept']:,} ({points['kept'] / args.points * 100:.1f} %), out of bounds {points['out_of_bounds']:,}; "
        f"medians of {args.repeats} run(s)"
    )
    print(f"bins + update      {t_update:7.3f} s  ({t_update / args.points * 1e9:.1f} ns/point)")
    print(f"15-subset table    {t_table:7.3f} s")
    print(f"curve ({len(CURVE)} points)   {t_curve:7.3f} s")
    print(f"total              {t_update + t_table + t_curve:7.3f} s  (target < 5 s)")
    for subset, percent in table[:5]:
        print(f"  DCS {','.join(subset):<16} {percent:7.3f} %")
    print("  curve " + ", ".join(f"S={s}: {p:.2f} %" for s, p in curve))

    if not args.skip_peer:
        peer_times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            hist = sum(np.histogramdd(p, bins=[b.edges for b in PAPER_BINS])[0] for p, _ in chunks)
            occupied = hist > 0
            peer = []
            for subset, _ in table:
                others = tuple(i for i, c in enumerate(COMPONENTS) if c not in subset)
                peer.append(100.0 * (occupied.any(axis=others) if others else occupied).mean())
            peer_times.append(time.perf_counter() - t0)
        t_peer = statistics.median(peer_times)
        worst = max(abs(a - b) for a, (_, b) in zip(peer, table))
        print(
            f"peer np.histogramdd {t_peer:7.3f} s (table only, no curve); "
            f"largest DCS difference {worst:.2e} % (edge-tolerance cases only)"
        )
        print(
            f"peer / ours        {t_peer / (t_update + t_table):7.1f}x  (bins, update and table; ours also keeps "
            "the smallest sample id per bin for the curve)"
        )

    if args.geometry:
        geometry = [random_geometry(rng, n) for n in sizes]
        geometry_times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            for pose, pos, vel, radius in geometry:
                np.stack(obstacle_components(pose, pos, vel, radius), axis=-1)
            geometry_times.append(time.perf_counter() - t0)
        print(
            f"obstacle_components + stack {statistics.median(geometry_times):7.3f} s  (poses -> components (P, 4))"
        )

    if args.stage:
        del chunks
        if args.dataset is not None:
            args.dataset.mkdir(parents=True, exist_ok=True)
            stage_benchmark(args.points, args.samples, args.seed, args.dataset)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                stage_benchmark(args.points, args.samples, args.seed, Path(tmp))


if __name__ == "__main__":
    main()
