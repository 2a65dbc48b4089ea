"""Writing format v1: the Zarr group, one shard at a time and kill-safe, then the two Parquet tables.

The render stage calls, in order::

    create_dataset(render / "dataset.zarr", n, k_slots)          # metadata only; keeps a resumable one
    for i in missing_shards(render / "dataset.zarr"):            # in worker processes, any order
        rows += write_shard(render / "dataset.zarr", i, arrays_of_shard_i)
    write_samples(render / "samples.parquet", table)              # last, atomically
    write_file_manifest(render, known=rows)                       # very last, atomically

``render`` is a folder or a URL (``s3://bucket/run/render``) that every worker can write to.

Atomic shards. A shard is one file per array (8 keys), which no single Store ``set`` covers, and
zarr's own ``LocalStore.set`` leaves a ``.partial`` file inside the store when killed. So
``write_shard`` encodes the shard with zarr into a MemoryStore holding byte-identical copies of the
group's and arrays' ``zarr.json``, then writes each resulting shard file whole: on disk to a
temporary next to the dataset (``.tmp-<host>-<pid>-...``, outside the store), fsynced and renamed
(``os.replace``) onto its key; on a URL (an object store) as one object write, which is atomic. A
shard index is finished when all 8 of its files exist (``missing_shards``); each file appears whole
or not at all, so a crash leaves at worst a shard with some arrays missing, which is listed as
missing and rewritten with the same bytes. The bytes depend only on the metadata and the arrays
(deterministic codecs, chunks in grid order, ``write_empty_chunks`` on), never on worker count,
order or store; the writer hashes what it wrote, so the manifests need not read it back.

Codec, from ``python benchmarks/codec.py`` (one thread, 256 sequences of
``synthetic.synthetic_arrays``, 56 % max-range beams, 2.2 MB chunks; medians of 5): compression
ratio and MB/s of raw data written / read; in brackets the ratio with ``--open-space-every 2``
(72 % max range):

    scans (uint16)                ratio          write   read
    zstd level 1                  3.44 (5.43)    452     687
    zstd level 3                  4.26 (6.53)    301     644
    blosc-zstd 1 + bitshuffle     4.10 (6.47)    278     444
    blosc-zstd 3 + bitshuffle     4.19 (6.60)    152     550
    blosc-zstd 3 + byte shuffle   5.22 (8.18)    185     725    <- chosen, for every array
    obstacles (float32): zstd 3 2.60, blosc-zstd 3 + byte shuffle 3.02

Byte shuffle stores the high bytes of all ranges (a few distinct values, 0x13 for 5000 mm) before
the low bytes, which zstd compresses well; bitshuffle gained nothing over plain zstd 3 here. At
about 185 MB/s per core the codec needs about 40 s of CPU for the paper pipeline's render on the
shared recording (6.9 GB of raw scans); reading is faster than that. Each chunk also carries a
CRC-32C of its compressed bytes (Zarr v3's ``crc32c`` codec; ``benchmarks/loader.py`` measures what
checking it costs the loader).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import pyarrow as pa
import zarr
from zarr.codecs import BloscCodec, BloscShuffle, Crc32cCodec
from zarr.core.array_spec import ArrayConfigParams
from zarr.core.buffer import default_buffer_prototype
from zarr.storage import MemoryStore

from lfhcp_data.dataset.files import FileRow, folder_rows, manifest_table
from lfhcp_data.dataset.format import (
    ARRAY_SPECS,
    ARRAYS,
    BEAMS,
    DEFAULT_K_SLOTS,
    DEFAULT_ROWS_PER_CHUNK,
    DEFAULT_ROWS_PER_SHARD,
    EMPTY,
    FORMAT_VERSION,
    MAX_RANGE_MM,
    OBSTACLE_KINDS,
    SAMPLES_SCHEMA,
    SEQUENCE_KINDS,
    STEPS,
    Layout,
)
from lfhcp_data.errors import InputError, LfhcpError
from lfhcp_data.layout import DATASET_ZARR, MANIFEST_FILE, SAMPLES_FILE
from lfhcp_data.store import atomic
from lfhcp_data.store.arrays import array, open_group, zarr_store
from lfhcp_data.store.location import StorePath, list_files, store_path
from lfhcp_data.store.tables import write_parquet

#: Every array is written with every chunk stored, so an all-fill shard still gets its file.
WRITE_CONFIG: ArrayConfigParams = {"write_empty_chunks": True}
LAYOUT_KEYS = (
    "format",
    "n_sequences",
    "k_slots",
    "rows_per_chunk",
    "rows_per_shard",
    "steps",
    "beams",
    "max_range_mm",
)
#: The group's metadata: its own ``zarr.json`` (which holds the layout) and each array's, by key.
METADATA_KEYS = ("zarr.json", *(f"{spec.name}/zarr.json" for spec in ARRAYS))


def compressors() -> tuple[BloscCodec, Crc32cCodec]:
    """The bytes codecs of every chunk: blosc with zstd level 3 and byte shuffle (see the module notes),
    then a CRC-32C checksum, so a corrupted chunk fails when it is read instead of serving wrong values."""
    return BloscCodec(cname="zstd", clevel=3, shuffle=BloscShuffle.shuffle), Crc32cCodec()


def read_layout(path: StorePath | str) -> Layout:
    """The layout stored in a dataset group's attributes, refusing a group that is not format v1."""
    path = store_path(path)
    return _layout(_open(path), path)


