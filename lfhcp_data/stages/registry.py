"""The pipeline: every stage in execution order. ``generate`` runs them all, ``status`` lists them.

Kept apart from the package's ``__init__`` so that a worker process unpickling one stage's task
function imports only that stage (render and sample workers never import torch).
"""

from __future__ import annotations

from .base import Stage
from .coverage.stage import CoverageStage
from .filter import FilterStage
from .hallucinate import HallucinateStage
from .ingest import IngestStage
from .render import RenderStage
from .report import ReportStage
from .sample import SampleStage
from .window import WindowStage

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
