"""The progress record of an export: what it is an export of, and which of its files are finished.

``<DEST>/.lfhcp-export.json`` holds the export's identity (format, the source dataset's version and
content fingerprint, the options, and the lfhcp-data and pyarrow versions, which fix the bytes),
every finished file with its size and sha256, and ``complete``, true once the last file is written.
Files are written whole under their final names before they are listed, so after a kill the next
run keeps each listed file whose size still matches, rewrites the others (same inputs, same bytes)
and ends with the tree of an uninterrupted export. The record has no timestamps, so it is part of
that tree too. A destination that holds another export, or anything else, is refused.
"""

from __future__ import annotations

import json
from typing import Any

from lfhcp_data.errors import InputError
from lfhcp_data.export.files import WrittenFile, write_small
from lfhcp_data.layout import TMP_PREFIX
from lfhcp_data.store.atomic import remove
from lfhcp_data.store.location import StorePath, list_files

RECORD_FILE = ".lfhcp-export.json"


class ExportRecord:
    """The record of the export into ``dest`` with ``identity`` (see the module docstring)."""

    def __init__(
        self, dest: StorePath, identity: dict[str, Any], files: dict[str, dict[str, Any]], complete: bool
    ):
        self.dest, self.identity, self.files, self.complete = dest, identity, files, complete
        self.written = 0  # files this run wrote

    @classmethod
    def open(cls, dest: StorePath, identity: dict[str, Any]) -> ExportRecord:
        """The record of an export into ``dest``: resumed if it is this export, new if ``dest`` is empty.

        Leftover temporaries of a killed writer are removed; listed files that are missing or have
        another size are forgotten (they will be written again).
        """
        on_disk = list_files(dest)
        leftovers = [rel for rel in on_disk if rel.rsplit("/", 1)[-1].startswith(TMP_PREFIX)]
        if RECORD_FILE not in on_disk:
            if len(on_disk) > len(leftovers):
                other = sorted(set(on_disk) - set(leftovers))
                raise InputError(
                    str(dest),
                    "--to",
                    f"not empty and holds no lfhcp-data export ({len(other)} files, e.g. {other[0]})",
                    "export into an empty or new folder",
                )
            for rel in leftovers:
                remove(dest / rel)
            record = cls(dest, identity, {}, False)
            record._save()  # from now on the folder is this export's, whatever happens next
            return record
        try:
            document = json.loads((dest / RECORD_FILE).read_bytes())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(
                str(dest / RECORD_FILE),
                "json",
                f"not a readable export record ({exc})",
                "delete the folder and export again",
            ) from None
        if document.get("identity") != identity:
            raise InputError(
                str(dest),
                "--to",
                f"holds another export ({_differences(document.get('identity') or {}, identity)})",
                "export into an empty or new folder, or delete this one to replace it",
            )
        for rel in leftovers:
            remove(dest / rel)
        files = {
            rel: row for rel, row in document.get("files", {}).items() if on_disk.get(rel) == row.get("bytes")
        }
        return cls(
            dest,
            identity,
            files,
            bool(document.get("complete")) and len(files) == len(document.get("files", {})),
        )

    def done(self, *rels: str) -> bool:
        """Whether every file of ``rels`` is finished."""
        return all(rel in self.files for rel in rels)

    def add(self, *written: WrittenFile) -> None:
        """List finished files and save the record."""
        for w in written:
            self.files[w.path] = {"bytes": w.bytes, "sha256": w.sha256}
        self.written += len(written)
        self._save()

    def finish(self) -> None:
        """Mark the export complete and save the record."""
        self.complete = True
        self._save()

    def _save(self) -> None:
        document = {
            "identity": self.identity,
            "complete": self.complete,
            "files": dict(sorted(self.files.items())),
        }
        write_small(self.dest, RECORD_FILE, (json.dumps(document, indent=2, sort_keys=True) + "\n").encode())


def _differences(old: dict[str, Any], new: dict[str, Any]) -> str:
    """Which identity keys differ, e.g. "format lerobot, not hf"."""
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    return "; ".join(f"{k} {old.get(k)!r}, not {new.get(k)!r}" for k in keys) or "its record is unreadable"
