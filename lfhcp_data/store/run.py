"""A run directory: one folder per stage, each complete only once its marker names its fingerprint.

Layout::

    <run>/.lock                  held by the process writing the run (see :mod:`.lock`)
    <run>/pipeline.json          the pipeline the run was last made with (RunPipeline)
    <run>/<stage>/_BUILDING      fingerprint the folder is being built for (resumable partial work)
    <run>/<stage>/_scratch/      work in progress a stage may resume (never an output; dropped at commit)
    <run>/<stage>/...            the stage's outputs, each written to a temporary name and renamed
    <run>/<stage>/manifest.json  the StageManifest
    <run>/<stage>/_COMPLETE      the fingerprint again, written last: its presence means "complete"

``<run>`` is a local folder or any fsspec URL (:mod:`.location`), e.g. an S3 prefix that every
Dask worker can write its shards to.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum
from os import PathLike
from typing import Any

from pydantic import ValidationError

from ..config.run_pipeline import RunPipeline
from ..errors import InputError
from ..layout import BUILDING, COMPLETE, MANIFEST, MARKERS, RUN_PIPELINE, SCRATCH, TMP_PREFIX
from . import atomic
from .hashing import Hashed, hash_files
from .location import StorePath, is_remote, list_files, make_dirs, store_path
from .manifest import OutputFile, StageManifest


class StageState(StrEnum):
    """Where a stage folder stands relative to the fingerprint the current configuration asks for."""

    COMPLETE = "complete"  # marker present, fingerprint matches
    STALE = "stale"  # complete, but for another fingerprint (config, code or inputs changed)
    PARTIAL = "partial"  # started, never completed (killed or failed): resumable if same fingerprint
    MISSING = "missing"  # never started


class RunDir:
    """The artefact store of one run, rooted at ``root`` (a folder or URL; ``storage_options`` go to fsspec)."""

    def __init__(self, root: str | PathLike[str] | StorePath, storage_options: Mapping[str, Any] | None = None):
        root = store_path(root, storage_options)
        # Absolute on disk: the paths a stage derives from it go into tasks that run on other machines.
        self.root = root if is_remote(root) else root.absolute()

    def pipeline_record(self) -> RunPipeline | None:
        """The pipeline the run was last made with (``pipeline.json``), None for a run without one."""
        path = self.root / RUN_PIPELINE
        try:
            text = path.read_text()
        except (FileNotFoundError, NotADirectoryError):
            return None
        try:
            return RunPipeline.model_validate_json(text)
        except ValidationError as exc:
            err = exc.errors()[0]
            raise InputError(str(path), ".".join(str(p) for p in err["loc"]) or "json", err["msg"],
                             "delete it; the next generate writes it again from its --pipeline and --set") from None

    def record_pipeline(self, record: RunPipeline) -> None:
        """Write ``pipeline.json`` (atomically), unless it already holds exactly this record."""
        if self.pipeline_record() != record:
            make_dirs(self.root)
            atomic.write_text(self.root / RUN_PIPELINE, record.model_dump_json(indent=2) + "\n")

    def stage_dir(self, stage: str) -> StorePath:
        """The folder a stage writes into (and nowhere else)."""
        return self.root / stage

    def manifest(self, stage: str) -> StageManifest | None:
        """The manifest of a complete stage, or None if the stage is not complete."""
        folder = self.stage_dir(stage)
        marker, manifest_path = folder / COMPLETE, folder / MANIFEST
        if not (marker.is_file() and manifest_path.is_file()):
            return None
        try:
            manifest = StageManifest.model_validate_json(manifest_path.read_text())
        except ValidationError:  # another manifest format (an older lfhcp-data): stale, never reused
            return None
        if marker.read_text().strip() != manifest.fingerprint:
            return None
        return manifest

    def state(self, stage: str, expected: str | None) -> StageState:
        """The stage's state given the fingerprint the current configuration expects (None: unknown).

        A folder marked complete whose manifest this version cannot read (an older format) is stale.
        """
        manifest = self.manifest(stage)
        if manifest is not None:
            return StageState.COMPLETE if manifest.fingerprint == expected else StageState.STALE
        folder = self.stage_dir(stage)
        if (folder / COMPLETE).is_file():
            return StageState.STALE
        return StageState.PARTIAL if folder.exists() else StageState.MISSING

    def begin(self, stage: str, fingerprint: str) -> StorePath:
        """Prepare the stage folder for building ``fingerprint`` and return it.

        Partial work for the same fingerprint is kept (the stage may resume it); anything else in the
        folder (another fingerprint's outputs, a completed stale run) is removed first. The old
        completion marker goes first, so a crash here never leaves a folder that looks complete.
        """
        folder = self.stage_dir(stage)
        building = folder / BUILDING
        same = building.is_file() and building.read_text().strip() == fingerprint
        if not same and folder.exists():
            atomic.remove(folder / COMPLETE)
            atomic.remove(folder)
        make_dirs(folder)
        atomic.remove(folder / COMPLETE)
        atomic.clean_temporaries(folder)
        if not same:
            atomic.write_text(building, fingerprint)
        return folder

    def check_plain(self, stage: str) -> None:
        """Refuse a stage folder holding a symbolic link or a special file (InputError naming it)."""
        list_files(self.stage_dir(stage))

    def discard_if_empty(self, stage: str) -> None:
        """Remove a stage folder that holds nothing but its building marker (a stage refused before it
        wrote anything), so a refused command leaves no partial stage behind."""
        folder = self.stage_dir(stage)
        if set(list_files(folder)) <= {BUILDING}:
            atomic.remove(folder)

    def list_outputs(self, stage: str, known: Mapping[str, Hashed] | None = None) -> list[OutputFile]:
        """Every file in the stage folder except markers and temporaries, sorted, with size and sha256.

        ``known`` holds files the stage has just hashed itself (render: every shard, hashed by the
        worker that wrote it); one whose size still matches is not read again.
        """
        folder = self.stage_dir(stage)
        sizes = {rel: size for rel, size in sorted(list_files(folder).items())
                 if rel not in MARKERS and rel.split("/")[0] != SCRATCH and not any(part.startswith(TMP_PREFIX) for part in rel.split("/"))}
        digests = hash_files(folder, sizes, known)
        return [OutputFile(path=rel, bytes=size, sha256=digests[rel]) for rel, size in sizes.items()]

    def commit(self, manifest: StageManifest) -> None:
        """Drop the scratch folder, write the manifest, then the completion marker (last), then drop the building marker."""
        folder = self.stage_dir(manifest.stage)
        atomic.remove(folder / SCRATCH)
        atomic.write_text(folder / MANIFEST, manifest.model_dump_json(indent=2) + "\n")
        atomic.write_text(folder / COMPLETE, manifest.fingerprint + "\n")
        atomic.remove(folder / BUILDING)
