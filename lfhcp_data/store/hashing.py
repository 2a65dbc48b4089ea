"""Content hashes and fingerprints: sha256 over files and over canonical JSON."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

CHUNK = 1 << 20


def sha256_file(path: Path | Any) -> str:
    """Hex sha256 of a file's bytes (a local path or a URL path), read in 1 MiB chunks."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        while block := f.read(CHUNK):
            h.update(block)
    return h.hexdigest()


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


def fingerprint(
    stage: str, code_version: str, config: Mapping[str, Any], inputs: Mapping[str, str]
) -> str:
    """The identity of a stage output: sha256 of (stage, code version, resolved config, input fingerprints)."""
    payload = {"stage": stage, "code_version": code_version, "config": dict(config), "inputs": dict(inputs)}
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()


def files_digest(entries: Iterable[tuple[str, int, str]]) -> str:
    """sha256 over sorted (path, bytes, sha256) rows: the content fingerprint of a set of files."""
    h = hashlib.sha256()
    for path, size, digest in sorted(entries):
        h.update(f"{path}\0{size}\0{digest}\n".encode())
    return h.hexdigest()
