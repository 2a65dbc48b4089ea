"""``verify``: is a published version (or a run's render folder) intact, file by file?

Checks, each failure a Problem naming the file:

- ``dataset.json`` parses, is format v1, and its checksum matches its content (no later edits);
- ``manifest.parquet`` has the sha256 dataset.json records, and the data files' rows give the
  recorded content fingerprint;
- every file listed exists with the listed size (``--quick`` stops here for files) and sha256,
  and no file is there that the manifest does not list;
- ``dataset.zarr``'s metadata is format v1's for the layout dataset.json declares (arrays, dtypes,
  shapes, chunks, shards, codecs), every shard file that layout implies exists (whatever the manifest
  says), ``samples.parquet`` has SAMPLES_SCHEMA, values in range and the counts dataset.json
  claims, and (full mode) every sequence's obstacle slots match its n_critical and n_random;
- nothing in the folder is a symbolic link or a special file (readers refuse them).

A render folder (no dataset.json, a ``manifest.json`` of stage render) gets the same checks against
its own ``manifest.parquet`` and group attributes. Any other artefact folder with a ``manifest.json``
and a ``manifest.parquet`` (a planner folder of ``train-planner``) gets the file checks: every listed
file present with its size and sha256, nothing unlisted.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Collection, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from rich.console import Console

from lfhcp_data.dataset.files import FileRow, data_rows, listed, parse_manifest
from lfhcp_data.dataset.folder import DatasetFolder, empty_chunks, index_bytes, missing_chunk_error, shard_of
from lfhcp_data.dataset.format import ARRAYS, CRITICAL, RANDOM, Layout
from lfhcp_data.dataset.info import DatasetInfo, counts_of, json_checksum
from lfhcp_data.dataset.reader import (
    MAX_INFO_BYTES,
    CheckedArrays,
    array_infos,
    checked_group,
    json_object,
    layout_of,
    parse_info,
    read_samples,
)
from lfhcp_data.dataset.writer import shard_keys
from lfhcp_data.errors import InputError
from lfhcp_data.layout import DATASET_JSON, DATASET_ZARR, MANIFEST_FILE, SAMPLES_FILE
from lfhcp_data.layout import MANIFEST as STAGE_MANIFEST
from lfhcp_data.progress import progress_bar
from lfhcp_data.store.hashing import HASH_THREADS, files_digest, sha256_stream
from lfhcp_data.store.location import configure_storage

ARRAY_NAMES = frozenset(spec.name for spec in ARRAYS)
MISSING_SHARD = "missing shard: the array's shape includes it (readers refuse it, never read fill values)"
PROGRESS_MIN_BYTES = 64 << 20  # show a progress bar when hashing at least this much
MAX_MANIFEST_BYTES = 256 << 20  # manifest.parquet: one short row per file (a million files fit)


@dataclass(frozen=True)
class Problem:
    """One thing wrong with one file."""

    file: str
    problem: str


@dataclass
class VerifyReport:
    """The outcome of verifying one folder."""

    url: str
    kind: str  # "dataset" (a published version), "render" (a run's render folder) or "artefact" (e.g. a planner folder)
    quick: bool
    files: int = 0
    bytes: int = 0
    problems: list[Problem] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether nothing is wrong."""
        return not self.problems

    def add(self, file: str, problem: str) -> None:
        """Record a problem."""
        self.problems.append(Problem(file, problem))


def verify_dataset(
    url: str,
    quick: bool = False,
    storage_options: dict[str, Any] | None = None,
    console: Console | None = None,
) -> VerifyReport:
    """Verify a published version, a render folder or another artefact folder at ``url``; never raises for a bad one."""
    url = str(url).rstrip("/") or "/"
    configure_storage(url, storage_options or {})
    folder = DatasetFolder(url)
    report = VerifyReport(url, "dataset", quick)
    try:
        files = folder.files
    except InputError as exc:
        report.add(exc.file.removeprefix(f"{url}/"), exc.problem)
        return report
    if not files and not folder.root.exists():
        report.add(url, "no such folder")
        return report
    info: DatasetInfo | None = None
    if DATASET_JSON in files:
        info = _check_info(report, folder)
        if info is None:
            return report
    elif STAGE_MANIFEST in files and MANIFEST_FILE in files:
        report.kind = "render" if any(rel.startswith(f"{DATASET_ZARR}/") for rel in files) else "artefact"
    else:
        report.add(DATASET_JSON, "missing (a publish in progress or interrupted, or not a dataset)")
        return report

    rows = _check_manifest(report, folder, info)
    if rows is None:
        return report
    _check_files(report, folder, rows, console or Console(stderr=True, quiet=True))
    if report.kind != "artefact":
        _check_contents(report, folder, info, quick)
    return report


