"""``dataset.json``: the model of a published version's metadata, and its self-checksum.

``dataset.json`` is the root of trust of a version: it names the format, the content fingerprint
(sha256 over the manifest rows of the data files) and the sha256 of ``manifest.parquet``, which in
turn lists every other file's size and sha256. Its own ``checksum`` (sha256 of the canonical JSON of
every other key) catches edits made after publishing.
"""

from __future__ import annotations

import hashlib
import json
from datetime import datetime
from typing import Any

import numpy as np
import pyarrow as pa
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from lfhcp_data.dataset.format import FORMAT_VERSION, SEMVER, STEPS, WINDOW_SPAN_STEPS
from lfhcp_data.store.hashing import canonical_json

SHA256 = r"^[0-9a-f]{64}$"
SPLITS = ("train", "val", "test")


class _Model(BaseModel):
    # Unknown keys are ignored, so a reader of major 1 accepts files from later 1.x writers.
    model_config = ConfigDict(extra="ignore", frozen=True)


class ArrayInfo(_Model):
    """Shape, dtype and storage layout of one array of ``dataset.zarr``."""

    dtype: str = Field(description="numpy dtype name, e.g. uint16.")
    shape: list[int] = Field(description="Full shape; axis 0 = sequence.")
    chunks: list[int] = Field(description="Shape of one chunk (the unit a reader decodes).")
    shards: list[int] = Field(description="Shape of one shard (the unit stored as one file).")


class Counts(_Model):
    """What the dataset holds."""

    sequences: int = Field(ge=0, description="Sequences (rows of every array): windows x samples kept.")
    windows: int = Field(ge=0, description="Distinct windows the sequences come from.")
    scans: int = Field(ge=0, description="Scans: sequences x 47.")
    critical_sequences: int = Field(ge=0, description="Sequences of kind critical.")
    open_space_sequences: int = Field(ge=0, description="Sequences of kind open_space (no obstacles).")
    critical_obstacles: int = Field(ge=0, description="Critical obstacle slots over all sequences.")
    random_obstacles: int = Field(ge=0, description="Random augmentation obstacle slots over all sequences.")


class DcsSubset(_Model):
    """Dataset Coverage Score of one subset of the components r, theta, s, psi (docs/method.md section 8)."""

    components: list[str]
    dcs: float = Field(description="Share of occupied joint bins, percent.")


class DcsCurvePoint(_Model):
    """DCS over all four components when only the first ``samples`` samples per window are kept."""

    samples: int
    dcs: float = Field(description="Percent.")


class DcsSummary(_Model):
    """The coverage stage's result, when the run has one."""

    dcs: float | None = Field(description="DCS over all four components, percent, robot frame, Table I grid.")
    subsets: list[DcsSubset] = Field(description="All 15 non-empty subsets.")
    curve: list[DcsCurvePoint] = Field(default_factory=list, description="DCS against samples per window.")


class SourceRecording(_Model):
    """One odometry recording the dataset was made from (from the ingest stage)."""

    source: str
    sha256: str = Field(description="Content hash of the recording (or 'synthetic').")
    rows: int
    duration_s: float


class StageLineage(_Model):
    """Identity of one stage output the dataset descends from."""

    fingerprint: str = Field(pattern=SHA256)
    code_version: str = Field(
        description="sha256 of the code the stage ran: its modules' sources and the versions of the packages in code_packages (lfhcp-data 0.1.0 wrote a hand-set number here)."
    )
    code_packages: dict[str, str] = Field(
        default_factory=dict,
        description="Third-party distributions whose output reaches the stage's bytes -> version.",
    )
    inputs: dict[str, str] = Field(description="Upstream stage fingerprints or source hashes.")
    package_version: str


