"""The pipeline: every stage in execution order. ``generate`` runs them all, ``status`` lists them.

Kept apart from the package's ``__init__`` so that a worker process unpickling one stage's task
function imports only that stage (render and sample workers never import torch).
"""

from __future__ import annotations

from lfhcp_data.config.dyna_lflh import DYNA_LFLH, LFH_CP, DynaLfLHConfig
from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.config.pipeline import PipelineConfig
from lfhcp_data.stages.base import Stage
from lfhcp_data.stages.coverage.stage import CoverageStage
from lfhcp_data.stages.dyna_lflh.filter import MotionFilterStage
from lfhcp_data.stages.dyna_lflh.hallucinate import MotionHallucinateStage
from lfhcp_data.stages.dyna_lflh.sample import MotionSampleStage
from lfhcp_data.stages.filter import FilterStage
from lfhcp_data.stages.hallucinate import HallucinateStage
from lfhcp_data.stages.ingest import IngestStage
from lfhcp_data.stages.render import RenderStage
from lfhcp_data.stages.report import ReportStage
from lfhcp_data.stages.sample import SampleStage
from lfhcp_data.stages.window import WindowStage

PIPELINE: tuple[Stage, ...] = (
    IngestStage(),
    WindowStage(),
    HallucinateStage(),
    FilterStage(),
    SampleStage(),
    RenderStage(),
    CoverageStage(),
    ReportStage(),
)

#: The stages each hallucination method (``hallucinate.method``) puts in place of LfH-CP's of the
#: same name; a method registers here. LfH-CP replaces none: its stages are PIPELINE's.
METHOD_STAGES: dict[str, tuple[Stage, ...]] = {
    LFH_CP: (),
    DYNA_LFLH: (MotionHallucinateStage(), MotionFilterStage(), MotionSampleStage()),
}


def stages_for(pipeline: PipelineConfig) -> tuple[Stage, ...]:
    """PIPELINE with the stages of the pipeline's hallucination method in place of LfH-CP's."""
    replacing = {stage.name: stage for stage in METHOD_STAGES[method_of(pipeline.hallucinate)]}
    return tuple(replacing.get(stage.name, stage) for stage in PIPELINE)


def method_of(config: HallucinateConfig) -> str:
    """The hallucination method of a ``[hallucinate]`` table: its ``method`` key, lfh-cp without one."""
    return config.method if isinstance(config, DynaLfLHConfig) else LFH_CP
