"""The pipeline's stages, in order. Each reads upstream stage folders and writes only its own."""

from __future__ import annotations

from .base import Stage
from .ingest import IngestStage
from .window import WindowStage

#: Every stage in execution order; ``generate`` runs them all, ``status`` lists them.
PIPELINE: tuple[Stage, ...] = (IngestStage(), WindowStage())
STAGES: dict[str, Stage] = {stage.name: stage for stage in PIPELINE}

__all__ = ["PIPELINE", "STAGES", "Stage"]
