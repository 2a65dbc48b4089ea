"""A run directory: one folder per stage, each complete only once its marker names its fingerprint.

Layout::

    <run>/.lock                  held by the process writing the run (see :mod:`.lock`)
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

from . import atomic
from .hashing import Hashed, hash_files
from .location import StorePath, is_remote, list_files, make_dirs, store_path
from .manifest import OutputFile, StageManifest
from .paths import BUILDING, COMPLETE, MANIFEST, SCRATCH, TMP_PREFIX

MARKERS = frozenset({MANIFEST, COMPLETE, BUILDING})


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

    def stage_dir(self, stage: str) -> StorePath:
        """The folder a stage writes into (and nowhere else)."""
        return self.root / stage

    def manifest(self, stage: str) -> StageManifest | None:
        """The manifest of a complete stage, or None if the stage is not complete."""
        folder = self.stage_dir(stage)
        marker, manifest_path = folder / COMPLETE, folder / MANIFEST
        if not (marker.is_file() and manifest_path.is_file()):
            return None
        manifest = StageManifest.model_validate_json(manifest_path.read_text())
        if marker.read_text().strip() != manifest.fingerprint:
            return None
        return manifest

    def state(self, stage: str, expected: str | None) -> StageState:
        """The stage's state given the fingerprint the current configuration expects (None: unknown)."""
        manifest = self.manifest(stage)
        if manifest is not None:
            return StageState.COMPLETE if manifest.fingerprint == expected else StageState.STALE
        return StageState.PARTIAL if self.stage_dir(stage).exists() else StageState.MISSING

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
