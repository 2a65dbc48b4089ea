"""Issue 23 items 1, 2 and 11 (first half): a command's ``--out`` or ``--to`` never deletes what
another command made, never writes into a published version however the path is spelled, and a
destination that is a link is one error line."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from lfhcp_data.layout import DATASET_JSON
from lfhcp_data.store.artefact import ArtefactFolder, Built, build_artefact
from tests.evaluate.helpers import world
from tests.faults.support import assert_refused, invoke


def contents(root: Path) -> dict[str, str]:
    """Every file under ``root`` -> the sha256 of its bytes."""
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def made_by(folder: Path, kind: str) -> Path:
    """A complete artefact folder of ``kind`` (as train-planner, evaluate or a stage leave one)."""

    def build(out):
        (out / "model.pt").write_bytes(b"weights")
        return Built(rows={"files": 1})

    build_artefact(folder, kind, "lfhcp_data.store.artefact", {"kind": kind}, {}, build)
    return folder


@pytest.fixture
def worlds(tmp_path: Path) -> Path:
    path = tmp_path / "worlds.json"
    path.write_text(worlds_json(WorldsFile(source="test", worlds=[world("empty")])))
    return path


@pytest.mark.parametrize("owner", ["train-planner", "render", "hallucinate"])
def test_evaluate_never_takes_another_commands_folder(tmp_path, worlds, owner):
    """Before: ``evaluate straight --out RUN/render`` exited 0 and replaced 339 render files."""
    folder = made_by(tmp_path / owner, owner)
    before = contents(folder)
    outcome = invoke(
        "evaluate",
        "straight",
        "--worlds",
        str(worlds),
        "--trials",
        "1",
        "--workers",
        "1",
        "--out",
        str(folder),
    )
    match = assert_refused(outcome, file=str(folder), field="folder")
    assert f"lfhcp-data {owner}" in match["problem"]
    assert contents(folder) == before


def test_train_planner_never_takes_a_stage_folder(tmp_path, dataset):
    """Before: ``train-planner PUB --out RUN/hallucinate`` exited 0 and deleted 29 of 33 files."""
    folder = made_by(tmp_path / "run" / "hallucinate", "hallucinate")
    before = contents(folder)
    outcome = invoke("train-planner", str(dataset), "--out", str(folder))
    assert "hallucinate" in assert_refused(outcome, file=str(folder), field="folder")["problem"]
    assert contents(folder) == before


def test_a_folder_an_older_release_made_is_known_by_its_manifest(tmp_path, worlds):
    folder = made_by(tmp_path / "planner", "train-planner")
    (folder / "_KIND").unlink()  # what an earlier release left: a manifest, no kind marker
    assert ArtefactFolder(folder).kind() == "train-planner"
    outcome = invoke("evaluate", "straight", "--worlds", str(worlds), "--trials", "1", "--out", str(folder))
    assert_refused(outcome, file=str(folder), field="folder")


def test_the_same_command_still_rebuilds_its_own_folder(tmp_path, worlds):
    out = tmp_path / "eval"
    for trials in ("1", "2"):
        outcome = invoke(
            "evaluate",
            "straight",
            "--worlds",
            str(worlds),
            "--trials",
            trials,
            "--workers",
            "1",
            "--out",
            str(out),
        )
        assert outcome.code == 0, outcome.output
    assert json.loads((out / "manifest.json").read_text())["config"]["trials"] == 2


def spellings(version: Path, tmp_path: Path) -> dict[str, Path]:
    """Ways to name a folder inside ``version`` without its path as a prefix."""
    link = tmp_path / "link"
    link.symlink_to(version)
    return {"dotdot": version / ".." / version.name / "exp", "link": link / "exp", "itself": version}


@pytest.mark.parametrize("spelling", ["dotdot", "link", "itself"])
def test_an_export_never_writes_into_a_published_version(dataset, tmp_path, spelling):
    """Before: ``--to PUB/../1.0.0/exp2`` or ``--to LINK/exp3`` wrote into the version."""
    before = contents(dataset)
    dest = spellings(dataset, tmp_path)[spelling]
    assert_refused(
        invoke("export", str(dataset), "--format", "hf", "--to", str(dest)), file=str(dest), field="--to"
    )
    assert contents(dataset) == before


def test_an_export_never_writes_into_another_published_version(dataset, tmp_path):
    other = tmp_path / "other" / "2.0.0"
    other.mkdir(parents=True)
    (other / DATASET_JSON).write_text("{}")
    assert_refused(
        invoke("export", str(dataset), "--format", "hf", "--to", str(other / "x")),
        file=str(other),
        field="--to",
    )
    assert sorted(p.name for p in other.iterdir()) == [DATASET_JSON]


def test_evaluate_and_train_planner_never_write_into_a_published_version(dataset, worlds):
    before = contents(dataset)
    for args in (
        ["evaluate", "straight", "--worlds", str(worlds), "--out"],
        ["train-planner", str(dataset), "--out"],
    ):
        assert_refused(invoke(*args, str(dataset / "out")), file="out", field="folder")
    assert contents(dataset) == before


def test_an_export_to_a_dangling_link_is_one_error_line(dataset, tmp_path):
    """Before: a FileExistsError traceback."""
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    assert_refused(
        invoke("export", str(dataset), "--format", "lerobot", "--to", str(dangling)),
        file=str(dangling),
        field="--to",
    )
    assert not (tmp_path / "nowhere").exists()
