"""An artefact folder: outputs written atomically, then ``manifest.json``, then ``_COMPLETE``, keyed by a fingerprint.

Every stage folder of a run is one, and so is every standalone artefact a command builds (a trained
planner, an evaluation). Layout::

    <folder>/_BUILDING      fingerprint the folder is being built for (resumable partial work)
    <folder>/_KIND          what made it: a stage's name, or a command's (evaluate, train-planner)
    <folder>/_scratch/      work in progress a build may resume (never an output; dropped at commit)
    <folder>/...            the outputs, each written to a temporary name and renamed
    <folder>/manifest.json  the StageManifest
    <folder>/_COMPLETE      the fingerprint again, written last: its presence means "complete"

:func:`build_artefact` is the whole protocol for a command's own folder: skip a complete one,
resume a partial one of the same fingerprint, build, commit. :func:`commit_written` commits a folder
another build wrote on the way (a training's snapshot) as the artefact it is.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from enum import StrEnum
from typing import Any

from pydantic import ValidationError

from lfhcp_data.errors import InputError
from lfhcp_data.layout import BUILDING, COMPLETE, KIND, MANIFEST, MARKERS, SCRATCH, TMP_PREFIX
from lfhcp_data.store import atomic
from lfhcp_data.store.code_identity import CodeIdentity, code_identity
from lfhcp_data.store.hashing import Hashed, fingerprint, hash_files
from lfhcp_data.store.location import StorePath, list_files, make_dirs, refuse_inside_published, store_path
from lfhcp_data.store.manifest import CodeRecord, OutputFile, StageManifest
from lfhcp_data.version import __version__


class StageState(StrEnum):
    """Where a stage folder stands relative to the fingerprint the current configuration asks for."""

    COMPLETE = "complete"  # marker present, fingerprint matches
    STALE = "stale"  # complete, but for another fingerprint (config, code or inputs changed)
    PARTIAL = "partial"  # started, never completed (killed or failed): resumable if same fingerprint
    MISSING = "missing"  # never started


class ArtefactFolder:
    """One artefact folder at ``path`` (a local folder or a URL): its state, its building and its commit."""

    def __init__(self, path: StorePath | str):
        self.path = store_path(path)

    def manifest(self) -> StageManifest | None:
        """The manifest of a complete folder, or None if it is not complete."""
        folder = self.path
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

    def state(self, expected: str | None) -> StageState:
        """The folder's state given the fingerprint the current configuration expects (None: unknown).

        A folder marked complete whose manifest this version cannot read (an older format) is stale.
        """
        manifest = self.manifest()
        if manifest is not None:
            return StageState.COMPLETE if manifest.fingerprint == expected else StageState.STALE
        folder = self.path
        if (folder / COMPLETE).is_file():
            return StageState.STALE
        return StageState.PARTIAL if folder.exists() else StageState.MISSING

    def begin(self, fingerprint: str, kind: str, owned_only: bool = False) -> StorePath:
        """Prepare the folder for building ``fingerprint`` of artefact ``kind`` and return it.

        Partial work for the same fingerprint is kept (the build may resume it); anything else in the
        folder (another fingerprint's outputs, a completed stale build) is removed first. The old
        completion marker goes first, so a crash here never leaves a folder that looks complete.
        With ``owned_only`` (a command's ``--out``), a folder that holds anything but an earlier
        build of the same ``kind`` is refused and nothing in it is touched: files lfhcp-data did
        not write, or another command's or stage's folder. No folder is ever built inside a
        published dataset version, which only ``publish`` writes.
        """
        folder = self.path
        refuse_inside_published(folder)
        building = folder / BUILDING
        same = building.is_file() and building.read_text().strip() == fingerprint
        if owned_only and not same and list_files(folder):
            owner = self.kind()
            if owner is None:
                raise InputError(
                    str(folder),
                    "folder",
                    "exists and holds files lfhcp-data did not write",
                    "give an empty or new folder, or one an earlier run of this command wrote",
                )
            if owner != kind:
                raise InputError(
                    str(folder),
                    "folder",
                    f"holds the output of lfhcp-data {owner}, which lfhcp-data {kind} never replaces",
                    "give another folder: an empty or new one, or one an earlier run of this command wrote",
                )
        if not same and folder.exists():
            atomic.remove(folder / COMPLETE)
            atomic.remove(folder)
        make_dirs(folder)
        atomic.remove(folder / COMPLETE)
        atomic.clean_temporaries(folder)
        if not same:
            atomic.write_text(folder / KIND, kind)
            atomic.write_text(building, fingerprint)
        return folder

    def kind(self) -> str | None:
        """What made this folder: its kind marker, else its manifest's artefact (a folder an older
        release made), None when lfhcp-data made nothing here."""
        marker, manifest = self.path / KIND, self.path / MANIFEST
        try:
            if marker.is_file():
                return marker.read_text().strip() or None
            if manifest.is_file():
                stage = json.loads(manifest.read_text()).get("stage")
                return stage if isinstance(stage, str) else None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
            return None
        return None

    def discard_if_empty(self, keep_folder: bool = False) -> None:
        """Remove a folder that holds nothing but its markers (a build refused before it wrote
        anything), so a refused command leaves no partial artefact behind; with ``keep_folder`` (the
        user made the folder) only the markers go."""
        folder = self.path
        if set(list_files(folder)) <= {BUILDING, KIND}:
            for marker in (BUILDING, KIND) if keep_folder else ():
                atomic.remove(folder / marker)
            if not keep_folder:
                atomic.remove(folder)

    def list_outputs(self, known: Mapping[str, Hashed] | None = None) -> list[OutputFile]:
        """Every file in the stage folder except markers and temporaries, sorted, with size and sha256.

        ``known`` holds files the stage has just hashed itself (render: every shard, hashed by the
        worker that wrote it); one whose size still matches is not read again.
        """
        folder = self.path
        sizes = {
            rel: size
            for rel, size in sorted(list_files(folder).items())
            if rel not in MARKERS
            and rel.split("/")[0] != SCRATCH
            and not any(part.startswith(TMP_PREFIX) for part in rel.split("/"))
        }
        digests = hash_files(folder, sizes, known)
        return [OutputFile(path=rel, bytes=size, sha256=digests[rel]) for rel, size in sizes.items()]

    def commit(self, manifest: StageManifest) -> None:
        """Drop the scratch folder, write the manifest, then the completion marker (last), then drop the building marker."""
        folder = self.path
        atomic.remove(folder / SCRATCH)
        atomic.write_text(folder / MANIFEST, manifest.model_dump_json(indent=2) + "\n")
        atomic.write_text(folder / COMPLETE, manifest.fingerprint + "\n")
        atomic.remove(folder / BUILDING)


@dataclass
class Built:
    """What a build reports for its manifest besides its files."""

    rows: dict[str, int] = field(default_factory=dict)
    counts: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)


def build_artefact(
    path: StorePath | str,
    name: str,
    module: str,
    config: Mapping[str, Any],
    inputs: Mapping[str, str],
    build: Callable[[StorePath], Built],
) -> tuple[StageManifest, bool]:
    """Build the artefact ``name`` at ``path`` unless it is complete for this fingerprint.

    The fingerprint covers the code of ``module`` (and everything it imports), ``config`` (JSON) and
    ``inputs`` (name -> fingerprint of what the build reads). A complete folder of that fingerprint
    is returned as it is (``False``: nothing built); a partial one is resumed (``build`` finds its own
    work in the folder); a folder lfhcp-data did not write is refused, never deleted. Returns the
    manifest and whether this call built it.
    """
    code = code_identity(module)
    expected = fingerprint(name, code.sha256, dict(config), dict(inputs))
    folder = ArtefactFolder(path)
    done = folder.manifest()
    if done is not None and done.fingerprint == expected:
        return done, False
    start = time.perf_counter()
    existed = folder.path.exists()
    out = folder.begin(expected, name, owned_only=True)
    try:
        built = build(out)
    except BaseException:
        folder.discard_if_empty(
            keep_folder=existed
        )  # a build refused before writing anything leaves nothing behind
        raise
    manifest = _manifest(folder, name, code, expected, config, inputs, built, time.perf_counter() - start)
    folder.commit(manifest)
    return manifest, True


def commit_written(
    path: StorePath | str,
    name: str,
    module: str,
    config: Mapping[str, Any],
    inputs: Mapping[str, str],
    built: Built,
    wall_time_s: float,
) -> StageManifest:
    """Mark a folder another build wrote as a by-product (a training's snapshot) complete as the
    artefact ``name`` of this fingerprint: the manifest and marker :func:`build_artefact` would have
    committed had it built the folder with this ``config``, over the files in it now."""
    code = code_identity(module)
    folder = ArtefactFolder(path)
    manifest = _manifest(
        folder,
        name,
        code,
        fingerprint(name, code.sha256, dict(config), dict(inputs)),
        config,
        inputs,
        built,
        wall_time_s,
    )
    atomic.write_text(folder.path / KIND, name)
    folder.commit(manifest)
    return manifest


def _manifest(
    folder: ArtefactFolder,
    name: str,
    code: CodeIdentity,
    expected: str,
    config: Mapping[str, Any],
    inputs: Mapping[str, str],
    built: Built,
    wall_time_s: float,
) -> StageManifest:
    """The manifest of a built folder: its files now, with their sizes and sha256."""
    return StageManifest(
        stage=name,
        code=CodeRecord.of(code),
        fingerprint=expected,
        config=dict(config),
        inputs=dict(inputs),
        outputs=folder.list_outputs(),
        rows=built.rows,
        counts=built.counts,
        extra=built.extra,
        wall_time_s=wall_time_s,
        package_version=__version__,
        created_at=datetime.now(UTC),
    )