def _check_info(report: VerifyReport, folder: DatasetFolder) -> DatasetInfo | None:
    try:
        document = json_object(folder.read_bytes(DATASET_JSON, MAX_INFO_BYTES), DATASET_JSON)
        info = parse_info(document, DATASET_JSON)
    except InputError as exc:
        report.add(DATASET_JSON, f"{exc.field}: {exc.problem}")
        return None
    if document.get("checksum") != json_checksum(document):
        report.add(DATASET_JSON, "checksum mismatch: the file was edited after publishing")
    return info


def _check_manifest(
    report: VerifyReport, folder: DatasetFolder, info: DatasetInfo | None
) -> list[FileRow] | None:
    if MANIFEST_FILE not in folder.files:
        report.add(MANIFEST_FILE, "missing")
        return None
    try:
        data = folder.read_bytes(MANIFEST_FILE, MAX_MANIFEST_BYTES)  # read once: hashed, then parsed
    except InputError as exc:
        report.add(MANIFEST_FILE, exc.problem)
        return None
    if info is not None and hashlib.sha256(data).hexdigest() != info.manifest_sha256:
        report.add(MANIFEST_FILE, "sha256 differs from dataset.json's manifest_sha256")
    try:
        rows = parse_manifest(pq.read_table(pa.BufferReader(data)), MANIFEST_FILE)
    except InputError as exc:
        report.add(MANIFEST_FILE, exc.problem)
        return None
    except Exception as exc:  # any Arrow error means an unreadable file
        report.add(MANIFEST_FILE, f"unreadable Parquet ({exc})")
        return None
    if (
        info is not None
        and files_digest((r.path, r.bytes, r.sha256) for r in data_rows(rows)) != info.fingerprint
    ):
        report.add(DATASET_JSON, "fingerprint differs from the one the manifest's data files give")
    return rows


