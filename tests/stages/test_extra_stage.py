"""A pipeline with a stage of its own runs from Python: ``run_stages`` takes the stage list."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from lfhcp_data.config.base import StrictModel
from lfhcp_data.config.pipeline import PipelineConfig, load_pipeline
from lfhcp_data.errors import StageError
from lfhcp_data.layout import RENDER, SAMPLES_FILE
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.registry import PIPELINE
from lfhcp_data.stages.runner import plan_stages, run_stages
from lfhcp_data.store import atomic
from lfhcp_data.store.run import RunDir
from tests.runs import TINY


class KindsConfig(StrictModel):
    """The extra stage's own table (not part of PipelineConfig)."""

    label: str = "kinds"


class KindsStage(Stage[KindsConfig]):
    """Counts the rendered sequences of each kind into ``kinds.json``."""

    name = "kinds"
    upstream = (RENDER,)

    def __init__(self, config: KindsConfig | None = None):
        self.table = config or KindsConfig()

    def config(self, pipeline: PipelineConfig) -> KindsConfig:
        return self.table

    def run(self, ctx: StageContext[KindsConfig]) -> StageResult:
        kinds = pq.read_table(ctx.upstream_dir(RENDER) / SAMPLES_FILE, columns=["kind"]).column(0).to_pylist()
        counts = {kind: kinds.count(kind) for kind in sorted(set(kinds))}
        atomic.write_text(ctx.out / "kinds.json", json.dumps({ctx.config.label: counts}))
        return StageResult(rows={"kinds": len(counts)})


@pytest.mark.integration
def test_an_extra_stage_runs_after_the_pipeline_is_a_noop_again_and_reruns_when_its_table_changes(tiny_run):
    overrides = [arg.removeprefix("--set=") for arg in TINY if arg != "--set"]
    run, pipeline = RunDir(tiny_run), load_pipeline("quick", overrides).config
    options = RunOptions(workers=1)
    stages = (*PIPELINE, KindsStage())
    first = run_stages(run, pipeline, options, stages=stages)
    assert [m.stage for m in first] == [s.name for s in stages]
    counts = json.loads((tiny_run / "kinds" / "kinds.json").read_text())["kinds"]
    assert sum(counts.values()) == pq.read_metadata(tiny_run / RENDER / SAMPLES_FILE).num_rows
    states = {p.stage.name: p.state.value for p in plan_stages(run, pipeline, options, stages)}
    assert set(states.values()) == {"complete"}
    relabelled = (*PIPELINE, KindsStage(KindsConfig(label="by kind")))
    assert {p.stage.name: p.state.value for p in plan_stages(run, pipeline, options, relabelled)}[
        "kinds"
    ] == "stale"
    run_stages(run, pipeline, options, ["kinds"], stages=relabelled)
    assert "by kind" in json.loads((tiny_run / "kinds" / "kinds.json").read_text())


def test_a_stage_list_with_a_name_twice_is_refused(tmp_path):
    with pytest.raises(StageError, match="a name appears twice"):
        run_stages(RunDir(tmp_path / "run"), PipelineConfig(), RunOptions(), stages=(*PIPELINE, PIPELINE[0]))
