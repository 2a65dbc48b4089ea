"""Placing a donor's stage folder into another run: whole or absent, hard-linked, never through a link."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.experiment.reuse import place_copy


def donor(tmp_path: Path) -> Path:
    folder = tmp_path / "donor" / "hallucinate"
    (folder / "nested").mkdir(parents=True)
    (folder / "model.pt").write_bytes(b"weights")
    (folder / "nested" / "part.parquet").write_bytes(b"rows")
    return folder


def test_a_placed_folder_holds_the_same_files_as_hard_links_and_replaces_a_stale_one(tmp_path):
    source = donor(tmp_path)
    target = tmp_path / "run" / "hallucinate"
    target.mkdir(parents=True)
    (target / "stale.txt").write_text("an older build")
    place_copy(source, target)
    assert sorted(p.relative_to(target).as_posix() for p in target.rglob("*") if p.is_file()) == [
        "model.pt",
        "nested/part.parquet",
    ]
    assert os.stat(target / "model.pt").st_ino == os.stat(source / "model.pt").st_ino
    assert [p.name for p in target.parent.iterdir()] == ["hallucinate"]  # no staging folder left


def test_a_donor_holding_a_link_is_refused_and_the_target_is_untouched(tmp_path):
    source = donor(tmp_path)
    (tmp_path / "outside").write_text("secret")
    (source / "escape").symlink_to(tmp_path / "outside")
    target = tmp_path / "run" / "hallucinate"
    with pytest.raises(InputError, match="symbolic link"):
        place_copy(source, target)
    assert not target.exists()
