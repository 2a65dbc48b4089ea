"""Issue 23, items 3, 4, 7, 9 and 10: what the planner's readers and its training trust.

- 3: ``load_planner`` checks ``model.pt`` and ``config.json`` against the folder's manifest, so other
  valid weights put in place of the trained ones are refused, not evaluated;
- 4: a planner folder's files are plain files: a link (to ``/dev/zero``, to weights elsewhere) or a
  FIFO is refused, and what is read is bounded before it is parsed;
- 7: planner sizes inside each key's range whose network no machine trains (parameters, training
  memory) are refused before anything is built, naming the ``--set`` or the file and the keys;
  ``cnn_channels`` items are bounded;
- 9: a missing shard is found before the first step (the shard indexes, as ``verify --quick``), and
  an error raised in a DataLoader worker reaches the user as its one line;
- 10: a hostile ``model.pt`` or ``checkpoint.pt`` (a pickle with a ``__reduce__`` payload) is refused
  in one line, never quoting torch's advice to load it with ``weights_only=False``.

Calls that could hang or exhaust memory run in a probe (``support.probe``), or as a CLI child with a
memory limit, so a failure costs the suite a timeout, not the machine.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from lfhcp_data.errors import InputError
from lfhcp_data.planner import load_planner, train_planner
from lfhcp_data.planner.folder import CHECKPOINT_FILE, CONFIG_FILE, WEIGHTS_FILE
from lfhcp_data.planner.training import StepReport
from tests.faults.support import (
    assert_error_names,
    assert_probe_refused,
    assert_refused,
    invoke,
    probe,
    reseal,
    run_cli,
    shard_file,
)
from tests.planner.conftest import learnable, one_thread, small_config  # noqa: F401 (fixtures)
from tests.planner.test_train_planner_cli import SMALL

HANG_TIMEOUT_S = 30.0
CLI_MEMORY_CAP = 3_000_000_000  # bytes of heap a training child may take (its thread arenas reserve ~1.5 GB)
LOAD = {"load_planner": "lfhcp_data.planner.folder"}
TRAIN = {
    "train_planner": "lfhcp_data.planner.run",
    "small_config": "tests.planner.conftest",
    "Path": "pathlib",
}
ADVICE = ("weights_only", "will likely succeed")  # what torch suggests when it refuses a pickle


@pytest.fixture(scope="module")
def trained(learnable: str, tmp_path_factory: pytest.TempPathFactory) -> Path:  # noqa: F811
    """A small planner folder as train-planner writes it (20 steps on the learnable dataset)."""
    from lfhcp_data.planner.artefact import planner_folder

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("planner") / "model"
    planner_folder(
        [learnable], str(out), small_config(steps=20, validate_every=10, checkpoint_every=10, test_batches=1)
    )
    torch.set_num_threads(before)
    return out


def planner_copy(trained: Path, tmp_path: Path) -> Path:
    """A fresh copy of the trained planner folder."""
    return Path(shutil.copytree(trained, tmp_path / "planner"))


def dataset_copy(learnable: str, tmp_path: Path) -> Path:  # noqa: F811
    """A fresh copy of the published learnable dataset (4 shards of 4 chunks of 8 sequences)."""
    return Path(shutil.copytree(learnable, tmp_path / "published" / "1.0.0"))


def other_weights(folder: Path) -> None:
    """Replace ``model.pt`` by other valid weights of the same configuration (every tensor + 0.01)."""
    state = torch.load(folder / WEIGHTS_FILE, weights_only=True)
    torch.save({k: v + 0.01 if v.is_floating_point() else v for k, v in state.items()}, folder / WEIGHTS_FILE)


class Payload:
    """Pickles as a call of ``os.system``: what a hostile weights file holds."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def hostile(path: Path, marker: Path) -> None:
    """Write a torch.save file at ``path`` whose unpickling would create ``marker``."""
    path.unlink(missing_ok=True)
    torch.save({"model": Payload(marker)}, path)


def assert_one_line_without_advice(text: str) -> None:
    assert "\n" not in text.strip(), f"the refusal takes several lines:\n{text}"
    for words in ADVICE:
        assert words not in text, f"the refusal quotes torch's advice ({words!r}): {text}"


def worlds_file(tmp_path: Path) -> Path:
    from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
    from tests.evaluate.helpers import world

    path = tmp_path / "worlds.json"
    path.write_text(worlds_json(WorldsFile(worlds=[world("w", timeout=2.0)])))
    return path


def evaluate(folder: Path, tmp_path: Path):
    return invoke(
        "evaluate",
        str(folder),
        "--worlds",
        str(worlds_file(tmp_path)),
        "--trials",
        "1",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "evaluation"),
    )


def limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_DATA, (CLI_MEMORY_CAP, CLI_MEMORY_CAP))


# --- 3: the weights and the configuration are the ones the manifest lists ------------------------


