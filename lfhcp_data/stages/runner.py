"""Run stages in order, skipping complete ones, under the run lock; and report every stage's state."""

from __future__ import annotations

import errno
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from lfhcp_data.config.pipeline import PipelineConfig
from lfhcp_data.config.run_pipeline import RunPipeline
from lfhcp_data.errors import DiskError, InputError, LfhcpError, StageError
from lfhcp_data.stages.base import Stage, StageContext
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.registry import stages_for
from lfhcp_data.stages.staleness import StaleReasons, stale_reasons
from lfhcp_data.store.artefact import StageState
from lfhcp_data.store.code_identity import CodeIdentity, code_identity
from lfhcp_data.store.hashing import fingerprint
from lfhcp_data.store.lock import RunLock
from lfhcp_data.store.manifest import CodeRecord, StageManifest
from lfhcp_data.store.run import RunDir
from lfhcp_data.version import __version__


@dataclass(frozen=True)
class StagePlan:
    """A stage with the fingerprint the current configuration expects, its state on disk and, when
    stale, why."""

    stage: Stage
    code: CodeIdentity
    config: dict[str, Any]
    inputs: dict[str, str] | None
    fingerprint: str | None
    state: StageState
    manifest: StageManifest | None
    reasons: StaleReasons | None


def plan_stages(
    run: RunDir, pipeline: PipelineConfig, options: RunOptions, stages: Sequence[Stage] | None = None
) -> list[StagePlan]:
    """Expected fingerprints of every stage of ``stages`` (in order; default the package's pipeline
    with the stages of its hallucination method, ``stages_for``), computed from the code, the
    configuration and the inputs (nothing runs)."""
    if stages is None:
        stages = stages_for(pipeline)
    expected: dict[str, str | None] = {}
    plans = []
    for stage in stages:
        ups = {name: fp for name in stage.upstream if (fp := expected.get(name)) is not None}
        table = stage.config(pipeline)
        inputs = None
        if len(ups) == len(stage.upstream):  # every upstream's fingerprint is known
            inputs = stage.input_fingerprints(run, table, ups, options)
        config = table.model_dump(mode="json")
        code = code_identity(type(stage).__module__, stage.code_salt)
        fp = None if inputs is None else fingerprint(stage.name, code.sha256, config, inputs)
        expected[stage.name] = fp
        state, manifest = run.state(stage.name, fp), run.manifest(stage.name)
        reasons = stale_reasons(manifest, code, config, inputs) if state is StageState.STALE else None
        plans.append(StagePlan(stage, code, config, inputs, fp, state, manifest, reasons))
    return plans


def _run_one(
    run: RunDir, pipeline: PipelineConfig, options: RunOptions, plan: StagePlan, lock: RunLock
) -> StageManifest:
    stage, console = plan.stage, options.console
    if plan.state is StageState.COMPLETE and plan.manifest is not None:
        console.print(f"[green]✓[/] {stage.name}: complete ({plan.manifest.fingerprint[:12]}), skipped")
        return plan.manifest
    upstream = {}
    for name in stage.upstream:
        manifest = run.manifest(name)
        if manifest is None:
            raise StageError(
                f"{run.root}: stage {stage.name}: needs '{name}', which is not complete. Fix: run `lfhcp-data generate --run {run.root}`"
            )
        run.check_plain(name)  # a stage reads only plain files of its run: no link out of it, no device
        upstream[name] = manifest
    if plan.fingerprint is None or plan.inputs is None:
        raise StageError(
            f"{run.root}: stage {stage.name}: cannot be fingerprinted until its upstream is complete. Fix: run `lfhcp-data generate --run {run.root}`"
        )
    for name, manifest in upstream.items():
        if manifest.fingerprint != plan.inputs.get(name):
            raise StageError(
                f"{run.root}: stage {stage.name}: its upstream '{name}' is stale for the current configuration. Fix: run `lfhcp-data generate --run {run.root}`"
            )
    verb = "resuming" if plan.state is StageState.PARTIAL else "running"
    console.print(f"[cyan]▶[/] {stage.name}: {verb} ({plan.fingerprint[:12]})")
    start = time.perf_counter()
    out = run.begin(stage.name, plan.fingerprint)
    ctx = StageContext(
        run=run,
        out=out,
        config=stage.config(pipeline),
        upstream=upstream,
        options=options,
        inputs=plan.inputs,
        fingerprint=plan.fingerprint,
        previous=plan.manifest,
    )
    try:
        # a failure is first checked against the folder: a run moved or deleted under the stage is
        # reported as that, not as the input file it made vanish
        result = ctx.guard.run(lambda: stage.run(ctx))
    except InputError:
        run.discard_if_empty(stage.name)  # refused before writing anything: leave no partial folder behind
        raise
    manifest = StageManifest(
        stage=stage.name,
        code=CodeRecord.of(plan.code),
        fingerprint=plan.fingerprint,
        config=plan.config,
        inputs=plan.inputs,
        outputs=run.list_outputs(stage.name, result.hashed),
        rows=result.rows,
        counts=result.counts,
        extra=result.extra,
        wall_time_s=time.perf_counter() - start,
        package_version=__version__,
        created_at=datetime.now(UTC),
    )
    lock.check()  # a URL run whose lease was lost must not commit: another writer may own the run
    run.commit(manifest)
    console.print(
        f"[green]✓[/] {stage.name}: done in {manifest.wall_time_s:.1f} s "
        + " ".join(f"{k}={v}" for k, v in result.rows.items())
    )
    return manifest


