"""The pipeline a run was made with (``<run>/pipeline.json``), and which pipeline a command on that run uses.

A run remembers how it was made: the pipeline's source (a name or a TOML path, as given), every
``--set``, and the resolved configuration. A later command on the run that names no ``--pipeline``
uses that configuration (its ``--set`` go on top of it); one that names a pipeline uses that one,
and the keys where it differs from the record are reported before anything is written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from lfhcp_data.config.pipeline import (
    DEFAULT_PIPELINE,
    Pipeline,
    apply_overrides,
    load_pipeline,
    validate_pipeline,
)

RUN_PIPELINE_FORMAT = "lfhcp-run-pipeline/1"


class RunPipeline(BaseModel):
    """``<run>/pipeline.json``: the pipeline the run's stages were last run with."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: str = Field(RUN_PIPELINE_FORMAT, description="Format of this file.")
    pipeline: str = Field(description="The pipeline's name (quick, paper) or TOML path, as it was given.")
    overrides: list[str] = Field(description="Every --set, in order.")
    config: dict[str, Any] = Field(description="The resolved configuration of every stage.")

    @classmethod
    def of(cls, pipeline: Pipeline) -> RunPipeline:
        """The record of a resolved pipeline."""
        return cls(
            pipeline=pipeline.source,
            overrides=list(pipeline.overrides),
            config=pipeline.config.model_dump(mode="json"),
        )


@dataclass(frozen=True)
class ChosenPipeline:
    """The pipeline a command uses on a run, and the record it is compared with (None: a new run)."""

    pipeline: Pipeline
    recorded: RunPipeline | None

    @property
    def differs(self) -> bool:
        """Whether the chosen configuration is not the one the run was last made with."""
        return self.recorded is not None and self.recorded.config != self.pipeline.config.model_dump(
            mode="json"
        )


def choose_pipeline(
    recorded: RunPipeline | None, record_label: str, pipeline: str | None, overrides: Sequence[str]
) -> ChosenPipeline:
    """The pipeline of a command: ``pipeline`` (a name or path) with ``overrides`` when given; else the
    run's recorded one with ``overrides`` on top; else the default pipeline."""
    if pipeline is not None or recorded is None:
        return ChosenPipeline(load_pipeline(pipeline or DEFAULT_PIPELINE, overrides), recorded)
    base = validate_pipeline(recorded.config, record_label)
    chosen = Pipeline(recorded.pipeline, (*recorded.overrides, *overrides), apply_overrides(base, overrides))
    return ChosenPipeline(chosen, recorded)