def _check_files(report: VerifyReport, folder: DatasetFolder, rows: list[FileRow], console: Console) -> None:
    found = {rel: size for rel, size in folder.files.items() if listed(rel)}
    expected = {r.path: r for r in rows}
    for rel in sorted(set(expected) - set(found)):
        report.add(rel, "missing")
    for rel in sorted(set(found) - set(expected)):
        report.add(rel, "extra file, not in manifest.parquet")
    same_size = []
    for rel in sorted(set(expected) & set(found)):
        if found[rel] != expected[rel].bytes:
            report.add(
                rel, f"{found[rel]} bytes, manifest says {expected[rel].bytes} (truncated or rewritten)"
            )
        else:
            same_size.append(expected[rel])
    report.files, report.bytes = len(found), sum(found.values())
    if report.quick or not same_size:
        return
    total = sum(r.bytes for r in same_size)
    shown = console if total >= PROGRESS_MIN_BYTES else Console(quiet=True)
    with progress_bar(shown, "verify", max(1, total // (1 << 20)), unit="MiB") as bar:

        def digest(row: FileRow) -> str:
            return sha256_stream(lambda: folder.open(row.path), lambda n: bar.advance(n / (1 << 20)))

        with ThreadPoolExecutor(HASH_THREADS) as pool:
            for row, sha in zip(same_size, pool.map(digest, same_size)):
                if sha != row.sha256:
                    report.add(row.path, "sha256 differs from the manifest (content changed)")


def _check_contents(
    report: VerifyReport, folder: DatasetFolder, info: DatasetInfo | None, quick: bool
) -> None:
    """Zarr metadata, every shard the layout implies, and samples.parquet's values, against dataset.json
    (or, for a render folder, the group's own attributes)."""
    try:
        layout = layout_of(folder, info)
    except InputError as exc:
        report.add(exc.file.removeprefix(f"{folder.label}/"), f"{exc.field}: {exc.problem}")
        return
    if layout.n_sequences == 0:
        report.add(SAMPLES_FILE, "the dataset holds no sequences")
    group = _check_arrays(report, folder, layout, info)
    try:
        samples = read_samples(folder, layout.n_sequences, layout.k_slots)
    except InputError as exc:
        if exc.problem != "missing":
            report.add(
                SAMPLES_FILE, f"{exc.field}{f' row {exc.row}' if exc.row is not None else ''}: {exc.problem}"
            )
        return
    if info is not None:
        for key, value in counts_of(samples).model_dump().items():
            if getattr(info.counts, key) != value:
                report.add(
                    DATASET_JSON,
                    f"counts.{key} is {getattr(info.counts, key)}, samples.parquet gives {value}",
                )
    if not quick and group is not None:
        _check_slots(
            report,
            lambda: CheckedArrays(folder, layout).rows(["obstacle_kind"], 0, layout.n_sequences)[
                "obstacle_kind"
            ],
            samples,
        )


def _check_arrays(
    report: VerifyReport, folder: DatasetFolder, layout: Layout, info: DatasetInfo | None
) -> Any:
    """The arrays' metadata against format v1 and dataset.json, and every shard the layout implies;
    the group when its metadata holds, else None."""
    try:
        group = checked_group(folder, layout)
    except InputError as exc:
        report.add(exc.file.removeprefix(f"{folder.label}/"), f"{exc.field}: {exc.problem}")
        return None
    if info is not None and array_infos(group) != info.arrays:
        report.add(DATASET_JSON, "arrays differ from dataset.zarr's metadata")
    for name in sorted(
        {
            key.split("/", 2)[1]
            for key in folder.files
            if key.startswith(f"{DATASET_ZARR}/") and key.count("/") >= 2
        }
        - ARRAY_NAMES
    ):
        report.add(f"{DATASET_ZARR}/{name}", "array not in format v1")
    reported = {p.file for p in report.problems}
    for problem in shard_problems(folder, group, layout, range(layout.n_shards)):
        if not (problem.problem == MISSING_SHARD and problem.file in reported):  # listed missing already
            report.problems.append(problem)
    return group


def shard_problems(
    folder: DatasetFolder,
    group: Any,
    layout: Layout,
    shards: Iterable[int],
    names: Collection[str] = ARRAY_NAMES,
) -> list[Problem]:
    """What the shard indexes say of shards ``shards`` of the arrays ``names``: each shard file missing,
    and each chunk inside the array's shape that its shard's index marks as never written (both would
    read as fill values). Reads each shard's index only (what ``verify --quick`` checks of the data)."""
    problems = []
    for keys in shard_keys(group, list(shards)):
        for name, key in keys.items():
            rel = f"{DATASET_ZARR}/{key}"
            shard = shard_of(key)
            if name not in names or shard is None:
                continue
            if rel not in folder.files:
                problems.append(Problem(rel, MISSING_SHARD))
                continue
            try:
                gaps = empty_chunks(folder.read_tail(rel, index_bytes(layout)), layout, shard)
            except InputError as exc:
                problems.append(Problem(rel, exc.problem))
                continue
            problems += [Problem(rel, missing_chunk_error(rel, layout, shard, int(c)).problem) for c in gaps]
    return problems


def _check_slots(report: VerifyReport, read_kind: Callable[[], np.ndarray], samples: Any) -> None:
    try:
        kind = read_kind()
    except InputError as exc:  # a corrupt or missing shard fails to decode
        report.add(
            exc.file.split("/dataset.zarr/", 1)[-1] if "/dataset.zarr/" in exc.file else exc.file,
            f"cannot be decoded ({exc.problem})",
        )
        return
    for value, column in ((CRITICAL, "n_critical"), (RANDOM, "n_random")):
        bad = np.flatnonzero((kind == value).sum(axis=1) != samples.column(column).to_numpy())
        if bad.size:
            report.add(
                f"{DATASET_ZARR}/obstacle_kind",
                f"slots of kind {value} disagree with {column} of samples.parquet at sequences {bad[:5].tolist()}",
            )
