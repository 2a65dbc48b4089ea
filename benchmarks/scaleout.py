"""Render throughput on Dask (1 and 2 workers) against the local process pool (1 and 2), same data.

    python benchmarks/scaleout.py [--duration 60] [--samples 50] [--rows-per-shard 128] [--repeats 3]

Builds one small run once (the synthetic robot, the test suite's TINY training schedule, a filter
loose enough to keep windows, ``--samples`` samples per window) through stage ``sample``, then
times stage ``render`` alone, again and again, into a fresh render folder. Each configuration
renders the same sequences into the same bytes (checked: every repeat's ``manifest.parquet`` is
the first one's). Dask runs join a LocalCluster on 127.0.0.1 started once per worker count (as a
long-lived cluster would be) and warmed by one untimed render; the local pool starts its processes
inside the stage, as it does for a user's ``lfhcp-data render``. For each configuration it prints
the medians over the repeats of the stage's wall time, of its task phases (the all-max-range screen
and the shards, first submission to last result: the parts workers share; the screen's share is
printed too) and of the driver's
serial rest (reading the candidate table, the dataset's metadata, writing samples.parquet and the
two manifests from the hashes the workers return), sequences/s of both, and the scaling ratios.
The start-up time of a ``--executor dask-local`` cluster, which that executor pays once per run,
is printed once. Configurations take turns, round after round, so a change in background load hits all of
them alike. Figures depend on the cores free: on 2 shared cores, 2 workers compete with the driver
(and, in the Dask runs, with the scheduler).
"""

from __future__ import annotations

import os

# One thread per process, set before numpy loads its BLAS: workers are the unit of parallelism.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Iterable, Iterator  # noqa: E402
from contextlib import AbstractContextManager, ExitStack, contextmanager  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from distributed import LocalCluster  # noqa: E402
from rich.console import Console  # noqa: E402

from lfhcp_data.config.pipeline import load_pipeline  # noqa: E402
from lfhcp_data.executors import Executor, open_executor  # noqa: E402
from lfhcp_data.stages.options import RunOptions  # noqa: E402
from lfhcp_data.stages.runner import run_stages  # noqa: E402
from lfhcp_data.store.run import RunDir  # noqa: E402

#: tests/cli/test_generate.py's TINY training schedule (a token hallucinator: seconds, not hours).
TINY_TRAINING = [
    "hallucinate.phase1_epochs=2",
    "hallucinate.phase2_epochs=2",
    "hallucinate.tau_anneal_epochs=1",
    "hallucinate.batch_size=16",
    "hallucinate.batches_per_epoch=1",
    "hallucinate.validation_windows=8",
    "hallucinate.reconstruction_windows=2",
    "hallucinate.n_obstacles=3",
    "hallucinate.checkpoint_every=1",
]
UPSTREAM = ["ingest", "window", "hallucinate", "filter", "sample"]
QUIET = Console(quiet=True)


@dataclass
class TimedExecutor:
    """An executor that records how long each ``run`` took (the stage's task phase)."""

    inner: Executor
    seconds: list[float]

    def run(
        self, fn: Callable[[Any], Any], tasks: Iterable[Any], on_result: Callable[[Any, Any], Any]
    ) -> None:
        start = time.perf_counter()
        self.inner.run(fn, tasks, on_result)
        self.seconds.append(time.perf_counter() - start)


@dataclass(frozen=True)
class TimedOptions(RunOptions):
    """Run options whose executor is timed; the cluster's start (if any) is outside the timing."""

    task_seconds: list[float] = field(default_factory=list)

    def open_executor(self) -> AbstractContextManager[Executor]:
        @contextmanager
        def timed() -> Iterator[Executor]:
            with open_executor(self.executor, self.workers, self.scheduler, self.console) as inner:
                yield TimedExecutor(inner, self.task_seconds)

        return timed()


def build(root: Path, args: argparse.Namespace) -> tuple[RunDir, Any]:
    """The run every configuration renders from, complete through stage ``sample``."""
    overrides = [
        f"ingest.synthetic.duration_s={args.duration}",
        *TINY_TRAINING,
        "filter.max_loss_ratio=10",
        f"sample.samples_per_window={args.samples}",
        f"render.rows_per_shard={args.rows_per_shard}",
    ]
    config = load_pipeline("quick", overrides).config
    run = RunDir(root / "run")
    run_stages(run, config, RunOptions(console=QUIET, workers=os.cpu_count() or 1), UPSTREAM)
    return run, config


