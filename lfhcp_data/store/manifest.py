"""The manifest every stage writes: what ran, with what, from what, producing which bytes."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

MANIFEST_FORMAT = "lfhcp-stage-manifest/1"


class OutputFile(BaseModel):
    """One file a stage produced, relative to the stage folder."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    path: str = Field(description="Path relative to the stage folder, POSIX separators.")
    bytes: int = Field(ge=0, description="Size in bytes.")
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$", description="Hex sha256 of the file's bytes.")


class StageManifest(BaseModel):
    """The record of one completed stage, stored as ``<run>/<stage>/manifest.json``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: str = Field(default=MANIFEST_FORMAT, description="Manifest format version.")
    stage: str = Field(description="Stage name, also the name of its folder in the run.")
    code_version: str = Field(description="Version of the stage's code; bumped when its output changes.")
    fingerprint: str = Field(
        pattern=r"^[0-9a-f]{64}$",
        description="sha256 of (stage, code_version, config, inputs): the output's identity.",
    )
    config: dict[str, Any] = Field(description="The stage's fully resolved configuration.")
    inputs: dict[str, str] = Field(
        description="Fingerprints of what the stage read: upstream stages, or source files' sha256."
    )
    outputs: list[OutputFile] = Field(description="Every file the stage wrote, with size and sha256.")
    rows: dict[str, int] = Field(default_factory=dict, description="Row counts of the main outputs.")
    counts: dict[str, float] = Field(
        default_factory=dict, description="Stage statistics: accepted, dropped per reason, timings."
    )
    extra: dict[str, Any] = Field(default_factory=dict, description="Stage-specific provenance.")
    wall_time_s: float = Field(ge=0, description="Wall-clock time of the stage run, s.")
    package_version: str = Field(description="lfhcp-data version that wrote this stage.")
    created_at: datetime = Field(description="UTC time the stage completed.")
