"""One training step of h_psi at paper size, the projected paper schedule, and filter throughput.

    python benchmarks/hallucinate.py [--recording PATH] [--model PATH] [--steps 8] [--threads 2]
                                     [--filter-windows 512]

Windows: the shared recording through ``ingest`` and ``window`` at the paper's stride 4. Training
steps (batch 128, N = 10, decoder forward and implicit backward, AdamW) are timed in every regime
of the schedule, since the decoder's work follows the masks: phase 1 (all ones), phase 2 soft at
the temperatures of epochs 0, 250, 500, 750 and 999 of its annealing, and the hard one-hot epochs.
The projection weights each regime's median step by its share of the 2,500 x 10 steps and adds
one validation pass per epoch. CPU time is printed beside each wall time: on a shared machine
the wall time also counts other processes. ``--model`` starts from trained weights (a ``hallucinate/model.pt``),
which is closer to what each phase really meets than the untrained network. Filter throughput is
the whole per-window work of the ``filter`` stage (draw, greedy selection, acceptance, and the
phase-1 / phase-2 reconstructions) in its default batches. Target: the paper schedule in under
30 minutes on 2 cores, so one step under about 70 ms.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its OpenMP runtime

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import torch
from rich.console import Console

from lfhcp_data.config.filter import FilterConfig
from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.kernels.selection_rules import SelectionRules
from lfhcp_data.models.checkpoint import TrainedModel, load_model
from lfhcp_data.models.critical import draw_and_select
from lfhcp_data.models.reconstruct import critical_mask, phase_reconstructions
from lfhcp_data.models.schedule import epoch_plan
from lfhcp_data.models.training import Trainer
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.stages.window_plans import read_plans
from lfhcp_data.store.run import RunDir

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "jackal-odometry-1ms.p"
SOFT_POINTS = (0, 250, 500, 750, 999)  # phase-2 epochs sampled in the annealing (paper: 1000 soft)


def regimes(config) -> list[tuple[str, int, int]]:
    """(label, a representative epoch, epochs it stands for) covering the whole schedule."""
    p1, soft = config.phase1_epochs, config.tau_anneal_epochs
    rows = [("phase 1 (ones)", p1 - 1, p1)]
    share = soft / len(SOFT_POINTS)
    for e in SOFT_POINTS:
        rows.append((f"phase 2 soft, tau {epoch_plan(p1 + e, config).tau:8.3f}", p1 + e, round(share)))
    rows.append(("phase 2 hard one-hot", config.total_epochs - 1, config.phase2_epochs - soft))
    return rows


def time_steps(trainer: Trainer, epoch: int, steps: int) -> tuple[float, float, float]:
    """Median wall seconds of one training step, its median CPU seconds (all threads), and the
    wall seconds of one validation pass, at ``epoch``'s plan."""
    plan = epoch_plan(epoch, trainer.config)
    wall: list[float] = []
    cpu: list[float] = []
    while len(wall) < steps + 1:  # the first step warms caches
        for batch in trainer.batches():
            start, start_cpu = time.perf_counter(), time.process_time()
            trainer.step(batch, plan)
            wall.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
            if len(wall) > steps:
                break
    start = time.perf_counter()
    trainer.validate(plan.mask)
    return statistics.median(wall[1:]), statistics.median(cpu[1:]), time.perf_counter() - start


def filter_rate(trained: TrainedModel, trainer: Trainer, n_windows: int) -> tuple[float, float]:
    """Windows per second of the filter stage's per-window work, and its acceptance rate there."""
    config = FilterConfig()
    rules = SelectionRules(
        config.max_obstacles, config.min_improvement, config.max_loss_ratio, config.t_crit_clearance
    )
    draws, report = torch.Generator().manual_seed(0), torch.Generator().manual_seed(1)
    accepted = 0
    start = time.perf_counter()
    for first in range(0, n_windows, config.batch_windows):
        chunk = trainer.plans.take(torch.arange(first, min(n_windows, first + config.batch_windows)))
        phase_reconstructions(trained.phase1, trained.final, chunk, trained.config, report)
        result = draw_and_select(
            trained, chunk, critical_mask(trained.config), rules, config.max_tries, draws
        )
        accepted += int((result["reason"] == 0).sum())
    return n_windows / (time.perf_counter() - start), accepted / n_windows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--recording", type=Path, default=DEFAULT)
    parser.add_argument("--model", type=Path, default=None, help="start from this hallucinate/model.pt")
    parser.add_argument("--steps", type=int, default=8, help="timed steps per regime")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--filter-windows", type=int, default=512)
    args = parser.parse_args()
    if not args.recording.is_file():
        raise SystemExit(f"recording not found: {args.recording}")
    torch.set_num_threads(args.threads)

    config = load_pipeline("paper").config
    with tempfile.TemporaryDirectory() as tmp:
        run_stages(
            RunDir(tmp),
            config,
            RunOptions(sources=(str(args.recording),), console=Console(quiet=True)),
            ["ingest", "window"],
        )
        plans = read_plans(Path(tmp) / "window", torch.device("cpu"))
    hallucinate = config.hallucinate
    trainer = Trainer(hallucinate, plans, torch.device("cpu"))
    trained = None
    if args.model is not None:
        trained = load_model(args.model)
        trainer.model.load_state_dict(trained.final.state_dict())

    print(
        f"recording: {args.recording.name}, {len(plans):,} windows at stride {config.window.stride}; "
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, load average {os.getloadavg()[0]:.2f}"
    )
    print(f"weights: {args.model if args.model else 'untrained (seeded initialisation)'}")
    print(
        f"paper schedule: {hallucinate.phase1_epochs} + {hallucinate.phase2_epochs} epochs x "
        f"{hallucinate.batches_per_epoch} steps, batch {hallucinate.batch_size}, N = {hallucinate.n_obstacles}"
    )
    projected = 0.0
    all_steps: list[float] = []
    for label, epoch, epochs in regimes(hallucinate):
        step_s, cpu_s, val_s = time_steps(trainer, epoch, args.steps)
        all_steps += [step_s] * epochs
        projected += epochs * (hallucinate.batches_per_epoch * step_s + val_s)
        print(
            f"  {label:34s} step median {1000 * step_s:7.1f} ms (CPU {1000 * cpu_s:6.1f} ms)   "
            f"validation {1000 * val_s:6.1f} ms   x {epochs} epochs"
        )
    print(
        f"median training step over the schedule: {1000 * statistics.median(all_steps):.1f} ms (target < 70 ms)"
    )
    print(
        f"projected paper schedule: {projected / 60:.1f} min (target < 30 min); load average now {os.getloadavg()[0]:.2f}"
    )

    if trained is None:  # the briefly trained network stands in for both phases
        trained = TrainedModel(hallucinate, trainer.model.eval(), trainer.model)
    rate, acceptance = filter_rate(trained, trainer, min(args.filter_windows, len(plans)))
    print(
        f"filter: {rate:,.1f} windows/s over {min(args.filter_windows, len(plans))} windows "
        f"(acceptance there {100 * acceptance:.1f} %) -> {len(plans) / rate:.0f} s for all {len(plans):,}"
    )


if __name__ == "__main__":
    main()