def render_once(run: RunDir, config: Any, options: TimedOptions) -> tuple[float, float, float, int, bytes]:
    """Stage ``render`` into a fresh folder: wall s, screen s, shards s, sequences, manifest.parquet bytes."""
    shutil.rmtree(run.stage_dir("render"), ignore_errors=True)
    phases = len(options.task_seconds)
    start = time.perf_counter()
    (manifest,) = run_stages(run, config, options, ["render"])
    wall = time.perf_counter() - start
    screen, shards = options.task_seconds[phases:]
    return (
        wall,
        screen,
        shards,
        manifest.rows["sequences"],
        (run.stage_dir("render") / "manifest.parquet").read_bytes(),
    )


@dataclass
class Row:
    """Medians of one configuration."""

    label: str
    wall_s: float
    screen_s: float
    shards_s: float
    sequences: int

    @property
    def task_s(self) -> float:
        return self.screen_s + self.shards_s

    @property
    def rate(self) -> float:
        return self.sequences / self.task_s

    def line(self) -> str:
        return (
            f"{self.label:<14} stage {self.wall_s:6.2f} s = tasks {self.task_s:6.2f} s (screen {100 * self.screen_s / self.task_s:3.0f} %) "
            f"+ driver {self.wall_s - self.task_s:5.2f} s | tasks {self.rate:7.1f} seq/s, stage {self.sequences / self.wall_s:7.1f} seq/s"
        )


def measure(run: RunDir, config: Any, configs: dict[str, TimedOptions], repeats: int) -> list[Row]:
    """Every configuration once per round, ``repeats`` rounds (so a change in background load hits all alike)."""
    times: dict[str, list[tuple[float, float, float]]] = {label: [] for label in configs}
    reference, n = b"", 0
    for _ in range(repeats):
        for label, options in configs.items():
            wall, screen, shards, n, manifest = render_once(run, config, options)
            reference = reference or manifest
            if manifest != reference:
                raise SystemExit(f"{label}: the render manifest differs from the first run's")
            times[label].append((wall, screen, shards))
    return [Row(label, *(statistics.median(column) for column in zip(*t)), n) for label, t in times.items()]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--duration", type=float, default=60.0, help="synthetic recording length (s)")
    parser.add_argument("--samples", type=int, default=50, help="S2, samples per accepted window")
    parser.add_argument(
        "--rows-per-shard", type=int, default=128, help="sequences per render task (a multiple of 32)"
    )
    parser.add_argument("--repeats", type=int, default=3, help="timed renders per configuration")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="lfhcp-scaleout-") as tmp, ExitStack() as clusters:
        start = time.perf_counter()
        run, config = build(Path(tmp), args)
        print(
            f"built the run through sample in {time.perf_counter() - start:.1f} s; {os.cpu_count()} cores visible"
        )
        configs = {f"local pool x{n}": TimedOptions(console=QUIET, workers=n) for n in (1, 2)}
        for label, n in (("dask x1", 1), ("dask x2", 2)):
            cluster = clusters.enter_context(
                LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                )
            )
            configs[label] = TimedOptions(console=QUIET, executor="dask", scheduler=cluster.scheduler_address)
            render_once(
                run, config, configs[label]
            )  # warm: workers import the package once, as on a long-lived cluster
        rows = measure(run, config, configs, args.repeats)
        clusters.close()
        start = time.perf_counter()
        with open_executor("dask-local", 2, None, QUIET):
            started = time.perf_counter() - start

    by = {r.label: r for r in rows}
    print(
        f"render: {rows[0].sequences:,} sequences ({rows[0].sequences * 47:,} scans) in shards of {args.rows_per_shard}; "
        f"medians of {args.repeats} interleaved rounds; identical manifest.parquet in every run"
    )
    for r in rows:
        print(r.line())
    for name in ("local pool", "dask"):
        one, two = by[f"{name} x1"], by[f"{name} x2"]
        print(
            f"scaling {name:<10} x2/x1: tasks {two.rate / one.rate:.2f}x, stage {one.wall_s / two.wall_s:.2f}x"
        )
    print(
        f"dask / local pool (tasks): x1 {by['dask x1'].rate / by['local pool x1'].rate:.2f}x, "
        f"x2 {by['dask x2'].rate / by['local pool x2'].rate:.2f}x"
    )
    print(f"dask-local cluster start and close (2 workers), paid once per run: {started:.1f} s")


if __name__ == "__main__":
    main()