class SplitDefaults(_Model):
    """How LfHCPDataset splits by window unless told otherwise (see lfhcp_data.dataset.splits)."""

    fractions: dict[str, float] = Field(default_factory=lambda: {"train": 0.8, "val": 0.1, "test": 0.1})
    seed: int = Field(0, ge=0, description="Seed of the block shuffle.")
    block_steps: int = Field(2490, ge=1, description="Odometry steps per block of windows assigned together.")
    gap_steps: int = Field(
        WINDOW_SPAN_STEPS,
        ge=WINDOW_SPAN_STEPS,
        description="Minimum base-step distance between windows of different splits.",
    )

    @field_validator("fractions")
    @classmethod
    def _fractions(cls, value: dict[str, float]) -> dict[str, float]:
        if (
            set(value) != set(SPLITS)
            or any(v < 0 for v in value.values())
            or abs(sum(value.values()) - 1) > 1e-9
        ):
            raise ValueError("fractions need keys train, val, test, non-negative, summing to 1")
        return value


class DatasetInfo(_Model):
    """Everything ``dataset.json`` says about one published version."""

    format: str = Field(FORMAT_VERSION, description="Format version, lfhcp-dataset/<major>.")
    version: str = Field(description="Dataset version (semver X.Y.Z); immutable once published.")
    fingerprint: str = Field(
        pattern=SHA256, description="sha256 over the manifest rows of dataset.zarr/** and samples.parquet."
    )
    manifest_sha256: str = Field(pattern=SHA256, description="sha256 of manifest.parquet's bytes.")
    package_version: str = Field(description="lfhcp-data version that published it.")
    created_at: datetime = Field(description="UTC time of publishing.")
    command: str = Field(description="The command line that published it.")
    licence: str = Field(description="Licence of the data (SPDX identifier).")
    counts: Counts
    k_slots: int = Field(ge=0, description="Obstacle slots per sequence (K).")
    rows_per_chunk: int = Field(ge=1, description="Sequences per chunk, the same for every array.")
    rows_per_shard: int = Field(ge=1, description="Sequences per shard file, the same for every array.")
    arrays: dict[str, ArrayInfo]
    sources: list[SourceRecording] = Field(description="The odometry recordings, with their hashes.")
    config: dict[str, dict[str, Any]] = Field(description="Every stage's fully resolved configuration.")
    lineage: dict[str, StageLineage] = Field(
        description="Every stage's identity, by stage name, in run order."
    )
    dcs: DcsSummary | None = Field(description="Coverage summary; null when the run has no coverage stage.")
    splits: SplitDefaults = Field(default_factory=SplitDefaults)
    checksum: str = Field("", description="sha256 of the canonical JSON of every other key of dataset.json.")

    @field_validator("version")
    @classmethod
    def _semver(cls, value: str) -> str:
        if not SEMVER.match(value):
            raise ValueError(f"{value!r} is not a semantic version X.Y.Z")
        return value

    @model_validator(mode="after")
    def _arrays_have_n_rows(self) -> DatasetInfo:
        for name, array in self.arrays.items():
            if not array.shape or array.shape[0] != self.counts.sequences:
                raise ValueError(f"arrays.{name}.shape[0] differs from counts.sequences")
        return self

    def to_json(self) -> str:
        """The text of ``dataset.json``, with ``checksum`` computed over everything else."""
        body = self.model_dump(mode="json", exclude={"checksum"})
        return json.dumps({**body, "checksum": json_checksum(body)}, indent=2) + "\n"


def json_checksum(document: dict[str, Any]) -> str:
    """sha256 of the canonical JSON of ``document`` without its ``checksum`` key."""
    body = {k: v for k, v in document.items() if k != "checksum"}
    return hashlib.sha256(canonical_json(body).encode()).hexdigest()


def counts_of(samples: pa.Table) -> Counts:
    """The Counts of a ``samples.parquet`` table (SAMPLES_SCHEMA)."""
    kind = samples.column("kind").to_numpy(zero_copy_only=False)
    return Counts(
        sequences=samples.num_rows,
        windows=len(np.unique(samples.column("window_id").to_numpy())),
        scans=samples.num_rows * STEPS,
        critical_sequences=int((kind == "critical").sum()),
        open_space_sequences=int((kind == "open_space").sum()),
        critical_obstacles=int(samples.column("n_critical").to_numpy().sum()),
        random_obstacles=int(samples.column("n_random").to_numpy().sum()),
    )
