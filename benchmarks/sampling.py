"""DCS and sample-stage time of coverage-guided sampling against the paper's random draws, at S2 = 10 and 50.

On a run whose filter stage is complete (for example the paper pipeline on the shared recording),
the sample stage's own functions run in this process, one worker, on the same accepted windows and
critical points: ``random`` (draws 0 ... S2-1 of every window, the paper) and ``coverage``
(``sample.selection = "coverage"``: the pool pass over pool_factor x S2 draws, the choice in window
order, then the samples). Timed: the whole of that work, random obstacles included, as the stage
does it (``--repeats`` runs, medians). DCS: the critical obstacles of every critical sequence at the
47 scan steps, robot frame, Table I's grid (docs/method.md section 8), computed from the motion laws the
stage wrote, before render (render drops sequences whose scans are all at max range; the
coverage stage of a rendered run is the figure to quote). The ratio printed is coverage / random.

    .venv/bin/python benchmarks/sampling.py RUN [--s2 10 50] [--pool-factor 4] [--repeats 3] [--windows N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.dataset.format import CRITICAL
from lfhcp_data.kernels.coverage import PAPER_BINS, obstacle_components
from lfhcp_data.kernels.coverage.bins import flat_bins
from lfhcp_data.kernels.scene import obstacle_states, scan_poses
from lfhcp_data.layout import FILTER, WINDOW
from lfhcp_data.stages.motion_tables import MOTION_FIELDS
from lfhcp_data.stages.sample import (
    SCAN_STEPS,
    SampleInputs,
    Task,
    choose_draws,
    pool_windows,
    sample_windows,
)

TASK_WINDOWS = 64  # windows per task, as sample.windows_per_task's default


def run_selection(
    inputs: SampleInputs, windows: list[int], config: SampleConfig
) -> tuple[pa.Table, pa.Table]:
    """The stage's work for ``windows`` in this process: (sequences, obstacles), candidate ids global."""
    spans = [
        tuple(inputs.window(w) for w in windows[a : a + TASK_WINDOWS])
        for a in range(0, len(windows), TASK_WINDOWS)
    ]
    draws: dict[int, tuple[int, ...]] = {}
    if config.selection == "coverage":
        pool = pa.concat_tables([pool_windows(Task(i, ws, config)) for i, ws in enumerate(spans)])
        selection = choose_draws(pool, config.samples_per_window)
        ids, picks = selection.column("window_id").to_numpy(), selection.column("draw").to_numpy()
        n = config.samples_per_window
        draws = {int(ids[a]): tuple(int(d) for d in picks[a : a + n]) for a in range(0, len(ids), n)}
    sequences, obstacles, offset = [], [], 0
    for i, ws in enumerate(spans):
        seqs, obs, _ = sample_windows(
            Task(i, ws, config, draws=tuple(draws.get(w.window_id) for w in ws) if draws else None)
        )
        sequences.append(seqs.set_column(0, "candidate_id", pa.array(seqs.column(0).to_numpy() + offset)))
        obstacles.append(obs.set_column(0, "candidate_id", pa.array(obs.column(0).to_numpy() + offset)))
        offset += seqs.num_rows
    return pa.concat_tables(sequences), pa.concat_tables(obstacles)


def dcs(inputs: SampleInputs, sequences: pa.Table, obstacles: pa.Table) -> float:
    """DCS (%) over r, theta, s, psi of the critical obstacles at the scan steps, robot frame, Table I's grid."""
    critical = obstacles.filter(pc.equal(obstacles.column("kind"), CRITICAL))
    f = {name: critical.column(name).to_numpy() for name in MOTION_FIELDS}
    window = sequences.column("window_id").to_numpy()[critical.column("candidate_id").to_numpy()]
    xy, v, a, j = (np.stack([f[p + "x"], f[p + "y"]], axis=-1) for p in ("", "v", "a", "j"))
    pos, vel = obstacle_states(xy, f["t0"], v, a, j, SCAN_STEPS)  # (k, 47, 2)
    pose = scan_poses(
        inputs.plans["plan_pos"][window].astype(np.float64),
        inputs.plans["plan_yaw"][window].astype(np.float64),
        SCAN_STEPS,
    )
    points = np.stack(obstacle_components(pose, pos, vel, f["radius"][:, None]), axis=-1).reshape(-1, 4)
    binned = flat_bins(points, PAPER_BINS)
    n_bins = int(np.prod([b.n_bins for b in PAPER_BINS]))
    return 100.0 * len(np.unique(binned.flat[binned.kept])) / n_bins


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a run folder whose window and filter stages are complete")
    parser.add_argument(
        "--s2", type=int, nargs="+", default=[10, 50], help="samples per window to compare at"
    )
    parser.add_argument(
        "--pool-factor", type=int, default=4, help="sample.pool_factor of the coverage-guided selection"
    )
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each selection (medians)")
    parser.add_argument(
        "--windows", type=int, default=None, help="only the first N accepted windows (default: all)"
    )
    parser.add_argument(
        "--pipeline", default="paper", help="the pipeline whose [sample] table is used (default paper)"
    )
    args = parser.parse_args()

    inputs = SampleInputs.read(args.run / WINDOW, args.run / FILTER)
    windows = [int(w) for w in inputs.evaluated if int(w) in inputs.accepted][: args.windows]
    base = load_pipeline(args.pipeline).config.sample
    print(
        f"{args.run}: {len(windows):,} accepted windows, [sample] of {args.pipeline}.toml, pool_factor {args.pool_factor}, one process"
    )
    print(f"{'S2':>4} {'selection':>9} {'sequences':>10} {'DCS (%)':>8} {'time (s)':>9}")
    for s2 in args.s2:
        result: dict[str, tuple[float, float]] = {}
        for selection in ("random", "coverage"):
            config = base.model_copy(
                update={"samples_per_window": s2, "selection": selection, "pool_factor": args.pool_factor}
            )
            config = SampleConfig.model_validate(config.model_dump())
            times = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                sequences, obstacles = run_selection(inputs, windows, config)
                times.append(time.perf_counter() - start)
            critical = int((sequences.column("kind").to_numpy(zero_copy_only=False) == "critical").sum())
            result[selection] = (dcs(inputs, sequences, obstacles), statistics.median(times))
            print(
                f"{s2:>4} {selection:>9} {critical:>10,} {result[selection][0]:>8.2f} {result[selection][1]:>9.1f}"
            )
        (d_random, t_random), (d_cover, t_cover) = result["random"], result["coverage"]
        print(
            f"     S2 = {s2}: coverage - random {d_cover - d_random:+.2f} points of DCS; time coverage / random {t_cover / t_random:.2f}x"
        )


if __name__ == "__main__":
    main()
