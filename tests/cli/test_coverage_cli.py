"""``lfhcp-data coverage``: Table II of a dataset folder, a published version, two side by side, and a run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lfhcp_data.cli import app
from lfhcp_data.cli.coverage import configured_method
from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.layout import COVERAGE_DOCUMENT
from lfhcp_data.stages.coverage.stream import dataset_coverage
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec, write_synthetic
from tests.dataset.conftest import build_run

runner = CliRunner()
SPEC = SyntheticSpec(windows=6, samples_per_window=5)


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def two_datasets(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Two render folders of the synthetic generator, 30 and 40 sequences, other seeds."""
    a, b = tmp_path_factory.mktemp("a"), tmp_path_factory.mktemp("b")
    write_synthetic(a, SPEC, rows_per_chunk=5, rows_per_shard=10)
    write_synthetic(
        b, SyntheticSpec(windows=8, samples_per_window=5, seed=7), rows_per_chunk=5, rows_per_shard=10
    )
    return a, b


def test_against_prints_both_datasets_side_by_side(two_datasets):
    a, b = two_datasets
    result = invoke("coverage", str(a), "--against", str(b), "--workers", "1")
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert f"A: {a}" in out and f"B: {b}" in out and "B - A" in out
    left, right = (dataset_coverage(str(p), CoverageConfig()) for p in (a, b))
    table_ii = [line for line in out.splitlines() if line.count("│") >= 4]
    rows = {line.split("│")[1].strip(): [c.strip() for c in line.split("│")[2:5]] for line in table_ii}
    for i, subset in enumerate(left.subsets):
        name = ", ".join(subset.components)
        assert rows[name] == [
            f"{subset.dcs:.2f}",
            f"{right.subsets[i].dcs:.2f}",
            f"{right.subsets[i].dcs - subset.dcs:+.2f}",
        ], name
    assert "two nearest obstacles" in out and "random obstacles alone" in out


def test_json_gives_the_coverage_documents(two_datasets):
    a, _ = two_datasets
    result = invoke("coverage", str(a), "--json", "--workers", "1", "--set", "coverage.pairs=false")
    assert result.exit_code == 0, result.output
    (entry,) = json.loads(result.stdout)
    assert entry["dataset"] == str(a) and entry["coverage"]["pairs"] is None
    assert entry["coverage"]["subsets"][0]["components"] == ["r", "theta", "s", "psi"]
    assert [p["samples"] for p in entry["coverage"]["curve"]] == [1, 2, 5]  # S2 = 5


def test_a_published_version_says_why_the_paper_columns_are_not_beside_it(tmp_path: Path):
    """A published dataset has no world yaw, so no authors'-frame diagnostic: the paper's Table II
    columns stay out of the table and the output says what the headline is instead."""
    url = publish_run(build_run(tmp_path / "run"), str(tmp_path / "dest"), "1.0.0", command="test").url
    result = invoke("coverage", url, "--workers", "1")
    assert result.exit_code == 0, result.output
    out = " ".join(result.stdout.split())
    assert "authors' grid, robot frame" in out and "paper LfH-CP" not in out
    assert "robot frame, Table I grid" in out and "the paper's 62.21 % is in the authors' frame" in out
    assert "authors' frame diagnostic not computed" in out
    assert f"A: {url} (lfh-cp;" in out  # dataset.json's config.hallucinate names no method: lfh-cp


def test_run_form_runs_the_stage_then_prints_its_result(
    two_datasets, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    a, _ = two_datasets
    called = []

    def fake_run_stages(store, config, options, names, record=None):  # the runner itself is tested elsewhere
        called.append(names)
        out = store.stage_dir("coverage")
        out.mkdir(parents=True)
        (out / COVERAGE_DOCUMENT).write_text(dataset_coverage(str(a), config.coverage).model_dump_json())

    monkeypatch.setattr("lfhcp_data.cli.coverage.run_stages", fake_run_stages)
    result = invoke("coverage", "--run", str(tmp_path / "run"))
    assert result.exit_code == 0, result.output
    assert (
        called == [["coverage"]]
        and "Dataset Coverage Score" in result.stdout
        and str(tmp_path / "run" / "render") in result.stdout
    )


def test_not_a_dataset_is_one_red_line(tmp_path: Path):
    result = invoke("coverage", str(tmp_path))
    assert result.exit_code == 1
    assert "not a published lfhcp dataset" in result.output and "Traceback" not in result.output


def test_against_labels_each_method_and_draws_both_curves_against_sequences(two_datasets, tmp_path: Path):
    """A render folder's method is its run's (pipeline.json); the curves carry the sequences each point
    scores, and --report draws both on one figure."""
    a, b = two_datasets
    run = tmp_path / "run"
    shutil.copytree(b, run / "render")
    record = {"pipeline": "dyna-lflh", "overrides": [], "config": {"hallucinate": {"method": "dyna-lflh"}}}
    (run / "pipeline.json").write_text(json.dumps(record))
    page = tmp_path / "compare.html"
    result = invoke(
        "coverage", str(a), "--against", str(run / "render"), "--workers", "1", "--report", str(page)
    )
    assert result.exit_code == 0, result.output
    out = " ".join(result.stdout.split())
    assert f"A: {a} (lfh-cp; 30 sequences, S2 = 5" in out
    assert f"B: {run / 'render'} (dyna-lflh; 40 sequences, S2 = 5" in out
    assert "A (lfh-cp)" in out and "B (dyna-lflh)" in out
    left = dataset_coverage(str(a), CoverageConfig())
    # sample ids below S = 1, 2, 5 of 6 windows x 5 samples: 6, 12 and 30 sequences
    assert left.curve_sequences == [6, 12, 30]
    assert left.sequence_curve() == [(n, p.dcs) for n, p in zip([6, 12, 30], left.curve)]
    assert f"{left.curve[0].dcs:.2f} (6)" in out and f"{left.curve[-1].dcs:.2f} (30)" in out
    html = page.read_text()
    assert html.count("<img ") == 1 and "DCS against sequences" in html
    assert "A (lfh-cp) against B (dyna-lflh)" in html and f"{left.dcs():.2f}" in html


def test_a_configuration_without_a_method_is_lfh_cp():
    assert configured_method({"hallucinate": {"seed": 0}}) == "lfh-cp" and configured_method({}) == "lfh-cp"
    assert configured_method({"hallucinate": {"method": "dyna-lflh"}}) == "dyna-lflh"
