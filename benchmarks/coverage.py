"""DCS for all 15 component subsets over 10 million obstacle-steps, streamed in chunks (target < 5 s).

Random components straddling the paper's bounds (about 60 % of points in bounds, as in a real
recording where far obstacles fall outside r <= 2 m) with sample ids 0 ... S2 - 1 are fed to a
`CoverageAccumulator` in chunks, as the coverage stage streams shards. Timed: bins + update over
all chunks, the 15-subset table, and the samples-vs-coverage curve; optionally the step before
(`obstacle_components` from poses, positions and velocities) and, as the peer, the authors'
method (`np.histogramdd` per chunk, summed, then projected), whose result must agree.

    .venv/bin/python benchmarks/coverage.py [--points 10000000] [--chunk 1000000] [--peer]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lfhcp_data.kernels.coverage import COMPONENTS, PAPER_BINS, CoverageAccumulator, obstacle_components

CURVE = (1, 2, 5, 10, 20, 50)


def random_chunk(rng: np.random.Generator, n: int, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Components (n, 4) r, theta, s, psi and sample ids (n,) int32."""
    points = np.column_stack([
        rng.uniform(0.0, 3.0, n), rng.uniform(-180.0, 180.0, n),
        rng.uniform(0.9, 2.1, n), rng.uniform(-180.0, 180.0, n),
    ])
    return points, rng.integers(0, samples, n, dtype=np.int32)


def random_geometry(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Robot poses (n, 3), obstacle centres (n, 2) and velocities (n, 2), radii (n,)."""
    pose = np.column_stack([rng.normal(0, 1, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    heading, speed = rng.uniform(-np.pi, np.pi, n), rng.uniform(1, 2, n)
    return (pose, pose[:, :2] + rng.normal(0, 2, (n, 2)),
            np.column_stack([speed * np.cos(heading), speed * np.sin(heading)]), np.full(n, 0.5))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=10_000_000, help="obstacle-steps in all")
    parser.add_argument("--chunk", type=int, default=1_000_000, help="obstacle-steps per update")
    parser.add_argument("--samples", type=int, default=50, help="sample ids 0 ... samples - 1 (S2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--geometry", action="store_true", help="also time obstacle_components")
    parser.add_argument("--peer", action="store_true", help="also time np.histogramdd and compare")
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    sizes = [min(args.chunk, args.points - start) for start in range(0, args.points, args.chunk)]
    chunks = [random_chunk(rng, n, args.samples) for n in sizes]  # generated up front, not timed

    acc = CoverageAccumulator()
    t0 = time.perf_counter()
    for points, ids in chunks:
        acc.update(points, ids)
    t_update = time.perf_counter() - t0

    t0 = time.perf_counter()
    table = acc.dcs_table()
    t_table = time.perf_counter() - t0

    t0 = time.perf_counter()
    curve = acc.curve(CURVE)
    t_curve = time.perf_counter() - t0

    points = acc.points()
    print(f"{args.points:,} obstacle-steps in {len(chunks)} chunks of {args.chunk:,}; "
          f"kept {points['kept']:,}, out of bounds {points['out_of_bounds']:,}")
    print(f"bins + update      {t_update:7.3f} s  ({t_update / args.points * 1e9:.1f} ns/point)")
    print(f"15-subset table    {t_table:7.3f} s")
    print(f"curve ({len(CURVE)} points)   {t_curve:7.3f} s")
    print(f"total              {t_update + t_table + t_curve:7.3f} s  (target < 5 s)")
    for subset, percent in table[:5]:
        print(f"  DCS {','.join(subset):<16} {percent:7.3f} %")
    print("  curve " + ", ".join(f"S={s}: {p:.2f} %" for s, p in curve))

    if args.geometry:
        geometry = [random_geometry(rng, n) for n in sizes]
        t0 = time.perf_counter()
        for pose, pos, vel, radius in geometry:
            np.stack(obstacle_components(pose, pos, vel, radius), axis=-1)
        t_geometry = time.perf_counter() - t0
        print(f"obstacle_components + stack {t_geometry:7.3f} s  (poses -> components (P, 4))")

    if args.peer:
        t0 = time.perf_counter()
        hist = sum(np.histogramdd(p, bins=[b.edges for b in PAPER_BINS])[0] for p, _ in chunks)
        occupied = hist > 0
        peer = []
        for subset, _ in table:
            others = tuple(i for i, c in enumerate(COMPONENTS) if c not in subset)
            peer.append(100.0 * (occupied.any(axis=others) if others else occupied).mean())
        t_peer = time.perf_counter() - t0
        worst = max(abs(a - b) for a, (_, b) in zip(peer, table))
        print(f"peer np.histogramdd {t_peer:7.3f} s (table only, no curve); "
              f"largest DCS difference {worst:.2e} % (edge-tolerance cases only)")


if __name__ == "__main__":
    main()
