"""LiDAR rendering: the culled kernel against the public code's per-beam loop, per core.

    python benchmarks/render.py [--scans 4096] [--repeats 7] [--loop-scans 20] [--loop-repeats 5]

Both renderers run in this process on one thread, on the same random scenes: 27 circles of radius
0.5 m per scan (as the 7 critical plus 20 random obstacles of a sample), centres at distances
uniform in 0.65 ... 6 m from the sensor (so surfaces at least 0.15 m away, the clearance rule) and
bearings uniform all around; 720 beams over 270 degrees, 5 m range. Prints scans/s per core for
each (medians over the repeats; the loop times fewer scans), their ratio (target: at least 1000x)
and the largest difference between the two, in mm.
"""

from __future__ import annotations

import os

# One thread per process, set before numpy loads its BLAS: the figures are per core.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

from lfhcp_data.kernels.raycast import quantise_mm, render_scans  # noqa: E402
from lfhcp_data.testing.peers.loop_renderer import render_scans_loop  # noqa: E402

RADIUS = 0.5
TARGET_RATIO = 1000


def random_scenes(seed: int, n_scans: int, n_obstacles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensor poses (S, 3), obstacle centres (S, K, 2) and radii (K,) of the benchmark's scenes."""
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-3, 3, (n_scans, 2)), rng.uniform(-np.pi, np.pi, n_scans)])
    dist = rng.uniform(RADIUS + 0.15, 6.0, (n_scans, n_obstacles))
    bearing = rng.uniform(-np.pi, np.pi, (n_scans, n_obstacles))
    centres = poses[:, None, :2] + np.stack([dist * np.cos(bearing), dist * np.sin(bearing)], axis=-1)
    return poses, centres, np.full(n_obstacles, RADIUS)


def median_seconds(render: Callable[[], object], repeats: int) -> float:
    """Median wall time (s) of ``repeats`` calls of ``render``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        render()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def kernel_section(args: argparse.Namespace) -> None:
    """Time ``render_scans`` and the loop peer on the same scenes and print the comparison."""
    poses, centres, radii = random_scenes(args.seed, args.scans, args.obstacles)
    render_scans(poses[:64], centres[:64], radii)  # warm the beam tables
    ours_s = median_seconds(lambda: render_scans(poses, centres, radii), args.repeats)
    few = slice(0, args.loop_scans)
    loop_s = median_seconds(lambda: render_scans_loop(poses[few], centres[few], radii), args.loop_repeats)
    ours_rate, loop_rate = args.scans / ours_s, args.loop_scans / loop_s

    ours = render_scans(poses[few], centres[few], radii)
    loop = render_scans_loop(poses[few], centres[few], radii)
    diff_mm = float(np.abs(ours - loop).max()) * 1000
    diff_q = int(np.abs(quantise_mm(ours).astype(int) - quantise_mm(loop).astype(int)).max())
    hits = float((loop < 5.0).mean()) * 100

    print(
        f"scenes: {args.obstacles} circles of r = {RADIUS} m per scan, centres 0.65-6 m away, "
        f"720 beams over 270 deg, 5 m range; one thread; {hits:.0f} % of beams hit"
    )
    print(
        f"raycast.render_scans : {args.scans:6d} scans x {args.repeats} repeats, "
        f"median {ours_s:8.4f} s -> {ours_rate:10,.0f} scans/s per core"
    )
    print(
        f"per-beam loop peer   : {args.loop_scans:6d} scans x {args.loop_repeats} repeats, "
        f"median {loop_s:8.4f} s -> {loop_rate:10,.1f} scans/s per core"
    )
    print(f"ratio                : {ours_rate / loop_rate:,.0f}x (target >= {TARGET_RATIO}x)")
    print(
        f"max |kernel - loop|  : {diff_mm:.4f} mm as float32 ranges, {diff_q} mm after quantise_mm "
        f"({args.loop_scans} scans x 720 beams)"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scans", type=int, default=4096, help="scans per timed call of the kernel")
    parser.add_argument("--repeats", type=int, default=7, help="timed calls of the kernel")
    parser.add_argument("--loop-scans", type=int, default=20, help="scans per timed call of the peer")
    parser.add_argument("--loop-repeats", type=int, default=5, help="timed calls of the peer")
    parser.add_argument("--obstacles", type=int, default=27, help="obstacles per scan")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.loop_scans > args.scans:
        parser.error("--loop-scans must not exceed --scans (the loop renders the kernel's first scans)")
    kernel_section(args)


if __name__ == "__main__":
    main()
