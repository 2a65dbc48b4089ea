"""``verify``: is a published version (or a run's render folder) intact, file by file?

Checks, each failure a Problem naming the file:

- ``dataset.json`` parses, is format v1, and its checksum matches its content (no later edits);
- ``manifest.parquet`` has the sha256 dataset.json records, and the data files' rows give the
  recorded content fingerprint;
- every file listed exists with the listed size (``--quick`` stops here for files) and sha256,
  and no file is there that the manifest does not list;
- ``dataset.zarr``'s metadata agrees with dataset.json and the format (arrays, dtypes, shapes,
  chunks, shards, K, sequence count), ``samples.parquet`` has SAMPLES_SCHEMA and the counts
  dataset.json claims, and (full mode) every sequence's obstacle slots match its n_critical and
  n_random.

A render folder (no dataset.json, a ``manifest.json`` of stage render) gets the same checks against
its own ``manifest.parquet`` and group attributes.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from rich.console import Console

from ..errors import InputError
from ..progress import progress_bar
from ..store.hashing import HASH_THREADS, files_digest, sha256_stream
from ..store.paths import MANIFEST as STAGE_MANIFEST
from .files import FileRow, data_rows, listed, parse_manifest
from .format import (
    ARRAYS,
    CRITICAL,
    DATASET_JSON,
    DATASET_ZARR,
    FORMAT_VERSION,
    MANIFEST_FILE,
    RANDOM,
    SAMPLES_FILE,
    SAMPLES_SCHEMA,
)
from .info import DatasetInfo, counts_of, json_checksum
from .reader import array_infos, open_group, parse_info, read_json_file, resolve

PROGRESS_MIN_BYTES = 64 << 20  # show a progress bar when hashing at least this much


@dataclass(frozen=True)
class Problem:
    """One thing wrong with one file."""

    file: str
    problem: str


@dataclass
class VerifyReport:
    """The outcome of verifying one folder."""

    url: str
    kind: str  # "dataset" (a published version) or "render" (a run's render folder)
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


def verify_dataset(url: str, quick: bool = False, storage_options: dict[str, Any] | None = None, console: Console | None = None) -> VerifyReport:
    """Verify a published version or a render folder at ``url``; never raises for a bad dataset."""
    url = str(url).rstrip("/") or "/"
    fs, root = resolve(url, storage_options)
    if not fs.isdir(root):
        report = VerifyReport(url, "dataset", quick)
        report.add(url, "no such folder")
        return report
    info: DatasetInfo | None = None
    if fs.isfile(f"{root}/{DATASET_JSON}"):
        report = VerifyReport(url, "dataset", quick)
        info = _check_info(report, fs, root)
        if info is None:
            return report
    elif fs.isfile(f"{root}/{STAGE_MANIFEST}") and fs.isfile(f"{root}/{MANIFEST_FILE}"):
        report = VerifyReport(url, "render", quick)
    else:
        report = VerifyReport(url, "dataset", quick)
        report.add(DATASET_JSON, "missing (a publish in progress or interrupted, or not a dataset)")
        return report

    rows = _check_manifest(report, fs, root, info)
    if rows is None:
        return report
    _check_files(report, fs, root, rows, console or Console(stderr=True, quiet=True))
    _check_contents(report, fs, root, url, info, storage_options, quick)
    return report


def _check_info(report: VerifyReport, fs: Any, root: str) -> DatasetInfo | None:
    try:
        document = read_json_file(fs, f"{root}/{DATASET_JSON}", DATASET_JSON)
        info = parse_info(document, DATASET_JSON)
    except InputError as exc:
        report.add(DATASET_JSON, f"{exc.field}: {exc.problem}")
        return None
    if document.get("checksum") != json_checksum(document):
        report.add(DATASET_JSON, "checksum mismatch: the file was edited after publishing")
    return info


def _check_manifest(report: VerifyReport, fs: Any, root: str, info: DatasetInfo | None) -> list[FileRow] | None:
    path = f"{root}/{MANIFEST_FILE}"
    if not fs.isfile(path):
        report.add(MANIFEST_FILE, "missing")
        return None
    with fs.open(path, "rb") as f:
        data = f.read()  # read once: hashed, then parsed
    if info is not None and hashlib.sha256(data).hexdigest() != info.manifest_sha256:
        report.add(MANIFEST_FILE, "sha256 differs from dataset.json's manifest_sha256")
    try:
        rows = parse_manifest(pq.read_table(pa.BufferReader(data)), MANIFEST_FILE)
    except InputError as exc:
        report.add(MANIFEST_FILE, exc.problem)
        return None
    except Exception as exc:  # noqa: BLE001 - any Arrow error means an unreadable file
        report.add(MANIFEST_FILE, f"unreadable Parquet ({exc})")
        return None
    if info is not None and files_digest((r.path, r.bytes, r.sha256) for r in data_rows(rows)) != info.fingerprint:
        report.add(DATASET_JSON, "fingerprint differs from the one the manifest's data files give")
    return rows


def _check_files(report: VerifyReport, fs: Any, root: str, rows: list[FileRow], console: Console) -> None:
    found = {name[len(root) + 1:]: int(meta["size"]) for name, meta in fs.find(root, detail=True).items()}
    found = {rel: size for rel, size in found.items() if listed(rel)}
    expected = {r.path: r for r in rows}
    for rel in sorted(set(expected) - set(found)):
        report.add(rel, "missing")
    for rel in sorted(set(found) - set(expected)):
        report.add(rel, "extra file, not in manifest.parquet")
    same_size = []
    for rel in sorted(set(expected) & set(found)):
        if found[rel] != expected[rel].bytes:
            report.add(rel, f"{found[rel]} bytes, manifest says {expected[rel].bytes} (truncated or rewritten)")
        else:
            same_size.append(expected[rel])
    report.files, report.bytes = len(found), sum(found.values())
    if report.quick or not same_size:
        return
    total = sum(r.bytes for r in same_size)
    shown = console if total >= PROGRESS_MIN_BYTES else Console(quiet=True)
    with progress_bar(shown, "verify", max(1, total // (1 << 20)), unit="MiB") as bar:
        def digest(row: FileRow) -> str:
            return sha256_stream(lambda: fs.open(f"{root}/{row.path}", "rb"), lambda n: bar.advance(n / (1 << 20)))

        with ThreadPoolExecutor(HASH_THREADS) as pool:
            for row, sha in zip(same_size, pool.map(digest, same_size)):
                if sha != row.sha256:
                    report.add(row.path, "sha256 differs from the manifest (content changed)")


def _check_contents(report: VerifyReport, fs: Any, root: str, url: str, info: DatasetInfo | None,
                    storage_options: dict[str, Any] | None, quick: bool) -> None:
    """Zarr metadata and samples.parquet against dataset.json (or the group's own attributes)."""
    try:
        group = open_group(url, storage_options)
        attrs = group.attrs.asdict()
        arrays = array_infos(group)
    except Exception as exc:  # noqa: BLE001 - any failure to open the group is the finding
        report.add(f"{DATASET_ZARR}/zarr.json", f"cannot open the Zarr group ({exc})")
        return
    n_claimed, k = (info.counts.sequences, info.k_slots) if info else (attrs.get("n_sequences"), attrs.get("k_slots"))
    if attrs.get("format") != FORMAT_VERSION:
        report.add(f"{DATASET_ZARR}/zarr.json", f"group attribute format is {attrs.get('format')!r}, not {FORMAT_VERSION}")
    expected = {"n_sequences": n_claimed, "k_slots": k}
    if info is not None:
        expected |= {"rows_per_chunk": info.rows_per_chunk, "rows_per_shard": info.rows_per_shard}
    for key, want in expected.items():
        if attrs.get(key) != want:
            report.add(f"{DATASET_ZARR}/zarr.json", f"attribute {key} is {attrs.get(key)}, dataset.json says {want}")
    for name in sorted(set(arrays) - {s.name for s in ARRAYS}):
        report.add(f"{DATASET_ZARR}/{name}", "array not in format v1")
    for spec in ARRAYS:
        file = f"{DATASET_ZARR}/{spec.name}/zarr.json"
        got = arrays.get(spec.name)
        if got is None:
            report.add(file, "array missing")
            continue
        if isinstance(n_claimed, int) and isinstance(k, int) and (got.dtype, tuple(got.shape)) != (spec.dtype, spec.shape(n_claimed, k)):
            report.add(file, f"{got.dtype} {tuple(got.shape)}, format v1 needs {spec.dtype} {spec.shape(n_claimed, k)}")
        if info is not None and spec.name in info.arrays and got != info.arrays[spec.name]:
            report.add(file, f"metadata {got.model_dump()} differs from dataset.json's {info.arrays[spec.name].model_dump()}")
        if got.chunks[0] != attrs.get("rows_per_chunk") or got.shards[0] != attrs.get("rows_per_shard"):
            report.add(file, "chunk or shard rows differ from the group's rows_per_chunk / rows_per_shard")

    samples = _read_samples(report, fs, root)
    if samples is None:
        return
    counts = counts_of(samples)
    if not np.array_equal(samples.column("sequence_id").to_numpy(), np.arange(samples.num_rows)):
        report.add(SAMPLES_FILE, "sequence_id is not 0 .. n-1")
    if samples.num_rows != n_claimed:
        report.add(SAMPLES_FILE, f"{samples.num_rows} rows, but the dataset has {n_claimed} sequences")
    if info is not None:
        for key, value in counts.model_dump().items():
            if getattr(info.counts, key) != value:
                report.add(DATASET_JSON, f"counts.{key} is {getattr(info.counts, key)}, samples.parquet gives {value}")
    if not quick and "obstacle_kind" in arrays and samples.num_rows == arrays["obstacle_kind"].shape[0]:
        _check_slots(report, lambda: group["obstacle_kind"][:], samples)


def _read_samples(report: VerifyReport, fs: Any, root: str) -> Any:
    try:
        with fs.open(f"{root}/{SAMPLES_FILE}", "rb") as f:
            table = pq.read_table(f)
    except FileNotFoundError:
        return None  # already reported as missing
    except Exception as exc:  # noqa: BLE001 - any Arrow error means an unreadable file
        report.add(SAMPLES_FILE, f"unreadable Parquet ({exc})")
        return None
    if not table.schema.equals(SAMPLES_SCHEMA, check_metadata=False):
        report.add(SAMPLES_FILE, f"schema {table.schema.names} / types differ from format v1's SAMPLES_SCHEMA")
        return None
    return table


def _check_slots(report: VerifyReport, read_kind: Callable[[], np.ndarray], samples: Any) -> None:
    try:
        kind = read_kind()
    except Exception as exc:  # noqa: BLE001 - a corrupt shard fails to decode
        report.add(f"{DATASET_ZARR}/obstacle_kind", f"cannot be decoded ({exc})")
        return
    for value, column in ((CRITICAL, "n_critical"), (RANDOM, "n_random")):
        bad = np.flatnonzero((kind == value).sum(axis=1) != samples.column(column).to_numpy())
        if bad.size:
            report.add(f"{DATASET_ZARR}/obstacle_kind", f"slots of kind {value} disagree with {column} of samples.parquet at sequences {bad[:5].tolist()}")
