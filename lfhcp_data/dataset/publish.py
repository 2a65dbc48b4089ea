"""``publish``: copy a run's render output to ``<DEST>/<version>/`` as an immutable, verifiable version.

DEST is a local folder or any fsspec URL; version X.Y.Z goes to ``<DEST>/X.Y.Z/`` (so versions sit
side by side and a consumer names exactly one). Order of writing: the data files (already checked
against the render folder's manifest), ``README.md``, ``report.html``, ``manifest.parquet``, and
``dataset.json`` last, so a version without dataset.json is never a dataset (readers refuse it).

Immutability: if ``dataset.json`` already exists there, the same content fingerprint makes the
publish a no-op and any other fingerprint is refused. A version folder without dataset.json is an
interrupted publish: its files (only the format's own names are accepted there) are replaced.
"""

from __future__ import annotations

import hashlib
import shlex
import shutil
import sys
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from rich.console import Console

from ..version import __version__
from ..errors import InputError, LfhcpError, StageError
from ..progress import progress_bar
from ..store import atomic
from ..store.arrays import open_group
from ..store.hashing import files_digest, sha256_file
from ..store.location import StorePath, is_remote, storage_options_of, store_path
from ..store.manifest import StageManifest
from ..store.paths import TMP_PREFIX
from ..store.run import RunDir
from ..store.tables import read_parquet
from .card import render_card
from .files import FileRow, data_rows, manifest_bytes, parse_manifest
from .format import (
    COVERAGE_JSON,
    DATASET_ENTRIES,
    DATASET_JSON,
    DATASET_ZARR,
    MANIFEST_FILE,
    README_FILE,
    RENDER_STAGE,
    REPORT_FILE,
    REPORT_HTML,
    SAMPLES_FILE,
    SEMVER,
    VERSION_FOLDER,
)
from .info import DatasetInfo, DcsSummary, SourceRecording, SplitDefaults, StageLineage, counts_of
from .reader import array_infos, is_local, json_object, parse_info, read_json_file, resolve
from .verify import verify_dataset

DEFAULT_LICENCE = "CC-BY-4.0"
UPLOAD_BATCH = 32  # files per fsspec put call (s3fs uploads a batch concurrently)


@dataclass(frozen=True)
class PublishResult:
    """Where a version went and whether this call wrote it ("published") or found it ("unchanged")."""

    url: str
    status: str
    info: DatasetInfo


def publish_run(
    run: RunDir | Path | str,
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
        raise InputError("--version", "version", f"{version!r} is not a semantic version", "give X.Y.Z, e.g. 1.0.0")
    store = run if isinstance(run, RunDir) else RunDir(run)
    render_dir = store.stage_dir(RENDER_STAGE)
    manifests = _stage_manifests(store)
    if RENDER_STAGE not in manifests:
        raise StageError(f"{render_dir}: stage render is not complete. Fix: run `lfhcp-data generate --run {store.root}` first")
    data = data_rows(parse_manifest(read_parquet(render_dir / MANIFEST_FILE), str(render_dir / MANIFEST_FILE)))

    url = VERSION_FOLDER.format(dest=str(dest).rstrip("/"), version=version)
    info = _describe(manifests, store, render_dir, data, version, licence, splits or SplitDefaults(), command or shlex.join(sys.argv))
    card = render_card(info, url).encode()
    report = store.root / REPORT_HTML
    report_row = _report_row(manifests.get("report"), report)
    listed = data + [FileRow(README_FILE, len(card), _sha(card))] + ([report_row] if report_row else [])
    manifest = manifest_bytes(listed)
    info = info.model_copy(update={"manifest_sha256": _sha(manifest)})

    fs, root = resolve(url, storage_options)
    if (old := _published(fs, root, url, info)) is not None:
        return PublishResult(url, "unchanged", old)
    check = verify_dataset(str(render_dir), storage_options=storage_options_of(render_dir), console=console)
    if not check.ok:
        listing = "; ".join(f"{p.file}: {p.problem}" for p in check.problems[:5])
        raise LfhcpError(f"{render_dir}: the render output does not match its manifest ({listing}). Fix: delete {render_dir} and run render again")
    _clear_interrupted(fs, root, url)
    target = store_path(url, storage_options)
    _upload(fs, root, target, [(render_dir / r.path, r.path) for r in data] + ([(report, REPORT_FILE)] if report_row else []), console)
    atomic.write_bytes(target / README_FILE, card)
    atomic.write_bytes(target / MANIFEST_FILE, manifest)
    _check_sizes(fs, root, listed)
    text = info.to_json()
    atomic.write_bytes(target / DATASET_JSON, text.encode())
    return PublishResult(url, "published", DatasetInfo.model_validate_json(text))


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
    return FileRow(REPORT_FILE, size, recorded.sha256 if recorded is not None and recorded.bytes == size else sha256_file(report))


def _describe(manifests: dict[str, StageManifest], store: RunDir, render_dir: StorePath, data: list[FileRow], version: str,
              licence: str | None, splits: SplitDefaults, command: str) -> DatasetInfo:
    """DatasetInfo of the run (manifest_sha256 still to be filled in)."""
    stages = sorted(manifests.values(), key=lambda m: m.created_at)
    config = {m.stage: m.config for m in stages}
    ingest = manifests.get("ingest")
    samples = read_parquet(render_dir / SAMPLES_FILE)
    group = open_group(render_dir / DATASET_ZARR)
    dcs = None
    coverage = store.root / COVERAGE_JSON
    if "coverage" in manifests and coverage.is_file():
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
        sources=[SourceRecording.model_validate(s) for s in (ingest.extra.get("sources", []) if ingest else [])],
        config=config,
        lineage={m.stage: StageLineage(fingerprint=m.fingerprint, code_version=m.code_version, inputs=m.inputs, package_version=m.package_version) for m in stages},
        dcs=dcs,
        splits=splits,
    )


