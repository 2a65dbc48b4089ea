"""``hallucinate.method``: lfh-cp by default with the dump (hence the fingerprint) it had before methods
existed, dyna-lflh as its own configuration and stages, an unknown method refused."""

from __future__ import annotations

import pytest

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.config.pipeline import load_pipeline, pipeline_names
from lfhcp_data.errors import InputError
from lfhcp_data.stages.registry import PIPELINE, stages_for
from lfhcp_data.store.code_identity import reachable


@pytest.mark.parametrize("name", ["paper", "public", "quick", "diverse"])
def test_an_lfh_cp_pipeline_dumps_no_method_and_runs_the_lfh_cp_stages(name):
    config = load_pipeline(name).config
    assert type(config.hallucinate) is HallucinateConfig
    assert "method" not in config.hallucinate.model_dump(mode="json")
    assert stages_for(config) == PIPELINE
    explicit = load_pipeline(name, ["hallucinate.method=lfh-cp"]).config
    assert explicit.hallucinate.model_dump(mode="json") == config.hallucinate.model_dump(mode="json")


def test_no_lfh_cp_stage_reaches_the_dyna_lflh_code_but_ingest_its_configuration():
    for stage in PIPELINE:
        modules = reachable(type(stage).__module__)[0]
        dyna = {m for m in modules if "dyna_lflh" in m}
        # ingest reaches the whole PipelineConfig (store.run -> config.run_pipeline -> config.pipeline),
        # so any configuration module added to it, this one too, changes ingest's code identity
        assert dyna == ({"lfhcp_data.config.dyna_lflh"} if stage.name == "ingest" else set()), stage.name


def test_the_dyna_lflh_pipeline_has_its_configuration_and_stages():
    assert "dyna-lflh" in pipeline_names()
    config = load_pipeline("dyna-lflh").config
    assert isinstance(config.hallucinate, DynaLfLHConfig)
    dumped = config.model_dump(mode="json")["hallucinate"]
    assert dumped["method"] == "dyna-lflh" and dumped["n_obstacles"] == 3 and dumped["t0_index"] == 1
    stages = {s.name: type(s).__module__ for s in stages_for(config)}
    assert stages["hallucinate"] == "lfhcp_data.stages.dyna_lflh.hallucinate"
    assert stages["filter"] == "lfhcp_data.stages.dyna_lflh.filter"
    assert stages["sample"] == "lfhcp_data.stages.dyna_lflh.sample"
    assert stages["render"] == "lfhcp_data.stages.render"
    # a --set of a dyna-only key survives the round trip through the dump
    again = load_pipeline("dyna-lflh", ["hallucinate.velocity_prior_weight=0.5"]).config
    assert isinstance(again.hallucinate, DynaLfLHConfig) and again.hallucinate.velocity_prior_weight == 0.5


def test_an_unknown_method_or_a_dyna_key_without_the_method_is_refused():
    with pytest.raises(InputError, match="unknown method 'lflh'"):
        load_pipeline("paper", ["hallucinate.method=lflh"])
    with pytest.raises(InputError, match="hallucinate.t0_index: unknown key"):
        load_pipeline("paper", ["hallucinate.t0_index=1"])
