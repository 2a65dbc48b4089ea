"""Run stages in order, skipping complete ones, under the run lock; and report every stage's state."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime

from ..version import __version__
from ..config.pipeline import PipelineConfig
from ..errors import StageError
from ..store.hashing import fingerprint
from ..store.lock import RunLock
from ..store.manifest import StageManifest
from ..store.run import RunDir, StageState
from .registry import PIPELINE, STAGES
from .base import RunOptions, Stage, StageContext


@dataclass(frozen=True)
class StagePlan:
    """A stage with the fingerprint the current configuration expects and its state on disk."""

    stage: Stage
    inputs: dict[str, str] | None
    fingerprint: str | None
    state: StageState
    manifest: StageManifest | None


def plan_stages(run: RunDir, pipeline: PipelineConfig, options: RunOptions) -> list[StagePlan]:
    """Expected fingerprints of every stage, computed from the configuration alone (nothing runs)."""
    expected: dict[str, str | None] = {}
    plans = []
    for stage in PIPELINE:
        ups = {name: expected.get(name) for name in stage.upstream}
        inputs = None
        if all(fp is not None for fp in ups.values()):
            inputs = stage.input_fingerprints(run, ups, options)  # type: ignore[arg-type]
        fp = None
        if inputs is not None:
            cfg = stage.config(pipeline).model_dump(mode="json")
            fp = fingerprint(stage.name, stage.code_version, cfg, inputs)
        expected[stage.name] = fp
        plans.append(StagePlan(stage, inputs, fp, run.state(stage.name, fp), run.manifest(stage.name)))
    return plans


def _run_one(run: RunDir, pipeline: PipelineConfig, options: RunOptions, plan: StagePlan) -> StageManifest:
    stage, console = plan.stage, options.console
    if plan.state is StageState.COMPLETE and plan.manifest is not None:
        console.print(f"[green]✓[/] {stage.name}: complete ({plan.fingerprint[:12]}), skipped")
        return plan.manifest
    upstream = {}
    for name in stage.upstream:
        manifest = run.manifest(name)
        if manifest is None:
            raise StageError(f"{run.root}: stage '{stage.name}' needs '{name}', which is not complete. Fix: run `lfhcp-data generate --run {run.root}`")
        upstream[name] = manifest
    if plan.fingerprint is None or plan.inputs is None:
        raise StageError(f"{run.root}: cannot fingerprint '{stage.name}'. Fix: run `lfhcp-data generate --run {run.root}`")
    for name, manifest in upstream.items():
        if manifest.fingerprint != plan.inputs.get(name):
            raise StageError(f"{run.root}: upstream '{name}' is stale for the current configuration. Fix: run `lfhcp-data generate --run {run.root}`")
    verb = "resuming" if plan.state is StageState.PARTIAL else "running"
    console.print(f"[cyan]▶[/] {stage.name}: {verb} ({plan.fingerprint[:12]})")
    start = time.perf_counter()
    out = run.begin(stage.name, plan.fingerprint)
    config = stage.config(pipeline)
    result = stage.run(StageContext(run=run, out=out, config=config, upstream=upstream, options=options, inputs=plan.inputs))
    manifest = StageManifest(
        stage=stage.name,
        code_version=stage.code_version,
        fingerprint=plan.fingerprint,
        config=config.model_dump(mode="json"),
        inputs=plan.inputs,
        outputs=run.list_outputs(stage.name, result.hashed),
        rows=result.rows,
        counts=result.counts,
        extra=result.extra,
        wall_time_s=time.perf_counter() - start,
        package_version=__version__,
        created_at=datetime.now(UTC),
    )
    run.commit(manifest)
    console.print(f"[green]✓[/] {stage.name}: done in {manifest.wall_time_s:.1f} s " + " ".join(f"{k}={v}" for k, v in result.rows.items()))
    return manifest


def run_stages(
    run: RunDir, pipeline: PipelineConfig, options: RunOptions, names: Sequence[str] | None = None
) -> list[StageManifest]:
    """Run the named stages (default: all) in pipeline order under the run lock.

    A named stage whose upstream is missing or stale is an error telling the user to run
    ``generate``; ``generate`` itself names every stage, so upstream always runs first. The
    parallel stages share one executor (a Dask cluster starts once), closed when the run ends.
    """
    wanted = list(names) if names is not None else [s.name for s in PIPELINE]
    unknown = [n for n in wanted if n not in STAGES]
    if unknown:
        raise StageError(f"unknown stage(s) {unknown}; known: {list(STAGES)}")
    manifests = []
    with RunLock(run.root, wait_s=options.wait_s), options.pool:  # one executor for the run, opened by the first stage that asks
        # Planned once: fingerprints follow from the configuration, and a stage changes only its own folder.
        plans = {p.stage.name: p for p in plan_stages(run, pipeline, options)}
        for name in [s.name for s in PIPELINE if s.name in wanted]:
            try:
                manifests.append(_run_one(run, pipeline, options, plans[name]))
            except KeyboardInterrupt:
                options.console.print(f"[yellow]interrupted[/] in {name}; finished work is kept. Re-run the same command to resume.")
                raise
    return manifests
