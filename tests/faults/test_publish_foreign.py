"""Issue 13, case 5: publish never deletes a file it did not write.

Today publish looks only at the top-level names of ``DEST/X.Y.Z/`` before a recursive delete, so a
user's file inside ``dataset.zarr/``, or a user's own ``README.md``, is deleted and the publish
reports success. A non-empty destination that publish cannot prove to be its own partial copy
must be refused, with every file in it left as it was; its own interrupted copy is still completed.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.faults.support import assert_refused, files_under, invoke


def destination_with(dest: Path, rel: str, data: bytes) -> Path:
    """``DEST/1.0.0/<rel>`` holding a user's file; returns its path."""
    path = dest / "1.0.0" / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    "rel",
    ["dataset.zarr/mydata.bin", "README.md", "dataset.zarr/scans/c/9/0/0"],
    ids=["inside-dataset.zarr", "a-dataset-name", "a-shard-name"],
)
def test_publish_refuses_a_destination_holding_a_users_file_and_keeps_it(dataset_run, tmp_path, rel):
    from lfhcp_data.dataset.publish import publish_run
    from lfhcp_data.errors import LfhcpError

    dest = tmp_path / "dest"
    mine = destination_with(dest, rel, b"the user's own bytes\n")
    before = files_under(dest)
    with pytest.raises(LfhcpError) as raised:
        publish_run(dataset_run, str(dest), "1.0.0", command="test")
    assert mine.read_bytes() == b"the user's own bytes\n", (
        "publish deleted or changed a file it did not write"
    )
    assert files_under(dest) == before, "publish changed the destination it refused"
    assert str(dest / "1.0.0") in str(raised.value), (
        f"the error does not name the destination folder: {raised.value}"
    )


def test_publish_command_refuses_it_in_one_error_line(dataset_run, tmp_path):
    dest = tmp_path / "dest"
    mine = destination_with(dest, "dataset.zarr/mydata.bin", b"mine")
    outcome = invoke("publish", "--run", str(dataset_run), "--to", str(dest), "--version", "1.0.0")
    assert_refused(outcome, file=str(dest / "1.0.0"))
    assert mine.read_bytes() == b"mine" and not (dest / "1.0.0" / "dataset.json").exists()


def test_publish_completes_its_own_interrupted_copy(dataset_run, tmp_path, monkeypatch):
    """Guard (passes today): a publish killed before its last write (dataset.json) is completed by
    the same publish, so the refusal above must recognise publish's own partial copy."""
    from lfhcp_data.dataset.publish import publish_run
    from lfhcp_data.dataset.verify import verify_dataset

    dest, fired = tmp_path / "dest", []
    for name in ("replace", "rename"):
        real = getattr(os, name)

        def interrupt(src, dst, *args, _real=real, **kwargs):
            if os.fspath(dst).endswith("dataset.json"):
                fired.append(dst)
                raise KeyboardInterrupt  # as a Ctrl-C or a kill just before the version becomes visible
            return _real(src, dst, *args, **kwargs)

        monkeypatch.setattr(os, name, interrupt)
    with pytest.raises(KeyboardInterrupt):
        publish_run(dataset_run, str(dest), "1.0.0", command="test")
    monkeypatch.undo()
    assert fired, "the injection never fired: publish wrote dataset.json by another route"
    assert (dest / "1.0.0" / "dataset.zarr").is_dir() and not (dest / "1.0.0" / "dataset.json").exists()
    result = publish_run(dataset_run, str(dest), "1.0.0", command="test")
    assert result.status == "published" and verify_dataset(result.url).ok