def _open(path: StorePath) -> zarr.Group:
    """The dataset group at ``path``, read-only, or the InputError saying there is none."""
    try:
        return open_group(path)
    except (FileNotFoundError, zarr.errors.GroupNotFoundError):
        raise _no_group(path) from None


def _no_group(path: StorePath) -> InputError:
    return InputError(str(path), "zarr.json", "no Zarr group here", "call create_dataset first")


def _layout(group: zarr.Group, path: StorePath) -> Layout:
    """The layout in an opened group's attributes (``path`` names it in errors)."""
    attrs = group.attrs.asdict()
    if attrs.get("format") != FORMAT_VERSION:
        raise InputError(
            str(path),
            "format",
            f"group attribute format is {attrs.get('format')!r}, not {FORMAT_VERSION}",
            "create it with create_dataset",
        )
    sizes = [attrs.get(key) for key in ("n_sequences", "k_slots", "rows_per_chunk", "rows_per_shard")]
    ints = [size for size in sizes if isinstance(size, int) and not isinstance(size, bool)]
    if len(ints) != len(sizes):
        raise InputError(
            str(path),
            "n_sequences",
            f"layout sizes {sizes} are not all integers",
            "create it with create_dataset",
        )
    return Layout(*ints)


def create_dataset(
    path: StorePath | str,
    n_sequences: int,
    k_slots: int = DEFAULT_K_SLOTS,
    rows_per_chunk: int = DEFAULT_ROWS_PER_CHUNK,
    rows_per_shard: int = DEFAULT_ROWS_PER_SHARD,
    attributes: dict[str, Any] | None = None,
) -> Layout:
    """Create ``dataset.zarr`` (group and empty arrays, metadata only) and return its layout.

    If ``path`` already holds a group with exactly this metadata (a resumed run), it is kept with its
    finished shards; a group with other metadata is replaced. ``attributes`` (JSON) are added to the
    group's, which already carry the format version and the layout. The metadata is built in
    memory and written array by array, the group's ``zarr.json`` (which holds the layout) last.
    """
    path = store_path(path)
    if n_sequences < 0 or k_slots < 0:
        raise InputError(
            str(path), "n_sequences", "sizes must be non-negative", "pass the number of sequences and slots"
        )
    if rows_per_chunk < 1 or rows_per_shard < rows_per_chunk or rows_per_shard % rows_per_chunk:
        raise InputError(
            str(path),
            "rows_per_shard",
            f"{rows_per_shard} is not a positive multiple of rows_per_chunk {rows_per_chunk}",
            "choose rows_per_shard = m * rows_per_chunk",
        )
    clash = sorted(set(attributes or {}) & set(LAYOUT_KEYS))
    if clash:
        raise InputError(str(path), "attributes", f"keys {clash} are reserved by the format", "rename them")
    layout: dict[str, Any] = {
        "format": FORMAT_VERSION,
        "n_sequences": n_sequences,
        "k_slots": k_slots,
        "rows_per_chunk": rows_per_chunk,
        "rows_per_shard": rows_per_shard,
        "steps": STEPS,
        "beams": BEAMS,
        "max_range_mm": MAX_RANGE_MM,
    }
    built: dict[str, Any] = {}
    group = zarr.open_group(
        store=MemoryStore(built), mode="w-", zarr_format=3, attributes={**(attributes or {}), **layout}
    )
    for spec in ARRAYS:
        shape = spec.shape(n_sequences, k_slots)
        group.create_array(
            spec.name,
            shape=shape,
            dtype=spec.dtype,
            chunks=(rows_per_chunk, *shape[1:]),
            shards=(rows_per_shard, *shape[1:]),
            compressors=compressors(),
            fill_value=spec.fill_value,
            attributes={"unit": spec.unit, "description": spec.description},
        )
    metadata = {key: value.to_bytes() for key, value in built.items()}
    assert sorted(metadata) == sorted(METADATA_KEYS)
    if _metadata(path) != metadata:
        atomic.remove(path)
        for key in sorted(metadata, key=lambda k: k == "zarr.json"):  # the group's last
            atomic.write_bytes(path / key, metadata[key])
    return Layout(n_sequences, k_slots, rows_per_chunk, rows_per_shard)