def _dcs(document: dict[str, Any], file: str) -> DcsSummary:
    """The DCS summary of coverage.json: its subsets and curve, plus the four-component score."""
    subsets = document.get("subsets")
    if not isinstance(subsets, list):
        raise InputError(file, "subsets", "missing or not a list", "re-run the coverage stage")
    four = [s.get("dcs") for s in subsets if isinstance(s, dict) and sorted(s.get("components", [])) == ["psi", "r", "s", "theta"]]
    try:
        return DcsSummary.model_validate({"dcs": four[0] if four else None, "subsets": subsets, "curve": document.get("curve", [])})
    except ValidationError as exc:
        err = exc.errors()[0]
        raise InputError(file, ".".join(str(x) for x in err["loc"]), err["msg"], "re-run the coverage stage") from None


def _config_licence(config: dict[str, dict[str, Any]]) -> str | None:
    """A ``licence`` (or ``license``) key of any stage's configuration, render's first."""
    for stage in sorted(config, key=lambda s: s != RENDER_STAGE):
        for key in ("licence", "license"):
            if isinstance(config[stage].get(key), str):
                return config[stage][key]
    return None


def _published(fs: Any, root: str, url: str, info: DatasetInfo) -> DatasetInfo | None:
    """The info already published there if its content is this one; None if nothing is; else refuse."""
    label = f"{url}/{DATASET_JSON}"
    if not fs.isfile(f"{root}/{DATASET_JSON}"):
        return None
    try:
        old = parse_info(read_json_file(fs, f"{root}/{DATASET_JSON}", label), label)
    except InputError as exc:
        raise InputError(label, exc.field, f"version {info.version} exists but its dataset.json is unreadable ({exc.problem})", "publish under a new version; versions are immutable") from None
    if old.fingerprint != info.fingerprint:
        raise InputError(label, "fingerprint", f"version {info.version} is already published with other content ({old.fingerprint[:12]}, this run: {info.fingerprint[:12]})",
                         "publish under a new version (e.g. bump X.Y.Z); a published version never changes")
    return old


def _clear_interrupted(fs: Any, root: str, url: str) -> None:
    """Remove an interrupted publish (a version folder without dataset.json) holding only the format's names."""
    if not fs.exists(root):
        return
    # A killed publish may leave this package's temporaries (.tmp-*) next to the files: never data.
    names = {n for p in fs.ls(root, detail=False) if not (n := p.rstrip("/").rsplit("/", 1)[-1]).startswith(TMP_PREFIX)}
    if names - DATASET_ENTRIES:
        raise InputError(url, "folder", f"exists and holds {sorted(names - DATASET_ENTRIES)[:5]}, which are not a dataset's", "choose another --to or --version, or empty the folder")
    fs.rm(root, recursive=True)


def _upload(fs: Any, root: str, dest: StorePath, files: list[tuple[StorePath, str]], console: Console) -> None:
    """Copy ``(source, path relative to the version folder)`` pairs into it (``root`` on ``fs``, the
    same folder as ``dest``), in batches of UPLOAD_BATCH."""
    with progress_bar(console, "publish", len(files), unit="files") as bar:
        for i in range(0, len(files), UPLOAD_BATCH):
            batch = files[i:i + UPLOAD_BATCH]
            if any(is_remote(source) for source, _ in batch):  # a run on a URL: copy file by file
                for source, rel in batch:
                    atomic.write_bytes(dest / rel, source.read_bytes())
            elif is_local(fs):
                for local, rel in batch:
                    target = Path(root) / rel
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(local, target)
            else:
                fs.put([str(local) for local, _ in batch], [f"{root}/{rel}" for _, rel in batch])
            bar.advance(len(batch))


def _check_sizes(fs: Any, root: str, rows: list[FileRow]) -> None:
    """Refuse to write dataset.json unless every file arrived with its size."""
    found = {name[len(root) + 1:]: int(meta["size"]) for name, meta in fs.find(root, detail=True).items()}
    wrong = [r.path for r in rows if found.get(r.path) != r.bytes]
    if wrong:
        raise LfhcpError(f"{root}: {len(wrong)} files did not arrive intact ({wrong[:3]}). Fix: run the same publish again")
    if DATASET_ZARR + "/zarr.json" not in found:
        raise LfhcpError(f"{root}: dataset.zarr/zarr.json missing after upload. Fix: run the same publish again")
