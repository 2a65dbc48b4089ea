"""Experiment specs: a good one resolves every variant's pipeline; a bad one is refused before
anything runs, naming the file, the field and the fix."""

from __future__ import annotations

from pathlib import Path

import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.experiment.spec import load_spec, recording_path, resolve_variants

REPO = Path(__file__).resolve().parents[2]


def spec_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


def test_a_spec_resolves_each_variant_as_the_base_the_shared_the_extra_then_its_own_overrides(tmp_path):
    path = spec_file(
        tmp_path,
        """recording = "data/odometry.p"
[dataset]
pipeline = "paper"
set = ["sample.samples_per_window=10", "sample.seed=3"]
[[variants]]
name = "base"
[[variants]]
name = "s2-five"
set = ["sample.samples_per_window=5"]
""",
    )
    spec = load_spec(path)
    base, five = resolve_variants(spec, str(path), ("sample.seed=4",))
    assert base.pipeline.config.sample.samples_per_window == 10 and base.pipeline.config.sample.seed == 4
    assert five.pipeline.config.sample.samples_per_window == 5 and five.pipeline.config.sample.seed == 4
    assert spec.planner.pipeline == "planner-cpu" and spec.planner.seeds == (0, 1, 2)
    assert spec.evaluation.worlds == "dynabarn-like" and spec.evaluation.trials == 2
    assert recording_path(spec, path, None) == str(tmp_path / "data" / "odometry.p")
    assert recording_path(spec, path, "other.p") == "other.p"


@pytest.mark.parametrize(
    "text, field, problem",
    [
        ('[[variants]]\nname = "a"\n[[variants]]\nname = "a"\n', "variants", "appear twice"),
        ('[[variants]]\nname = "A b"\n', "variants.0.name", "not lower-case"),
        ('[[variants]]\nname = "baselines"\n', "variants.0.name", "baselines' evaluation folder"),
        ("[dataset]\npipeline = 'paper'\n", "variants", "required"),
        ('colour = "red"\n[[variants]]\nname = "a"\n', "colour", "Extra inputs"),
        ('[planner]\nseeds = [1, 1]\n[[variants]]\nname = "a"\n', "planner.seeds", "distinct"),
        ('[evaluation]\ntrials = 0\n[[variants]]\nname = "a"\n', "evaluation.trials", "greater than"),
        ("[[variants]\n", "toml", "not valid TOML"),
    ],
)
def test_a_bad_spec_names_the_field(tmp_path, text, field, problem):
    path = spec_file(tmp_path, text)
    with pytest.raises(InputError) as caught:
        load_spec(path)
    assert caught.value.file == str(path) and caught.value.field == field and problem in caught.value.problem


def test_a_bad_override_names_the_variant_and_the_key(tmp_path):
    path = spec_file(tmp_path, '[[variants]]\nname = "typo"\nset = ["sample.samples_per_windw=5"]\n')
    with pytest.raises(InputError) as caught:
        resolve_variants(load_spec(path), str(path))
    assert caught.value.field.startswith("variants.typo.set")
    assert "sample.samples_per_windw" in caught.value.problem and "samples_per_window" in caught.value.fix


def test_a_spec_without_a_recording_asks_for_one(tmp_path):
    path = spec_file(tmp_path, '[[variants]]\nname = "a"\n')
    with pytest.raises(InputError, match="--recording"):
        recording_path(load_spec(path), path, None)


@pytest.mark.parametrize("shipped", sorted((REPO / "experiments").glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_spec_resolves(shipped):
    spec = load_spec(shipped)
    assert resolve_variants(spec, str(shipped)) and spec.recording is None  # the user gives the recording
