"""A run remembers its pipeline: which configuration a later command on the run uses."""

from __future__ import annotations

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.config.run_pipeline import RunPipeline, choose_pipeline

PAPER_SMALL = ("window.stride=8", "sample.samples_per_window=3")


def test_a_new_run_uses_the_named_pipeline_or_the_default():
    chosen = choose_pipeline(None, "run/pipeline.json", None, ())
    assert chosen.pipeline.source == "quick" and chosen.recorded is None and not chosen.differs
    assert (
        choose_pipeline(None, "x", "paper", PAPER_SMALL).pipeline.config
        == load_pipeline("paper", PAPER_SMALL).config
    )


def test_a_run_without_pipeline_uses_its_record_and_sets_go_on_top():
    record = RunPipeline.of(load_pipeline("paper", PAPER_SMALL))
    same = choose_pipeline(record, "x", None, ())
    assert same.pipeline.config == load_pipeline("paper", PAPER_SMALL).config and not same.differs
    assert same.pipeline.source == "paper" and same.pipeline.overrides == PAPER_SMALL
    more = choose_pipeline(record, "x", None, ("sample.samples_per_window=7",))
    assert more.differs and more.pipeline.config.sample.samples_per_window == 7
    assert (
        more.pipeline.config.window.stride == 8 and more.pipeline.config.hallucinate.phase1_epochs == 1000
    )  # still paper's
    assert more.pipeline.overrides == (*PAPER_SMALL, "sample.samples_per_window=7")


def test_an_explicit_pipeline_that_differs_from_the_record_says_so():
    record = RunPipeline.of(load_pipeline("paper"))
    chosen = choose_pipeline(record, "x", "quick", ())
    assert chosen.differs and chosen.pipeline.source == "quick"
    assert not choose_pipeline(record, "x", "paper", ()).differs


def test_the_record_round_trips_through_json():
    record = RunPipeline.of(load_pipeline("paper", PAPER_SMALL))
    assert RunPipeline.model_validate_json(record.model_dump_json()) == record
