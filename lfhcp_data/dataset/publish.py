"""``publish``: copy a run's render output to ``<DEST>/<version>/`` as an immutable, verifiable version.

DEST is a local folder or any fsspec URL; version X.Y.Z goes to ``<DEST>/X.Y.Z/`` (so versions sit
side by side and a consumer names exactly one). Order of writing: the data files (already checked
against the render folder's manifest), ``README.md``, ``report.html``, ``manifest.parquet``, and
``dataset.json`` last, so a version without dataset.json is never a dataset (readers refuse it).

Immutability: if ``dataset.json`` already exists there, the same content fingerprint makes the
publish a no-op and any other fingerprint is refused. Before it writes anything, a publish leaves
a claim (``.lfhcp-publish.json``: the fingerprint and every file it will write) in the version
folder; a non-empty folder is accepted only as the interrupted publish such a claim describes, and
then only the files it lists are resumed (kept when whole) or replaced: a file this package did not
write is never deleted. An empty dataset is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import sys
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from pydantic import ValidationError
from rich.console import Console

from lfhcp_data.dataset.card import render_card
from lfhcp_data.dataset.files import FileRow, data_rows, manifest_bytes, parse_manifest
from lfhcp_data.dataset.folder import DatasetFolder
from lfhcp_data.dataset.format import SEMVER
from lfhcp_data.dataset.info import (
    DatasetInfo,
    DcsSummary,
    SourceRecording,
    SplitDefaults,
    StageLineage,
    counts_of,
)
from lfhcp_data.dataset.reader import MAX_INFO_BYTES, Dataset, array_infos, json_object, parse_info
from lfhcp_data.dataset.verify import verify_dataset
from lfhcp_data.errors import InputError, LfhcpError, StageError
from lfhcp_data.layout import (
    COVERAGE,
    COVERAGE_DOCUMENT,
    DATASET_JSON,
    DATASET_ZARR,
    INGEST,
    MANIFEST_FILE,
    PUBLISH_CLAIM,
    README_FILE,
    RENDER,
    REPORT,
    REPORT_FILE,
    REPORT_PAGE,
    SAMPLES_FILE,
    TMP_PREFIX,
    VERSION_FOLDER,
)
from lfhcp_data.progress import progress_bar
from lfhcp_data.store import atomic
from lfhcp_data.store.arrays import open_group
from lfhcp_data.store.hashing import files_digest, sha256_file
from lfhcp_data.store.location import StorePath, configure_storage, is_remote, make_dirs, store_path
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir
from lfhcp_data.store.tables import read_parquet
from lfhcp_data.version import __version__

DEFAULT_LICENCE = "CC-BY-4.0"
#: The version a run's unpublished render output reads as (run_dataset): a pre-release of 0.0.0.
RUN_VERSION = "0.0.0-run"


@dataclass(frozen=True)
class PublishResult:
    """Where a version went and whether this call wrote it ("published") or found it ("unchanged")."""

    url: str
    status: str
    info: DatasetInfo


def publish_run(
    run: RunDir | str,
    dest: str,
    version: str,
    *,
    licence: str | None = None,
    splits: SplitDefaults | None = None,
    command: str | None = None,
    storage_options: dict[str, Any] | None = None,
    console: Console | None = None,
) -> PublishResult:
    """Publish the complete render stage of ``run`` as ``<dest>/<version>/`` (see the module notes)."""
    console = console or Console(stderr=True, quiet=True)
    if not SEMVER.match(version):
        raise InputError(
            "--version", "version", f"{version!r} is not a semantic version", "give X.Y.Z, e.g. 1.0.0"
        )
    store = run if isinstance(run, RunDir) else RunDir(run)
    render_dir = store.stage_dir(RENDER)
    manifests = _stage_manifests(store)
    if RENDER not in manifests:
        raise StageError(
            f"{render_dir}: stage: render is not complete. Fix: run `lfhcp-data generate --run {store.root}` first"
        )
    data = data_rows(
        parse_manifest(read_parquet(render_dir / MANIFEST_FILE), str(render_dir / MANIFEST_FILE))
    )

    url = VERSION_FOLDER.format(dest=str(dest).rstrip("/"), version=version)
    info = _describe(
        manifests,
        store,
        render_dir,
        data,
        version,
        licence,
        splits or SplitDefaults(),
        command or shlex.join(sys.argv),
    )
    card = render_card(info, url).encode()
    report = store.stage_dir(REPORT) / REPORT_PAGE
    report_row = _report_row(manifests.get(REPORT), report)
    listed = data + [FileRow(README_FILE, len(card), _sha(card))] + ([report_row] if report_row else [])
    manifest = manifest_bytes(listed)
    info = info.model_copy(update={"manifest_sha256": _sha(manifest)})

    if info.counts.sequences == 0:
        raise InputError(
            str(render_dir / SAMPLES_FILE),
            "rows",
            "the run rendered no sequences, so there is nothing to publish",
            "check the run's filter and sample counts (lfhcp-data status, the report) and generate again",
        )
    configure_storage(url, storage_options or {})
    target = store_path(url)
    existing = DatasetFolder(url).files
    if (old := _published(target, existing, url, info)) is not None:
        return PublishResult(url, "unchanged", old)
    check = verify_dataset(str(render_dir), console=console)
    if not check.ok:
        listing = "; ".join(f"{p.file}: {p.problem}" for p in check.problems[:5])
        raise LfhcpError(
            f"{render_dir}: manifest.parquet: the render output does not match it ({listing}). Fix: delete {render_dir} and run render again"
        )
    ours = [r.path for r in listed] + [MANIFEST_FILE, DATASET_JSON]
    _claim(target, existing, url, info.fingerprint, ours)
    copies = [(render_dir / r.path, r) for r in data] + ([(report, report_row)] if report_row else [])
    _upload(target, [(source, row) for source, row in copies if existing.get(row.path) != row.bytes], console)
    atomic.write_bytes(target / README_FILE, card)
    atomic.write_bytes(target / MANIFEST_FILE, manifest)
    _check_sizes(target, url, listed)
    text = info.to_json()
    atomic.write_bytes(target / DATASET_JSON, text.encode())
    atomic.remove(target / PUBLISH_CLAIM)
    return PublishResult(url, "published", DatasetInfo.model_validate_json(text))


def run_dataset(run: RunDir | str) -> Dataset:
    """The complete render output of ``run`` opened as a dataset, described as ``publish_run`` would
    describe it (the same content fingerprint, version ``0.0.0-run``), without copying anything."""
    store = run if isinstance(run, RunDir) else RunDir(run)
    render_dir = store.stage_dir(RENDER)
    manifests = _stage_manifests(store)
    if RENDER not in manifests:
        raise StageError(
            f"{render_dir}: stage: render is not complete. Fix: run `lfhcp-data generate --run {store.root}` first"
        )
    store.check_plain(RENDER)
    data = data_rows(
        parse_manifest(read_parquet(render_dir / MANIFEST_FILE), str(render_dir / MANIFEST_FILE))
    )
    info = _describe(
        manifests, store, render_dir, data, RUN_VERSION, None, SplitDefaults(), shlex.join(sys.argv)
    )
    url = str(render_dir) if is_remote(render_dir) else str(render_dir.absolute())
    return Dataset(url, info, DatasetFolder(url))


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _stage_manifests(store: RunDir) -> dict[str, StageManifest]:
    """The manifest of every complete stage of the run, by stage name."""
    try:
        folders = [p.name for p in store.root.iterdir() if p.is_dir()]
    except FileNotFoundError:
        return {}
    return {m.stage: m for name in folders if (m := store.manifest(name)) is not None}


def _report_row(manifest: StageManifest | None, report: StorePath) -> FileRow | None:
    """``report.html``'s manifest row if the report stage is complete: its sha256 as the stage
    recorded it while the size still matches (else hashed again), None without a report."""
    if manifest is None or not report.is_file():
        return None
    size = report.stat().st_size
    recorded = next((o for o in manifest.outputs if o.path == report.name), None)
    return FileRow(
        REPORT_FILE,
        size,
        recorded.sha256 if recorded is not None and recorded.bytes == size else sha256_file(report),
    )


def _describe(
    manifests: dict[str, StageManifest],
    store: RunDir,
    render_dir: StorePath,
    data: list[FileRow],
    version: str,
    licence: str | None,
    splits: SplitDefaults,
    command: str,
) -> DatasetInfo:
    """DatasetInfo of the run (manifest_sha256 still to be filled in)."""
    stages = sorted(manifests.values(), key=lambda m: m.created_at)
    config = {m.stage: m.config for m in stages}
    ingest = manifests.get(INGEST)
    samples = read_parquet(render_dir / SAMPLES_FILE)
    group = open_group(render_dir / DATASET_ZARR)
    dcs = None
    coverage = store.stage_dir(COVERAGE) / COVERAGE_DOCUMENT
    if COVERAGE in manifests and coverage.is_file():
        dcs = _dcs(json_object(coverage.read_bytes(), str(coverage)), str(coverage))
    return DatasetInfo(
        version=version,
        fingerprint=files_digest((r.path, r.bytes, r.sha256) for r in data),
        manifest_sha256="0" * 64,  # the card does not show it; set once the manifest's bytes exist
        package_version=__version__,
        created_at=datetime.now(UTC),
        command=command,
        licence=licence or _config_licence(config) or DEFAULT_LICENCE,
        counts=counts_of(samples),
        k_slots=group.attrs["k_slots"],
        rows_per_chunk=group.attrs["rows_per_chunk"],
        rows_per_shard=group.attrs["rows_per_shard"],
        arrays=array_infos(group),
        sources=[
            SourceRecording.model_validate(s) for s in (ingest.extra.get("sources", []) if ingest else [])
        ],
        config=config,
        lineage={
            m.stage: StageLineage(
                fingerprint=m.fingerprint,
                code_version=m.code.sha256,
                code_packages=m.code.packages,
                inputs=m.inputs,
                package_version=m.package_version,
            )
            for m in stages
        },
        dcs=dcs,
        splits=splits,
    )


def _dcs(document: dict[str, Any], file: str) -> DcsSummary:
    """The DCS summary of coverage.json: its subsets and curve, plus the four-component score."""
    subsets = document.get("subsets")
    if not isinstance(subsets, list):
        raise InputError(file, "subsets", "missing or not a list", "re-run the coverage stage")
    four = [
        s.get("dcs")
        for s in subsets
        if isinstance(s, dict) and sorted(s.get("components", [])) == ["psi", "r", "s", "theta"]
    ]
    try:
        return DcsSummary.model_validate(
            {"dcs": four[0] if four else None, "subsets": subsets, "curve": document.get("curve", [])}
        )
    except ValidationError as exc:
        err = exc.errors()[0]
        raise InputError(
            file, ".".join(str(x) for x in err["loc"]), err["msg"], "re-run the coverage stage"
        ) from None


def _config_licence(config: dict[str, dict[str, Any]]) -> str | None:
    """A ``licence`` (or ``license``) key of any stage's configuration, render's first."""
    for stage in sorted(config, key=lambda s: s != RENDER):
        for key in ("licence", "license"):
            if isinstance(config[stage].get(key), str):
                return config[stage][key]
    return None


def _published(
    target: StorePath, existing: dict[str, int], url: str, info: DatasetInfo
) -> DatasetInfo | None:
    """The info already published there if its content is this one; None if nothing is; else refuse."""
    label = f"{url}/{DATASET_JSON}"
    if DATASET_JSON not in existing:
        return None
    try:
        old = parse_info(
            json_object(DatasetFolder(url).read_bytes(DATASET_JSON, MAX_INFO_BYTES), label), label
        )
    except InputError as exc:
        raise InputError(
            label,
            exc.field,
            f"version {info.version} exists but its dataset.json is unreadable ({exc.problem})",
            "publish under a new version; versions are immutable",
        ) from None
    if old.fingerprint != info.fingerprint:
        raise InputError(
            label,
            "fingerprint",
            f"version {info.version} is already published with other content ({old.fingerprint[:12]}, this run: {info.fingerprint[:12]})",
            "publish under a new version (e.g. bump X.Y.Z); a published version never changes",
        )
    if PUBLISH_CLAIM in existing:  # killed after dataset.json, before the claim went: the version is whole
        atomic.remove(target / PUBLISH_CLAIM)
    return old


def _claim(target: StorePath, existing: dict[str, int], url: str, fingerprint: str, files: list[str]) -> None:
    """Write the claim (the fingerprint and the files this publish writes) before anything else, so an
    interrupted publish can be told from a folder someone else filled. A non-empty folder is accepted
    only with a claim of an earlier publish, and only if every file in it is one that claim lists;
    nothing this package did not write is ever deleted or overwritten."""
    theirs = sorted(
        rel for rel in existing if rel != PUBLISH_CLAIM and not rel.split("/")[-1].startswith(TMP_PREFIX)
    )
    if theirs:
        if PUBLISH_CLAIM not in existing:
            raise InputError(
                url,
                "folder",
                f"exists and holds {len(theirs)} file(s) no publish of lfhcp-data wrote ({', '.join(theirs[:3])})",
                "publish to an empty folder: choose another --to or --version, or empty it yourself",
            )
        claim = json_object(
            DatasetFolder(url).read_bytes(PUBLISH_CLAIM, MAX_INFO_BYTES), f"{url}/{PUBLISH_CLAIM}"
        )
        claimed = set(claim.get("files", []))
        foreign = [rel for rel in theirs if rel not in claimed]
        if foreign:
            raise InputError(
                url,
                "folder",
                f"holds {len(foreign)} file(s) the interrupted publish there did not write ({', '.join(foreign[:3])})",
                "move them away, or publish to another --to or --version",
            )
        if (
            claim.get("fingerprint") != fingerprint
        ):  # an interrupted publish of other content: its files, and only those, go
            for rel in theirs:
                atomic.remove(target / rel)
            existing.clear()
    make_dirs(target)
    atomic.write_bytes(
        target / PUBLISH_CLAIM,
        json.dumps({"fingerprint": fingerprint, "files": sorted(files)}, indent=1).encode(),
    )


def _upload(dest: StorePath, files: list[tuple[StorePath, FileRow]], console: Console) -> None:
    """Copy each ``(source, row)`` to ``dest / row.path`` atomically (a file arrives whole or not at all)."""
    with progress_bar(console, "publish", len(files), unit="files") as bar:
        for source, row in files:
            if is_remote(source) or is_remote(dest):
                atomic.write_bytes(dest / row.path, source.read_bytes())
            else:
                target = dest / row.path
                target.parent.mkdir(parents=True, exist_ok=True)
                tmp = atomic.tmp_sibling(target)
                shutil.copyfile(source, tmp)
                os.replace(tmp, target)
            bar.advance(1)


def _check_sizes(target: StorePath, url: str, rows: list[FileRow]) -> None:
    """Refuse to write dataset.json unless every file arrived with its size."""
    found = DatasetFolder(url).files
    wrong = [r.path for r in rows if found.get(r.path) != r.bytes]
    if wrong:
        raise LfhcpError(
            f"{target}: files: {len(wrong)} did not arrive intact ({wrong[:3]}). Fix: run the same publish again"
        )
    if DATASET_ZARR + "/zarr.json" not in found:
        raise LfhcpError(
            f"{target}: dataset.zarr/zarr.json: missing after the upload. Fix: run the same publish again"
        )
