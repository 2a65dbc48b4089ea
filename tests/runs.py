"""The small runs the suite shares: the quick pipeline on a 30 s synthetic recording with a token schedule.

``TINY`` runs every stage in seconds; the ``tiny_run`` fixture (tests/conftest.py) builds it once per
session and hands each test a copy of its own.
"""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

SMALL = ["--set", "ingest.synthetic.duration_s=30"]
#: The whole pipeline in seconds: a short recording and a token training schedule.
TINY = SMALL + [
    f"--set={key}"
    for key in (
        "hallucinate.phase1_epochs=2",
        "hallucinate.phase2_epochs=2",
        "hallucinate.tau_anneal_epochs=1",
        "hallucinate.batch_size=16",
        "hallucinate.batches_per_epoch=1",
        "hallucinate.validation_windows=8",
        "hallucinate.reconstruction_windows=2",
        "hallucinate.n_obstacles=3",
        "hallucinate.checkpoint_every=1",
        "sample.samples_per_window=2",
        "render.rows_per_shard=64",
    )
]
STAGES = ["ingest", "window", "hallucinate", "filter", "sample", "render", "coverage", "report"]


def one_worker(stage: str) -> list[str]:
    """``--workers 1`` for a stage command that takes it (the stage runs parallel tasks), else nothing."""
    from lfhcp_data.stages.registry import PIPELINE

    uses = {s.name: s.uses for s in PIPELINE}
    return ["--workers", "1"] if "workers" in uses[stage] else []


def invoke(*args: str, columns: int = 200):
    """Run the CLI in this process on a terminal ``columns`` wide; returns Typer's result (exceptions are not caught)."""
    from lfhcp_data.cli import app

    return CliRunner().invoke(app, list(args), catch_exceptions=False, env={"COLUMNS": str(columns)})


def build_tiny_run(root: Path, *extra: str) -> Path:
    """Generate the TINY run at ``root`` (one worker, in this process); returns ``root``."""
    result = invoke("generate", "--run", str(root), "--workers", "1", *TINY, *extra)
    if result.exit_code != 0:
        raise RuntimeError(f"the tiny run failed:\n{result.output}")
    return root
