"""read_source picks the reader from the source's name and refuses anything else clearly."""

from __future__ import annotations

import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.sources import ACCEPTED_KINDS, read_source
from tests.factories import recording, write_pickle


@pytest.mark.parametrize("suffix", [".p", ".pkl", ".pickle", ".PKL"])
def test_pickle_suffixes(tmp_path, suffix, config):
    assert len(read_source(write_pickle(tmp_path / f"rec{suffix}", recording(300)), config).t) == 300


def test_synthetic_needs_no_file(config):
    assert len(read_source("synthetic", config).t) == 6000


@pytest.mark.parametrize(
    ("make", "problem"),
    [
        (
            lambda tmp: (tmp / "notes.txt").write_text("hi") and tmp / "notes.txt",
            "unknown kind of file (.txt)",
        ),
        (
            lambda tmp: (tmp / "README").write_text("hi") and tmp / "README",
            "unknown kind of file (no suffix)",
        ),
        (lambda tmp: tmp / "absent.p", "does not exist"),
        (lambda tmp: (tmp / "folder").mkdir() or tmp / "folder", "is a directory without metadata.yaml"),
    ],
    ids=["txt", "no-suffix", "missing", "plain-directory"],
)
def test_anything_else_is_refused_listing_the_accepted_kinds(tmp_path, make, problem, config):
    path = make(tmp_path)
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    assert caught.value.file == str(path) and problem in caught.value.problem
    assert ACCEPTED_KINDS in caught.value.fix
    for kind in (".parquet", ".csv", ".bag", ".db3", ".mcap", "metadata.yaml", "synthetic"):
        assert kind in caught.value.fix