def _metadata(path: StorePath) -> dict[str, bytes] | None:
    """The group's ``zarr.json`` files (METADATA_KEYS), by key; None if any is missing."""
    try:
        return {key: (path / key).read_bytes() for key in METADATA_KEYS}
    except (FileNotFoundError, NotADirectoryError, IsADirectoryError):
        return None


def shard_keys(path: StorePath | str | zarr.Group, shard_indices: list[int]) -> list[dict[str, str]]:
    """For each shard index: array name -> key (path relative to the group) of its shard file.

    ``path`` is the group's folder or URL, or the group already opened (its arrays' metadata is
    then taken from the group's store).
    """
    if isinstance(path, zarr.Group):
        metas = {spec.name: array(path, spec.name).metadata for spec in ARRAYS}
    else:
        path = store_path(path)
        metas = {
            spec.name: zarr.open_array(
                store=zarr_store(path / spec.name, read_only=True), mode="r", zarr_format=3
            ).metadata
            for spec in ARRAYS
        }
    return [
        {
            name: f"{name}/{meta.encode_chunk_key((i,) + (0,) * (len(meta.shape) - 1))}"
            for name, meta in metas.items()
        }
        for i in shard_indices
    ]


def missing_shards(path: StorePath | str) -> list[int]:
    """Shard indices not yet complete: some array lacks its shard file (a resumed run writes these)."""
    path = store_path(path)
    group = _open(path)
    indices = list(range(_layout(group, path).n_shards))
    present = list_files(path)
    return [
        i
        for i, k in zip(indices, shard_keys(group, indices))
        if not all(key in present for key in k.values())
    ]


