"""The manifest every stage writes: what ran, with what, from what, producing which bytes."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from lfhcp_data.store.code_identity import CodeIdentity

MANIFEST_FORMAT = "lfhcp-stage-manifest/2"


class CodeRecord(BaseModel):
    """The code that produced a stage's outputs (:class:`lfhcp_data.store.code_identity.CodeIdentity`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sha256: str = Field(
        pattern=r"^[0-9a-f]{64}$", description="sha256 over modules, packages and salt: the code's identity."
    )
    modules: dict[str, str] = Field(
        description="Every lfhcp_data module the stage reaches through imports -> sha256 of its source."
    )
    packages: dict[str, str] = Field(
        description="Third-party distributions whose output reaches the bytes -> version."
    )
    salt: str = Field("", description="Optional hand-set extra, never the only guard.")

    @classmethod
    def of(cls, code: CodeIdentity) -> CodeRecord:
        """The record of a computed code identity."""
        return cls(sha256=code.sha256, modules=code.modules, packages=code.packages, salt=code.salt)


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
    code: CodeRecord = Field(description="The code that ran: its sources' hashes and the packages' versions.")
    fingerprint: str = Field(
        pattern=r"^[0-9a-f]{64}$",
        description="sha256 of (stage, code sha256, config, inputs): the output's identity.",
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
