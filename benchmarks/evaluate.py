"""Closed-loop evaluation speed: simulated seconds per second per core, and the whole 60 x 2 run.

    python benchmarks/evaluate.py [--planner FOLDER] [--repeats 3] [--full] [--workers 2]

For ``straight``, ``dwa`` and a learned planner (a ``train-planner`` folder, or by default an
untrained MotionPlannerTransformer of the paper's size written to a temporary folder), one task
of ``episodes_per_task`` lockstep episodes (the first trial of evenly spaced DynaBARN-like worlds,
seed 0, every tier) runs in this process on one core, ``--repeats`` times; the median simulated
seconds per wall second and per CPU second are printed (CPU time is beside wall time because the
development machine is shared). No peer runs: the public code evaluates in Gazebo and ROS, which
are not here, so the target is absolute (issue 17: the 60-world, 2-trial evaluation of a learned
planner in under 5 minutes on 2 cores). The projection is the worst case, every episode running to
its timeout (100 s after the clock starts, at most 110 s), which is what an untrained planner does;
``--full`` also runs the whole evaluation with ``--workers`` processes and prints its wall time
and the CPU seconds of every process (half of it is the wall time on 2 cores nobody else uses).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

from lfhcp_data.evaluate import EvaluationSettings, evaluate
from lfhcp_data.evaluate.dynabarn import generate_worlds
from lfhcp_data.evaluate.episode import EpisodeSpec, run_episodes
from lfhcp_data.evaluate.planners import open_planner, planner_spec

WORLDS = 60
TRIALS = 2


def untrained_folder(root: Path) -> Path:
    """A planner folder holding an untrained MotionPlannerTransformer (paper sizes, seed 0)."""
    import torch

    from lfhcp_data.config.planner import PlannerConfig
    from lfhcp_data.planner.folder import write_config, write_manifest, write_weights
    from lfhcp_data.planner.model import MotionPlannerTransformer

    torch.manual_seed(0)
    config = PlannerConfig()
    model = MotionPlannerTransformer(config)
    folder = root / "untrained-planner"
    write_weights(folder, model)
    write_config(folder, config, [], model)
    write_manifest(folder)  # load_planner checks the weights against it
    return folder


def task_rate(name: str, settings: EvaluationSettings, repeats: int) -> tuple[float, float, float]:
    """Median simulated s per wall s and per CPU s of one task on this core, and its simulated s."""
    worlds = generate_worlds().worlds
    n = settings.episodes_per_task
    chosen = [round(i * (len(worlds) - 1) / (n - 1)) for i in range(n)]
    specs = [EpisodeSpec(worlds[i], i, 0, 0.0) for i in chosen]
    spec = planner_spec(name, safety=True)
    wall, cpu, simulated = [], [], 0.0
    for _ in range(repeats):
        with open_planner(spec, settings) as planner:
            start, start_cpu = time.perf_counter(), time.process_time()
            results = run_episodes(specs, planner, settings)
            elapsed, elapsed_cpu = time.perf_counter() - start, time.process_time() - start_cpu
        simulated = sum(r.sim_time_s for r in results)
        wall.append(simulated / elapsed)
        cpu.append(simulated / elapsed_cpu)
    return statistics.median(wall), statistics.median(cpu), simulated


def _cpu_seconds() -> float:
    """CPU seconds of this process and of its finished worker processes."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--planner", type=Path, help="a train-planner folder (default: an untrained model)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--full", action="store_true", help="also run the whole 60 x 2 evaluation")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    settings = EvaluationSettings()
    worst_episode_s = 100.0 + settings.start_wait_s
    with tempfile.TemporaryDirectory() as scratch:
        learned = str(args.planner or untrained_folder(Path(scratch)))
        print(
            f"one task of {settings.episodes_per_task} lockstep episodes on one core, median of {args.repeats}:"
        )
        rates = {}
        for name in ("straight", "dwa", learned):
            wall, cpu, simulated = task_rate(name, settings, args.repeats)
            rates[name] = cpu
            label = "learned" if name == learned else name
            print(
                f"  {label:9s} {wall:7.1f} simulated s per wall s, {cpu:7.1f} per CPU s ({simulated:7.1f} s simulated)"
            )
        worst = WORLDS * TRIALS * worst_episode_s
        projected = worst / (rates[learned] * 2)
        print(
            f"projected 60 x 2 evaluation of the learned planner on 2 cores, every episode a timeout: {projected:6.1f} s (target < 300 s)"
        )
        if args.full:
            start, start_cpu = time.perf_counter(), _cpu_seconds()
            summary = evaluate(
                [learned],
                "dynabarn-like",
                Path(scratch) / "out",
                trials=TRIALS,
                workers=args.workers,
                settings=settings,
            )
            wall, cpu = time.perf_counter() - start, _cpu_seconds() - start_cpu
            overall = summary.planners[0].groups[-1]
            print(
                f"measured: the whole 60 x 2 evaluation with {args.workers} workers: {wall:6.1f} s wall, {cpu:6.1f} CPU s in all "
                f"({cpu / 2:6.1f} s on 2 free cores); success {overall.success.count}, collision {overall.collision.count}, timeout {overall.timeout.count}"
            )


if __name__ == "__main__":
    main()
