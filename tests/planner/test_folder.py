"""The model folder: its files and manifest, the round trip through load_planner, and its refusals."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import torch

from lfhcp_data.errors import InputError
from lfhcp_data.layout import MANIFEST_FILE
from lfhcp_data.planner import MotionPlannerTransformer, load_planner
from lfhcp_data.planner.folder import (
    CARD_FILE,
    CONFIG_FILE,
    LOG_FILE,
    LOG_SCHEMA,
    METRICS_FILE,
    WEIGHTS_FILE,
    write_manifest,
)

FILES = {CARD_FILE, CONFIG_FILE, LOG_FILE, METRICS_FILE, WEIGHTS_FILE}


def test_folder_holds_its_files_and_a_manifest_of_them(trained):
    out, summary = trained
    assert {p.name for p in out.iterdir()} == FILES | {MANIFEST_FILE}
    manifest = pq.read_table(out / MANIFEST_FILE).to_pydict()
    assert sorted(manifest["path"]) == sorted(FILES)
    for path, size, digest in zip(manifest["path"], manifest["bytes"], manifest["sha256"]):
        data = (out / path).read_bytes()
        assert len(data) == size and hashlib.sha256(data).hexdigest() == digest
    assert pq.read_schema(out / LOG_FILE).equals(LOG_SCHEMA, check_metadata=False)
    config = json.loads((out / CONFIG_FILE).read_text())
    assert config["format"] == "lfhcp-planner/1" and config["parameters"] == summary.parameters
    assert config["datasets"][0]["fingerprint"] == summary.datasets[0].fingerprint
    metrics = json.loads((out / METRICS_FILE).read_text())
    assert (
        metrics["beats_baselines"] is True
        and metrics["test"]["planner"]["loss"] == summary.metrics.errors["planner"].loss
    )
    card = (out / CARD_FILE).read_text()
    assert summary.datasets[0].fingerprint in card and "repeat the last action" in card


def test_load_planner_gives_the_trained_outputs(trained):
    out, summary = trained
    planner = load_planner(out)
    assert (planner.history, planner.horizon) == (5, 5) and not planner.model.training
    state = torch.load(out / WEIGHTS_FILE, weights_only=True)
    reference = MotionPlannerTransformer(planner.config)
    reference.load_state_dict(state)
    reference.eval()
    torch.manual_seed(0)
    scans, past, goal = torch.rand(3, 5, 720) * 5, torch.randn(3, 5, 2), torch.randn(3, 2)
    with torch.no_grad():
        assert torch.equal(planner.model(scans, past, goal), reference(scans, past, goal))
    assert planner.datasets == summary.datasets


def copy_of(trained, tmp_path: Path) -> Path:
    return Path(shutil.copytree(trained[0], tmp_path / "copy"))


def write_config(folder: Path, text: str) -> None:
    """Replace config.json and rehash the manifest over it, so that the checks after the manifest's run."""
    (folder / CONFIG_FILE).write_text(text)
    write_manifest(folder)


def test_a_folder_without_config_is_refused(tmp_path: Path):
    with pytest.raises(InputError, match="no such folder"):
        load_planner(tmp_path / "absent")
    with pytest.raises(InputError, match="not a planner folder"):
        load_planner(tmp_path)


@pytest.mark.parametrize(
    ("fmt", "message"),
    [
        ("lfhcp-planner/2", "newer"),
        ("lfhcp-planner/0", "older"),
        ("lfhcp-dataset/1", "not a planner format"),
        (None, "not a planner format"),
    ],
)
def test_an_unknown_format_is_refused(trained, tmp_path: Path, fmt, message: str):
    folder = copy_of(trained, tmp_path)
    config = json.loads((folder / CONFIG_FILE).read_text())
    config["format"] = fmt
    write_config(folder, json.dumps(config))
    with pytest.raises(InputError, match=message):
        load_planner(folder)


def test_bad_weights_and_configurations_are_refused(trained, tmp_path: Path):
    folder = copy_of(trained, tmp_path)
    config = json.loads((folder / CONFIG_FILE).read_text())
    config["planner"]["embed_dim"] = 64
    write_config(folder, json.dumps(config))
    with pytest.raises(InputError, match="model.pt: weights: not this configuration's"):
        load_planner(folder)
    config["planner"]["unknown_key"] = 1
    write_config(folder, json.dumps(config))
    with pytest.raises(InputError, match="config.json: planner.unknown_key"):
        load_planner(folder)
    write_config(folder, "{")
    with pytest.raises(InputError, match="not valid JSON"):
        load_planner(folder)
    shutil.copy(trained[0] / CONFIG_FILE, folder / CONFIG_FILE)
    (folder / WEIGHTS_FILE).write_bytes(b"not a torch file")
    write_manifest(folder)
    with pytest.raises(InputError, match="model.pt: weights: not a plain state dict"):
        load_planner(folder)
    (folder / WEIGHTS_FILE).unlink()
    with pytest.raises(InputError, match="model.pt: file: missing"):
        load_planner(folder)


def test_weights_and_configuration_are_checked_against_the_manifest(trained, tmp_path: Path):
    folder = copy_of(trained, tmp_path)
    (folder / WEIGHTS_FILE).write_bytes((folder / WEIGHTS_FILE).read_bytes() + b"\0")
    with pytest.raises(InputError, match="model.pt: manifest: .* bytes, the folder's manifest.parquet lists"):
        load_planner(folder)
    shutil.copy(trained[0] / WEIGHTS_FILE, folder / WEIGHTS_FILE)
    config = json.loads((folder / CONFIG_FILE).read_text())
    config["planner"]["dropout"] = 0.2
    (folder / CONFIG_FILE).write_text(json.dumps(config, indent=2) + "\n")  # the same size, other bytes
    with pytest.raises(InputError, match="config.json: manifest: its sha256 differs"):
        load_planner(folder)
    (folder / "manifest.parquet").unlink()
    with pytest.raises(InputError, match="manifest.parquet: file: missing"):
        load_planner(folder)
