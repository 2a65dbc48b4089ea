"""``lfhcp-data train-planner``: a versioned planner folder, skipped when complete, retrained when
anything it depends on changes, verifiable, and the same dataset fingerprint from a run as from its
published version."""

from __future__ import annotations

import json
from pathlib import Path

from lfhcp_data.layout import COMPLETE, MANIFEST
from lfhcp_data.planner import load_planner
from lfhcp_data.store.manifest import StageManifest
from tests.runs import invoke

#: The small, fast planner of conftest.small_config, as --set overrides of the quick pipeline's [planner].
SMALL = [
    f"--set=planner.{key}"
    for key in (
        "embed_dim=32",
        "feedforward=64",
        "cnn_channels=[8, 16]",
        "batch_size=64",
        "learning_rate=0.003",
        "steps=20",
        "log_every=10",
        "validate_every=10",
        "checkpoint_every=10",
        "val_batches=2",
        "test_batches=2",
        "loader_workers=0",
    )
]


def manifest_of(folder: Path) -> StageManifest:
    return StageManifest.model_validate_json((folder / MANIFEST).read_text())


def test_trains_once_then_skips_and_verifies(learnable: str, tmp_path: Path):
    out = tmp_path / "planner"
    first = invoke("train-planner", learnable, "--out", str(out), *SMALL)
    assert first.exit_code == 0, first.output
    assert "train-planner: done" in first.output and (out / COMPLETE).is_file()
    manifest = manifest_of(out)
    assert manifest.stage == "train-planner" and manifest.rows["steps"] == 20
    assert manifest.inputs == {
        "dataset0": json.loads((Path(learnable) / "dataset.json").read_text())["fingerprint"]
    }
    assert "loader_workers" not in manifest.config["planner"]  # speed only: never part of the fingerprint
    assert load_planner(out).config.steps == 20 and not (out / "checkpoint.pt").exists()

    again = invoke("train-planner", learnable, "--out", str(out), *SMALL, "--set", "planner.loader_workers=1")
    assert again.exit_code == 0, again.output
    assert "complete, skipped" in again.output and manifest_of(out).fingerprint == manifest.fingerprint

    checked = invoke("verify", str(out))
    assert checked.exit_code == 0, checked.output
    assert "intact" in checked.output and "(artefact)" in checked.output

    weights = out / "model.pt"
    weights.write_bytes(weights.read_bytes()[:-1] + bytes([weights.read_bytes()[-1] ^ 1]))
    damaged = invoke("verify", str(out))
    assert damaged.exit_code == 1 and "model.pt" in damaged.output

    longer = invoke("train-planner", learnable, "--out", str(out), *SMALL, "--set", "planner.steps=30")
    assert longer.exit_code == 0, longer.output
    assert "train-planner: done" in longer.output and manifest_of(out).rows["steps"] == 30
    assert manifest_of(out).fingerprint != manifest.fingerprint


def test_a_run_trains_as_its_published_version(learnable: str, tmp_path: Path):
    run = Path(learnable).parents[1] / "run"  # conftest.publish_arrays published this run
    out = tmp_path / "from-run"
    result = invoke("train-planner", "--run", str(run), "--out", str(out), *SMALL)
    assert result.exit_code == 0, result.output
    published = json.loads((Path(learnable) / "dataset.json").read_text())["fingerprint"]
    assert manifest_of(out).inputs == {"dataset0": published}
    (ref,) = load_planner(out).datasets
    assert ref.fingerprint == published and ref.version == "0.0.0-run"


def test_a_refused_dataset_leaves_no_folder(learnable: str, tmp_path: Path):
    out = tmp_path / "planner"
    result = invoke("train-planner", str(tmp_path / "nothing-here"), "--out", str(out), *SMALL)
    assert result.exit_code == 1 and "nothing-here: path: no such folder" in result.output
    assert not out.exists()
    result = invoke("train-planner", "--out", str(out), *SMALL)
    assert result.exit_code == 1 and "no dataset given" in result.output and not out.exists()
    # Refused once training is being set up (the learnable dataset holds no open-space sequence):
    result = invoke(
        "train-planner", learnable, "--out", str(out), *SMALL, "--set", 'planner.kinds=["open_space"]'
    )
    assert result.exit_code == 1 and "no train items of kind open_space" in result.output
    assert not out.exists()
    out.mkdir()  # a folder the user made is kept, empty
    assert (
        invoke(
            "train-planner", learnable, "--out", str(out), *SMALL, "--set", 'planner.kinds=["open_space"]'
        ).exit_code
        == 1
    )
    assert out.is_dir() and not any(out.iterdir())
