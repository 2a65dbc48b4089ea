"""The pipeline: every stage in execution order. ``generate`` runs them all, ``status`` lists them.

Kept apart from the package's ``__init__`` so that a worker process unpickling one stage's task
function imports only that stage (render and sample workers never import torch).
"""

from __future__ import annotations

from lfhcp_data.stages.base import Stage
from lfhcp_data.stages.coverage.stage import CoverageStage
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