def test_load_planner_refuses_other_valid_weights_in_place_of_the_trained_ones(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    other_weights(folder)
    with pytest.raises(InputError) as caught:
        load_planner(folder)
    assert_error_names(caught.value, WEIGHTS_FILE)
    assert "manifest" in str(caught.value)


def test_load_planner_refuses_an_edited_configuration(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    document = json.loads((folder / CONFIG_FILE).read_text())
    document["planner"]["dropout"] = 0.2  # valid, and the same weights load: only the manifest tells
    (folder / CONFIG_FILE).write_text(json.dumps(document, indent=2) + "\n")
    with pytest.raises(InputError) as caught:
        load_planner(folder)
    assert_error_names(caught.value, CONFIG_FILE)


def test_load_planner_refuses_a_folder_without_its_manifest(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    other_weights(folder)
    (folder / "manifest.parquet").unlink()  # deleting the manifest must not switch the check off
    with pytest.raises(InputError) as caught:
        load_planner(folder)
    assert_error_names(caught.value, "manifest.parquet")


def test_evaluate_refuses_swapped_weights_in_one_error_line(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    other_weights(folder)
    assert_refused(evaluate(folder, tmp_path), WEIGHTS_FILE)


# --- 4: plain files only, bounded reads -----------------------------------------------------------


@pytest.mark.parametrize("rel", [WEIGHTS_FILE, CONFIG_FILE, "manifest.parquet"])
def test_load_planner_refuses_a_file_linked_to_dev_zero(trained, tmp_path, rel):
    folder = planner_copy(trained, tmp_path)
    (folder / rel).unlink()
    (folder / rel).symlink_to("/dev/zero")
    result = probe(f"load_planner({str(folder)!r})", LOAD, timeout=HANG_TIMEOUT_S, trace_memory_errors=True)
    assert_probe_refused(result, rel)


def test_load_planner_refuses_a_fifo(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    (folder / WEIGHTS_FILE).unlink()
    os.mkfifo(folder / WEIGHTS_FILE)
    result = probe(f"load_planner({str(folder)!r})", LOAD, timeout=HANG_TIMEOUT_S)
    assert_probe_refused(result, WEIGHTS_FILE)


def test_load_planner_refuses_weights_linked_from_outside_even_with_a_rebuilt_manifest(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    outside = tmp_path / "elsewhere" / WEIGHTS_FILE
    outside.parent.mkdir()
    shutil.move(folder / WEIGHTS_FILE, outside)
    other_weights(outside.parent)
    (folder / WEIGHTS_FILE).symlink_to(outside)
    reseal(folder)  # the manifest now lists the linked weights' bytes, as a careless tool writes it
    with pytest.raises(InputError) as caught:
        load_planner(folder)
    assert_error_names(caught.value, WEIGHTS_FILE)


def test_training_refuses_a_checkpoint_linked_to_dev_zero(learnable, tmp_path):  # noqa: F811
    out = tmp_path / "model"
    out.mkdir()
    (out / CHECKPOINT_FILE).symlink_to("/dev/zero")
    config = "small_config(steps=4, log_every=2, validate_every=2, checkpoint_every=2, test_batches=1)"
    result = probe(
        f"train_planner([{learnable!r}], Path({str(out)!r}), {config})",
        TRAIN,
        timeout=120,
        memory_cap=CLI_MEMORY_CAP,
        trace_memory_errors=True,
    )
    assert_probe_refused(result, CHECKPOINT_FILE)


# --- 7: sizes no machine fits, unbounded cnn_channels ---------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "keys"),
    [
        (["embed_dim=4096"], ["embed_dim"]),
        (["batch_size=65536"], ["batch_size"]),
        (
            ["embed_dim=4096", "heads=64", "layers=64", "feedforward=16384", "batch_size=65536"],
            ["embed_dim", "layers", "feedforward"],
        ),
        (["cnn_channels=[-1]"], ["cnn_channels"]),
        (["cnn_channels=[0, 16]"], ["cnn_channels"]),
        (["cnn_channels=[1000000000]"], ["cnn_channels"]),
    ],
    ids=["embed_dim", "batch_size", "every-size", "channels-negative", "channels-zero", "channels-huge"],
)
def test_train_planner_refuses_sizes_no_machine_fits_in_one_error_line(learnable, tmp_path, overrides, keys):  # noqa: F811
    outcome = run_cli(
        "train-planner",
        learnable,
        "--out",
        str(tmp_path / "planner"),
        *SMALL,
        *(f"--set=planner.{o}" for o in overrides),
        timeout=120,
        preexec_fn=limit_memory,
    )
    match = assert_refused(outcome, "--set planner.", "planner")
    for key in keys:
        assert key in match["where"] + match["problem"], f"the error does not name {key}: {match[0]}"
    assert not (tmp_path / "planner").exists()


def test_load_planner_refuses_an_edited_configuration_no_machine_fits_before_building_it(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    document = json.loads((folder / CONFIG_FILE).read_text())
    document["planner"].update(embed_dim=4096, heads=64, layers=64, feedforward=16384)
    (folder / CONFIG_FILE).write_text(json.dumps(document, indent=2) + "\n")
    reseal(folder)  # the manifest agrees with the edit: only the sizes are left to refuse
    result = probe(f"load_planner({str(folder)!r})", LOAD, timeout=120, trace_memory_errors=True)
    assert_probe_refused(result, CONFIG_FILE, "planner")
    assert "layers" in result["message"], result["message"]


# --- 9: the shards checked before the first step, worker errors in one line -----------------------


def remove_train_shard(folder: Path) -> Path:
    """Delete the scans shard holding training items only (shard 1: sequences 32..63); its path."""
    path = shard_file(folder, "scans", 1)
    path.unlink()
    return path


def flip_train_byte(folder: Path) -> None:
    """Flip one byte inside a chunk of the cmd shard holding training items only (its checksum fails)."""
    path = shard_file(folder, "cmd", 1)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


def record_steps(steps: list[int]) -> Callable[[StepReport], None]:
    return lambda report: steps.append(report.step)


def test_training_with_a_loader_worker_refuses_a_missing_shard_before_the_first_step(learnable, tmp_path):  # noqa: F811
    folder = dataset_copy(learnable, tmp_path)
    remove_train_shard(folder)
    steps: list[int] = []
    with pytest.raises(Exception) as caught:
        train_planner(
            [str(folder)],
            tmp_path / "model",
            small_config(steps=20, test_batches=1, loader_workers=1),
            on_step=record_steps(steps),
        )
    assert_error_names(caught.value, "scans/c/1")
    assert steps == [], f"the missing shard was found only after step {steps[-1]}"


def test_train_planner_with_a_loader_worker_refuses_a_missing_shard_in_one_error_line(learnable, tmp_path):  # noqa: F811
    folder = dataset_copy(learnable, tmp_path)
    remove_train_shard(folder)
    outcome = invoke(
        "train-planner",
        str(folder),
        "--out",
        str(tmp_path / "model"),
        *SMALL,
        "--set=planner.loader_workers=1",
    )
    assert_refused(outcome, "scans/c/1", "chunk")


def test_a_loader_worker_hands_on_a_corrupt_chunk_as_the_readers_error(learnable, tmp_path):  # noqa: F811
    from lfhcp_data.loader import LfHCPDataset

    folder = dataset_copy(learnable, tmp_path)
    flip_train_byte(folder)
    with pytest.raises(Exception) as caught:
        for _ in LfHCPDataset(str(folder), "all").dataloader(batch_size=64, num_workers=1, shuffle=False):
            pass
    assert_error_names(caught.value, "cmd", "chunk")
    assert_one_line_without_advice(str(caught.value))


@pytest.mark.integration
def test_train_planner_with_a_loader_worker_reports_a_corrupt_chunk_in_one_error_line(learnable, tmp_path):  # noqa: F811
    folder = dataset_copy(learnable, tmp_path)
    flip_train_byte(folder)
    outcome = invoke(
        "train-planner",
        str(folder),
        "--out",
        str(tmp_path / "model"),
        *SMALL,
        "--set=planner.loader_workers=1",
    )
    assert_refused(outcome, "cmd", "chunk")


# --- 10: hostile pickles refused in one line, no advice to unpickle them ---------------------------


def test_evaluate_refuses_a_hostile_model_in_one_line_without_torchs_advice(trained, tmp_path):
    folder = planner_copy(trained, tmp_path)
    marker = tmp_path / "payload-ran"
    hostile(folder / WEIGHTS_FILE, marker)
    reseal(folder)  # the manifest lists the hostile file: only torch's weights-only reader is left
    outcome = evaluate(folder, tmp_path)
    match = assert_refused(outcome, WEIGHTS_FILE)
    assert "plain state dict" in match["problem"], match[0]
    assert_one_line_without_advice(outcome.output[outcome.output.index("error:") :])
    assert not marker.exists(), "the payload ran"


def test_training_refuses_a_hostile_checkpoint_in_one_line_without_torchs_advice(learnable, tmp_path):  # noqa: F811
    out = tmp_path / "model"
    out.mkdir()
    marker = tmp_path / "payload-ran"
    hostile(out / CHECKPOINT_FILE, marker)
    with pytest.raises(InputError) as caught:
        train_planner(
            [learnable], out, small_config(steps=4, checkpoint_every=2, log_every=2, validate_every=2)
        )
    assert_error_names(caught.value, CHECKPOINT_FILE)
    assert "plain state dict" in caught.value.problem
    assert_one_line_without_advice(str(caught.value))
    assert not marker.exists(), "the payload ran"


@pytest.mark.parametrize("reader", ["load_model", "load_checkpoint"])
def test_hallucination_model_files_refuse_a_hostile_pickle_in_one_line(tmp_path, reader):
    from lfhcp_data.models import checkpoint

    path, marker = tmp_path / "model.pt", tmp_path / "payload-ran"
    hostile(path, marker)
    with pytest.raises(InputError) as caught:
        getattr(checkpoint, reader)(path)
    assert_error_names(caught.value, "model.pt")
    assert "plain state dict" in caught.value.problem
    assert_one_line_without_advice(str(caught.value))
    assert not marker.exists(), "the payload ran"
