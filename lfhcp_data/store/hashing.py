"""Content hashes and fingerprints: sha256 over files and over canonical JSON."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Protocol

BLOCK = 1 << 22  # bytes read per call while hashing (4 MiB)
HASH_THREADS = 4  # hashlib releases the GIL on large buffers, so a few threads keep the disk busy


class Hashed(Protocol):
    """A file its writer has hashed already (a manifest row: FileRow, OutputFile)."""

    @property
    def bytes(self) -> int: ...

    @property
    def sha256(self) -> str: ...


def sha256_stream(open_file: Callable[[], Any], progress: Callable[[int], None] | None = None) -> str:
    """Hex sha256 of a binary file object's bytes, reading BLOCK bytes at a time; reports bytes read."""
    h = hashlib.sha256()
    with open_file() as f:
        while block := f.read(BLOCK):
            h.update(block)
            if progress is not None:
                progress(len(block))
    return h.hexdigest()


def sha256_file(path: Path | Any, progress: Callable[[int], None] | None = None) -> str:
    """Hex sha256 of a file's bytes (a local path or a URL path)."""
    return sha256_stream(lambda: path.open("rb"), progress)


def hash_files(
    folder: Path | Any,
    sizes: Mapping[str, int],
    known: Mapping[str, Hashed] | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, str]:
    """Hex sha256 of every file of ``sizes`` (POSIX path relative to ``folder`` -> size), on HASH_THREADS threads.

    A file of ``known`` (a row its writer hashed) whose recorded size is the listed one is not read
    again: its recorded sha256 is trusted.
    """
    known = known or {}
    digests = {
        rel: hashed.sha256
        for rel, size in sizes.items()
        if (hashed := known.get(rel)) is not None and hashed.bytes == size
    }
    unread = [rel for rel in sizes if rel not in digests]
    with ThreadPoolExecutor(HASH_THREADS) as pool:
        digests.update(zip(unread, pool.map(lambda rel: sha256_file(folder / rel, progress), unread)))
    return {rel: digests[rel] for rel in sizes}


def sha256_tree(root: Path) -> str:
    """Hex sha256 of a file, or of a folder as the sorted (relative path, file hash) pairs of its files."""
    root = Path(root)
    if root.is_file():
        return sha256_file(root)
    h = hashlib.sha256()
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        h.update(f"{p.relative_to(root).as_posix()}\0{sha256_file(p)}\n".encode())
    return h.hexdigest()


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no whitespace: equal data gives equal text, hence equal hashes."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)


def fingerprint(stage: str, code: str, config: Mapping[str, Any], inputs: Mapping[str, str]) -> str:
    """The identity of a stage output: sha256 of (stage, its code's sha256, resolved config, input fingerprints)."""
    payload = {"stage": stage, "code": code, "config": dict(config), "inputs": dict(inputs)}
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()


def files_digest(entries: Iterable[tuple[str, int, str]]) -> str:
    """sha256 over sorted (path, bytes, sha256) rows: the content fingerprint of a set of files."""
    h = hashlib.sha256()
    for path, size, digest in sorted(entries):
        h.update(f"{path}\0{size}\0{digest}\n".encode())
    return h.hexdigest()
