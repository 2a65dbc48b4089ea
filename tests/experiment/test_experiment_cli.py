"""``lfhcp-data experiment`` end to end on the TINY setting: two variants that differ from sample on
share ingest .. filter by fingerprint (hard links), each trains a planner per seed, both and a
baseline are evaluated on one small world, and the results are one table; the same spec again is a
no-op, and changing one variant rebuilds that variant only."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from lfhcp_data.store.manifest import StageManifest
from tests.evaluate.helpers import world
from tests.planner.test_train_planner_cli import SMALL as SMALL_PLANNER
from tests.runs import TINY, invoke

pytestmark = pytest.mark.integration

SHARED = ["ingest", "window", "hallucinate", "filter"]


def _toml_list(items: list[str]) -> str:
    return "[" + ", ".join(json.dumps(i) for i in items) + "]"


def write_spec(folder: Path, other_seed: int) -> Path:
    dataset = [s.removeprefix("--set=") for s in TINY if s != "--set"]
    planner = [s.removeprefix("--set=") for s in SMALL_PLANNER] + ["planner.split_block_steps=100"]
    (folder / "worlds.json").write_text(worlds_json(WorldsFile(worlds=[world("w", timeout=2.0)])))
    spec = folder / "spec.toml"
    spec.write_text(
        f"""description = "TINY: does the sample seed matter?"
recording = "synthetic"
[dataset]
pipeline = "quick"
set = {_toml_list(dataset)}
[planner]
pipeline = "quick"
set = {_toml_list(planner)}
seeds = [0, 1]
[evaluation]
worlds = "worlds.json"
trials = 1
safety = false
baselines = ["straight"]
[[variants]]
name = "base"
[[variants]]
name = "other"
set = ["sample.seed={other_seed}"]
description = "another draw of the obstacles"
"""
    )
    return spec


def manifest(folder: Path) -> StageManifest:
    return StageManifest.model_validate_json((folder / "manifest.json").read_text())


def test_an_experiment_shares_stages_trains_evaluates_and_tabulates_then_resumes_as_a_no_op(tmp_path: Path):
    spec, out = write_spec(tmp_path, other_seed=1), tmp_path / "out"
    first = invoke("experiment", str(spec), "--out", str(out), "--workers", "1")
    assert first.exit_code == 0, first.output
    assert "experiment: done" in first.output and "| base |" in first.output

    runs = out / "runs"
    for stage in SHARED:  # the same fingerprint, the same files (hard links)
        assert manifest(runs / "base" / stage).fingerprint == manifest(runs / "other" / stage).fingerprint
    model = next(p for p in (runs / "base" / "hallucinate").iterdir() if p.suffix in (".pt", ".safetensors"))
    assert os.stat(model).st_ino == os.stat(runs / "other" / "hallucinate" / model.name).st_ino
    assert manifest(runs / "base" / "sample").fingerprint != manifest(runs / "other" / "sample").fingerprint

    table = json.loads((out / "results" / "table.json").read_text())
    assert [v["name"] for v in table["variants"]] == ["base", "other"]
    other = table["variants"][1]
    assert other["shared_stages"] == SHARED and other["seeds"] == [0, 1]
    assert other["overrides"] == ["sample.seed=1"] and other["measures"]["sequences"] > 0
    assert other["own_s"] < other["dataset_s"]
    everything = other["tiers"][-1]
    assert everything["group"] == "all" and everything["episodes"] == 2
    assert everything["mean"] == pytest.approx(sum(everything["seed_success"]) / 2)
    assert [b["planner"] for b in table["baselines"]] == ["straight"]
    assert (out / "results" / "success_vs_coverage.png").read_bytes()[:4] == b"\x89PNG"

    planners = {p.name: manifest(p).created_at for p in (out / "planners").iterdir()}
    assert sorted(planners) == ["base-t0", "base-t1", "other-t0", "other-t1"]
    results = manifest(out / "results").created_at

    again = invoke("experiment", str(spec), "--out", str(out), "--workers", "1")
    assert again.exit_code == 0, again.output
    assert "experiment: complete, skipped" in again.output
    assert {p.name: manifest(p).created_at for p in (out / "planners").iterdir()} == planners
    assert manifest(out / "results").created_at == results

    # one variant changed: its sample onwards, planners and evaluation run again; the other's do not
    base_eval = manifest(out / "evaluations" / "base").created_at
    write_spec(tmp_path, other_seed=2)
    changed = invoke("experiment", str(spec), "--out", str(out), "--workers", "1")
    assert changed.exit_code == 0, changed.output
    after = {p.name: manifest(p).created_at for p in (out / "planners").iterdir()}
    assert after["base-t0"] == planners["base-t0"] and after["base-t1"] == planners["base-t1"]
    assert after["other-t0"] != planners["other-t0"] and after["other-t1"] != planners["other-t1"]
    assert manifest(out / "evaluations" / "base").created_at == base_eval
    assert manifest(out / "results").created_at != results
    rebuilt = json.loads((out / "results" / "table.json").read_text())["variants"]
    assert (
        rebuilt[0]["shared_stages"] == [] and rebuilt[1]["shared_stages"] == SHARED
    )  # read from the records
