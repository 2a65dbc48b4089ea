"""Ingest plus stride-1 windowing of the shared recording, against the public code's per-window loop.

    python benchmarks/window.py [--recording PATH] [--repeats 3] [--peer-windows 2000]

Prints the wall time of ``ingest`` and ``window`` (stride 1, all 25,001 windows, written to Zarr),
windows/s, and the per-window rate of the public code's approach (scipy Rotation, one window per
``__getitem__``) measured on a subset in the same process. Target: the whole recording in < 10 s.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from rich.console import Console

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.kernels.windowing import cut_windows, window_bases
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.store.run import RunDir
from lfhcp_data.testing.peers.loop_windowing import window_one

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "jackal-odometry-1ms.p"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--recording", type=Path, default=DEFAULT)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--peer-windows", type=int, default=2000)
    args = parser.parse_args()
    if not args.recording.is_file():
        raise SystemExit(f"recording not found: {args.recording}")

    config = load_pipeline("paper", ["window.stride=1"]).config
    quiet = RunOptions(sources=(str(args.recording),), console=Console(quiet=True))
    ingest_s, window_s, n = [], [], 0
    for repeat in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            run = RunDir(tmp)
            (m_ingest,) = run_stages(run, config, quiet, ["ingest"])
            (m_window,) = run_stages(run, config, quiet, ["window"])
            ingest_s.append(m_ingest.wall_time_s)
            window_s.append(m_window.wall_time_s)
            n = m_window.rows["windows"]
            if repeat == 0:
                table = pq.read_table(Path(tmp) / "ingest" / "odometry.parquet")
                cols = {c: table.column(c).to_numpy() for c in table.column_names}
    total = statistics.median(ingest_s) + statistics.median(window_s)

    pos = np.stack([cols["x"], cols["y"], cols["z"]], 1)
    ori = np.stack([cols["qx"], cols["qy"], cols["qz"], cols["qw"]], 1)
    vel = np.stack([cols["vx"], cols["vy"], cols["vz"]], 1)
    bases = window_bases(len(pos), 1)[: args.peer_windows]
    start = time.perf_counter()
    peer = [window_one(pos, ori, vel, int(b)) for b in bases]
    peer_rate = len(bases) / (time.perf_counter() - start)
    cmd = np.zeros((len(pos), 2))
    start = time.perf_counter()
    ours = cut_windows(pos, ori, vel, cmd, bases)
    ours_rate = len(bases) / (time.perf_counter() - start)
    diff = max(
        float(np.abs(ours.plan_pos - np.stack([p["plan_pos"] for p in peer])).max()),
        float(np.abs(ours.encoder - np.stack([p["encoder"] for p in peer])).max()),
    )

    print(f"recording: {args.recording.name}, {len(pos):,} steps, {n:,} windows at stride 1")
    print(
        f"ingest  median {statistics.median(ingest_s):6.2f} s  (runs: {', '.join(f'{s:.2f}' for s in ingest_s)})"
    )
    print(
        f"window  median {statistics.median(window_s):6.2f} s  (runs: {', '.join(f'{s:.2f}' for s in window_s)})"
    )
    print(f"total   {total:6.2f} s  -> {n / total:,.0f} windows/s (target: < 10 s)")
    print(
        f"public-code loop (scipy Rotation per window, arrays only, no writing): {peer_rate:,.0f} windows/s"
    )
    print(
        f"ours, compute only (all window arrays, same windows): {ours_rate:,.0f} windows/s -> {ours_rate / peer_rate:.1f}x the peer"
    )
    print(
        f"whole stage (ingest + all arrays + Zarr writing) vs peer compute only: {n / total / peer_rate:.2f}x"
    )
    print(f"max |ours - peer| over {len(bases)} windows: {diff:.2e} m")


if __name__ == "__main__":
    main()
