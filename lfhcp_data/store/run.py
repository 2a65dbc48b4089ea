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
from os import PathLike
from typing import Any

from pydantic import ValidationError

from lfhcp_data.config.run_pipeline import RunPipeline
from lfhcp_data.errors import InputError
from lfhcp_data.layout import MARKERS, RUN_PIPELINE
from lfhcp_data.store import atomic
from lfhcp_data.store.artefact import ArtefactFolder, StageState
from lfhcp_data.store.hashing import Hashed
from lfhcp_data.store.location import StorePath, is_remote, list_files, make_dirs, store_path
from lfhcp_data.store.manifest import OutputFile, StageManifest


class RunDir:
    """The artefact store of one run, rooted at ``root`` (a folder or URL; ``storage_options`` go to fsspec)."""

    def __init__(
        self, root: str | PathLike[str] | StorePath, storage_options: Mapping[str, Any] | None = None
    ):
        root = store_path(root, storage_options)
        # Absolute on disk: the paths a stage derives from it go into tasks that run on other machines.
        self.root = root if is_remote(root) else root.absolute()

    def exists(self) -> bool:
        """Whether a run is here: the folder holds its pipeline record, or a folder some stage began."""
        try:
            if not self.root.is_dir():
                return False
            return (self.root / RUN_PIPELINE).exists() or any(
                child.is_dir() and any((child / marker).exists() for marker in MARKERS)
                for child in self.root.iterdir()
            )
        except OSError:
            return False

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
            raise InputError(
                str(path),
                ".".join(str(p) for p in err["loc"]) or "json",
                err["msg"],
                "delete it; the next generate writes it again from its --pipeline and --set",
            ) from None

    def record_pipeline(self, record: RunPipeline) -> None:
        """Write ``pipeline.json`` (atomically), unless it already holds exactly this record."""
        if self.pipeline_record() != record:
            make_dirs(self.root)
            atomic.write_text(self.root / RUN_PIPELINE, record.model_dump_json(indent=2) + "\n")

    def stage_dir(self, stage: str) -> StorePath:
        """The folder a stage writes into (and nowhere else)."""
        return self.root / stage

    def folder(self, stage: str) -> ArtefactFolder:
        """The stage's folder as an artefact folder (its markers, manifest and outputs)."""
        return ArtefactFolder(self.stage_dir(stage))

    def manifest(self, stage: str) -> StageManifest | None:
        """The manifest of a complete stage, or None if the stage is not complete."""
        return self.folder(stage).manifest()

    def state(self, stage: str, expected: str | None) -> StageState:
        """The stage's state given the fingerprint the current configuration expects (None: unknown)."""
        return self.folder(stage).state(expected)

    def begin(self, stage: str, fingerprint: str) -> StorePath:
        """Prepare the stage folder for building ``fingerprint`` and return it (see ArtefactFolder.begin)."""
        return self.folder(stage).begin(fingerprint, stage)

    def check_plain(self, stage: str) -> None:
        """Refuse a stage folder holding a symbolic link or a special file (InputError naming it)."""
        list_files(self.stage_dir(stage))

    def discard_if_empty(self, stage: str) -> None:
        """Remove a stage folder that holds nothing but its building marker (see ArtefactFolder)."""
        self.folder(stage).discard_if_empty()

    def list_outputs(self, stage: str, known: Mapping[str, Hashed] | None = None) -> list[OutputFile]:
        """Every output of the stage folder with size and sha256 (see ArtefactFolder.list_outputs)."""
        return self.folder(stage).list_outputs(known)

    def commit(self, manifest: StageManifest) -> None:
        """Write the stage's manifest and completion marker (see ArtefactFolder.commit)."""
        self.folder(manifest.stage).commit(manifest)