def write_shard(
    path: StorePath | str,
    shard_index: int,
    arrays: dict[str, np.ndarray],
    guard: Callable[[], None] | None = None,
) -> list[FileRow]:
    """Write all sequences of one shard, for every array, atomically per file (see the module notes).

    ``arrays`` holds every array of ARRAYS with axis 0 = the shard's sequences ``[start, stop)``:
    scans (m, 47, 720) uint16 mm, pose (m, 47, 3), cmd (m, 47, 2), goal (m, 47, 2), obstacles and
    obstacle_velocity (m, K, 47, 2) NaN in empty slots, obstacle_kind (m, K) int8, obstacle_radius
    (m, K). Values are cast to the format's dtypes when that loses no kind (floats stay floats).
    Returns the manifest rows (path relative to the dataset's folder, bytes, sha256) of the shard's
    files, so nobody reads them back to hash them. ``guard`` (if given) is called before each file
    is renamed into place and raises to stop a writer that no longer owns the dataset.
    """
    path = store_path(path)
    encoded: dict[str, Any] = {}
    prototype = default_buffer_prototype()
    for (
        key
    ) in METADATA_KEYS:  # the group's metadata, read once: the layout and the shard keys come from this copy
        try:
            encoded[key] = prototype.buffer.from_bytes((path / key).read_bytes())
        except (FileNotFoundError, NotADirectoryError):
            raise (
                _no_group(path)
                if key == "zarr.json"
                else InputError(str(path), key, "missing", "call create_dataset first")
            ) from None
    memory = MemoryStore(encoded)
    group = zarr.open_group(store=memory, mode="r+", zarr_format=3)
    layout = _layout(group, path)
    start, stop = layout.shard_rows(shard_index)
    data = _checked(path, arrays, start, stop - start, layout.k_slots)
    (keys,) = shard_keys(group, [shard_index])
    for spec in ARRAYS:
        target = zarr.open_array(store=memory, path=spec.name, mode="r+", zarr_format=3).with_config(
            WRITE_CONFIG
        )
        target[start:stop] = data[spec.name]
    rows = []
    for key in keys.values():
        blob = encoded[key].to_bytes()
        # On disk the temporary lives in the dataset's parent folder, outside the Zarr store, so a
        # killed writer never leaves a stray key inside it; write_bytes fsyncs the shard's folder.
        if guard is not None:
            guard()
        try:
            atomic.write_bytes(
                path / key, blob, scratch=atomic.tmp_sibling(path / key, within=path.parent), within=path
            )
        except FileNotFoundError:
            raise InputError(
                str(path),
                "folder",
                "gone while a shard was written (moved or deleted)",
                "keep the dataset in place while it is written",
            ) from None
        rows.append(FileRow(f"{path.name}/{key}", len(blob), hashlib.sha256(blob).hexdigest()))
    return rows


def _checked(
    path: StorePath, arrays: dict[str, np.ndarray], start: int, rows: int, k_slots: int
) -> dict[str, np.ndarray]:
    """The arrays cast to the format's dtypes, after checking names, shapes, ranges and empty slots."""
    file = str(path)
    if set(arrays) != set(ARRAY_SPECS):
        missing, extra = sorted(set(ARRAY_SPECS) - set(arrays)), sorted(set(arrays) - set(ARRAY_SPECS))
        raise InputError(
            file, "arrays", f"missing {missing}, unexpected {extra}", f"pass exactly {sorted(ARRAY_SPECS)}"
        )
    out = {}
    for spec in ARRAYS:
        a = np.asarray(arrays[spec.name])
        want = spec.shape(rows, k_slots)
        if a.shape != want:
            raise InputError(
                file,
                spec.name,
                f"shape {a.shape}, expected {want} for sequences {start}..{start + rows - 1}",
                "pass one whole shard per call",
            )
        if not np.can_cast(a.dtype, spec.dtype, casting="same_kind"):
            raise InputError(
                file, spec.name, f"dtype {a.dtype} cannot become {spec.dtype}", f"pass {spec.dtype} values"
            )
        if np.issubdtype(np.dtype(spec.dtype), np.integer) and a.size:
            info = np.iinfo(spec.dtype)
            lo, hi = a.min(), a.max()
            if lo < info.min or hi > info.max:
                raise InputError(
                    file, spec.name, f"values {lo}..{hi} overflow {spec.dtype}", "pass values in range"
                )
        out[spec.name] = np.ascontiguousarray(a, dtype=spec.dtype)
    if rows and out["scans"].max() > MAX_RANGE_MM:
        row = int(np.flatnonzero((out["scans"] > MAX_RANGE_MM).any(axis=(1, 2)))[0])
        raise InputError(
            file,
            "scans",
            f"range above {MAX_RANGE_MM} mm",
            "clip ranges at the max range (5000 = no return)",
            row=start + row,
        )
    kind = out["obstacle_kind"]
    bad_kind = ~np.isin(kind, list(OBSTACLE_KINDS))
    if bad_kind.any():
        row = int(np.flatnonzero(bad_kind.any(axis=1))[0])
        raise InputError(
            file,
            "obstacle_kind",
            f"values outside {OBSTACLE_KINDS}",
            "use 0 empty, 1 critical, 2 random",
            row=start + row,
        )
    all_nan = np.isnan(out["obstacles"]).all(axis=(2, 3))
    all_finite = np.isfinite(out["obstacles"]).all(axis=(2, 3))
    wrong = np.where(kind == EMPTY, ~all_nan, ~all_finite)
    if wrong.any():
        row = int(np.flatnonzero(wrong.any(axis=1))[0])
        raise InputError(
            file,
            "obstacles",
            "empty slots must be all NaN and used slots finite",
            f"fill slots of kind {EMPTY} with NaN, others with positions",
            row=start + row,
        )
    return out