def run_stages(
    run: RunDir,
    pipeline: PipelineConfig,
    options: RunOptions,
    names: Sequence[str] | None = None,
    record: RunPipeline | None = None,
    stages: Sequence[Stage] | None = None,
) -> list[StageManifest]:
    """Run the named stages (default: all) of ``stages`` in their order under the run lock.

    ``stages`` defaults to the package's pipeline with the stages of the configuration's
    hallucination method (``stages_for``); a pipeline with a stage of its own passes its
    list (each stage after its upstream; one outside the package overrides ``Stage.config`` when
    its table is not part of PipelineConfig).

    ``record`` (the pipeline's source and overrides) is written to the run's ``pipeline.json``
    first, so later commands on the run default to it. A named stage whose upstream is missing or
    stale is an error telling the user to run ``generate``; ``generate`` itself names every stage,
    so upstream always runs first. The parallel stages share one executor (a Dask cluster starts
    once), closed when the run ends.
    """
    if stages is None:
        stages = stages_for(pipeline)
    known = [s.name for s in stages]
    if len(set(known)) != len(known):
        raise StageError(f"stages: {known}: a name appears twice. Fix: give each stage its own name")
    wanted = list(names) if names is not None else known
    unknown = [n for n in wanted if n not in known]
    if unknown:
        raise StageError(f"stages: {unknown}: unknown. Fix: use some of {known}")
    manifests: list[StageManifest] = []
    current = "run"
    try:
        with (
            RunLock(run.root, wait_s=options.wait_s) as lock,
            options.pool,
        ):  # one executor for the run, opened by the first stage that asks
            if record is not None:
                run.record_pipeline(record)
            # Planned once: fingerprints follow from the configuration, and a stage changes only its own folder.
            plans = {p.stage.name: p for p in plan_stages(run, pipeline, options, stages)}
            for current in [name for name in known if name in wanted]:
                try:
                    manifests.append(_run_one(run, pipeline, options, plans[current], lock))
                except KeyboardInterrupt:
                    options.console.print(
                        f"[yellow]interrupted[/] in {current}; finished work is kept. Re-run the same command to resume."
                    )
                    raise
    except OSError as exc:
        raise disk_error(exc, run, current) from None
    return manifests


#: errno values that mean the file system refused the work (not a bug): what to do about each.
DISK_FIXES = {
    errno.ENOSPC: "free space on that file system (or use another --run), then run the same command: finished work is kept",
    errno.EDQUOT: "free space within your quota (or use another --run), then run the same command: finished work is kept",
    errno.EROFS: "use a --run on a writable file system",
    errno.EACCES: "make the run folder writable for this user, or use another --run",
    errno.EPERM: "make the run folder writable for this user, or use another --run",
    errno.ENOENT: "keep the run folder where it is while a command runs on it, then run the same command again",
}


def disk_error(exc: OSError, run: RunDir, stage: str) -> LfhcpError | OSError:
    """A file system refusal as the house error (naming the file and what to do); any other OSError as it is."""
    if exc.errno not in DISK_FIXES:
        return exc
    return DiskError(exc.filename or str(run.root), stage, exc.strerror or str(exc), DISK_FIXES[exc.errno])