def write_samples(path: StorePath | str, table: pa.Table) -> None:
    """Write ``samples.parquet`` atomically after checking it against SAMPLES_SCHEMA.

    One row per sequence in array order: ``sequence_id`` must be 0 .. n-1, and n must equal the
    sibling ``dataset.zarr``'s sequence count when that exists.
    """
    path = store_path(path)
    file = str(path)
    missing = [n for n in SAMPLES_SCHEMA.names if n not in table.column_names]
    if missing:
        raise InputError(
            file, "columns", f"missing {missing}", f"give every column of {SAMPLES_SCHEMA.names}"
        )
    try:
        table = table.select(SAMPLES_SCHEMA.names).cast(SAMPLES_SCHEMA)
    except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError) as exc:
        raise InputError(
            file,
            "schema",
            f"columns do not fit SAMPLES_SCHEMA ({exc})",
            "give non-null values of the schema's types",
        ) from None
    n = table.num_rows
    if not np.array_equal(table.column("sequence_id").to_numpy(), np.arange(n)):
        raise InputError(file, "sequence_id", "not 0 .. n-1 in order", "one row per sequence, in array order")
    kinds = set(table.column("kind").unique().to_pylist())
    if not kinds <= set(SEQUENCE_KINDS):
        raise InputError(
            file, "kind", f"values {sorted(kinds - set(SEQUENCE_KINDS))}", f"use {SEQUENCE_KINDS}"
        )
    zarr_path = path.parent / DATASET_ZARR
    if (zarr_path / "zarr.json").is_file() and (layout := read_layout(zarr_path)).n_sequences != n:
        raise InputError(
            file,
            "rows",
            f"{n} rows, but {zarr_path} has {layout.n_sequences} sequences",
            "write one row per sequence",
        )
    write_parquet(table, path)


def write_file_manifest(folder: StorePath | str, known: Iterable[FileRow] = ()) -> pa.Table:
    """Write ``<folder>/manifest.parquet`` (every file's path, bytes, sha256, sorted) atomically; return it.

    Refuses a folder whose dataset is incomplete (missing shards or no ``samples.parquet``), so a
    manifest always describes a whole dataset. ``known`` rows (what ``write_shard`` returned) are
    trusted while their size matches and are not read again.
    """
    folder = store_path(folder)
    zarr_path = folder / DATASET_ZARR
    if not (folder / SAMPLES_FILE).is_file():
        raise LfhcpError(
            f"{folder / SAMPLES_FILE}: missing. Fix: call write_samples before write_file_manifest"
        )
    if zarr_path.is_dir() and (missing := missing_shards(zarr_path)):
        raise LfhcpError(
            f"{zarr_path}: shards {missing[:10]} are missing. Fix: write them before write_file_manifest"
        )
    table = manifest_table(folder_rows(folder, known={row.path: row for row in known}))
    write_parquet(table, folder / MANIFEST_FILE)
    return table
