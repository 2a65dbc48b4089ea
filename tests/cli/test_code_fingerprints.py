"""A stage's fingerprint follows its code: the modules it imports, found from the sources, and the
package versions that reach its bytes; ``status`` says why a stage is stale."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import lfhcp_data
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.store.code_identity import code_identity, normalised_tree, reachable
from tests.runs import STAGES, invoke

PACKAGE = Path(lfhcp_data.__file__).parent


def modules_of(stage: str) -> set[str]:
    return set(reachable(f"lfhcp_data.stages.{stage}")[0])


def test_a_stage_reaches_what_it_imports_and_nothing_it_does_not():
    render, sample = modules_of("render"), modules_of("sample")
    assert "lfhcp_data.kernels.raycast" in render and "lfhcp_data.kernels.raycast" not in sample
    assert {
        "lfhcp_data.kernels.trajectories.critical",
        "lfhcp_data.config.sample",
        "lfhcp_data",
    } <= sample  # packages' __init__ too
    every = set().union(*(modules_of(s) for s in STAGES))
    # the loader is reached only through lfhcp_data.__getattr__ (a lazy attribute), the CLI by no stage
    assert not any(m.startswith(("lfhcp_data.loader", "lfhcp_data.cli")) for m in every)
    # stages.base imports the store only for type checking: sample does not depend on the manifest's code
    assert "lfhcp_data.store.manifest" not in sample and "lfhcp_data.store.code_identity" not in sample
    assert "lfhcp_data.kernels.decoder.newton" in modules_of(
        "filter"
    ) and "lfhcp_data.models.training" in modules_of("hallucinate")


def test_the_identity_covers_the_byte_relevant_packages_of_the_stage():
    assert set(code_identity("lfhcp_data.stages.hallucinate").packages) >= {
        "numpy",
        "torch",
        "zarr",
        "numcodecs",
        "pyarrow",
    }
    assert (
        "torch" not in code_identity("lfhcp_data.stages.render").packages
    )  # render's workers never import torch
    assert "matplotlib" in code_identity("lfhcp_data.stages.report").packages
    salted = code_identity("lfhcp_data.stages.render", salt="x")
    assert (
        salted.sha256 != code_identity("lfhcp_data.stages.render").sha256
        and salted.modules == code_identity("lfhcp_data.stages.render").modules
    )


SOURCE = '''"""A module."""
import math

RADIUS = 0.5  # m


class Disc:
    """A disc."""

    area_doc = 1
    """The area, m^2."""

    def area(self, r: float = RADIUS) -> float:
        """pi r^2."""
        return math.pi * r ** 2
'''


def test_the_tree_ignores_docstrings_comments_and_layout_and_sees_every_change_of_code():
    cosmetic = (
        SOURCE.replace('"""A module."""', '"""Another text."""')
        .replace("# m", "# metres, a comment")
        .replace('"""The area, m^2."""', "")
        .replace("return math.pi * r ** 2", "return (\n            math.pi * r**2\n        )")
        .replace('"""pi r^2."""', '"""pi r squared, documented again."""')
    )
    assert cosmetic != SOURCE and normalised_tree(cosmetic) == normalised_tree(SOURCE)
    for change in (
        ("RADIUS = 0.5", "RADIUS = 0.6"),
        ("r ** 2", "r ** 3"),
        ("area_doc = 1", "area_doc = 2"),
        ("float = RADIUS", "float = 1.0"),
    ):
        assert normalised_tree(SOURCE.replace(*change)) != normalised_tree(SOURCE), change
    # a string that is a value, not a statement, is code
    assert normalised_tree("x = 'a'\n") != normalised_tree("x = 'b'\n")


def status_with(package: Path | None, run: Path) -> dict[str, dict]:
    """``status --json`` of ``run`` in a fresh interpreter that imports lfhcp_data from ``package``'s parent
    (run from the run's folder: ``python -m`` puts the working directory first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(package.parent) if package else os.environ.get("PYTHONPATH", "")}
    out = subprocess.run(
        [sys.executable, "-m", "lfhcp_data.cli", "status", "--run", str(run), "--json"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
        cwd=run.parent,
    )
    return {s["name"]: s for s in json.loads(out.stdout)["stages"]}


def edited_copy(tmp_path: Path, module: str, edit) -> Path:
    """A copy of the package at tmp_path/pkg/lfhcp_data with one module's source passed through ``edit``."""
    copy = Path(
        shutil.copytree(
            PACKAGE, tmp_path / "pkg" / "lfhcp_data", ignore=shutil.ignore_patterns("__pycache__")
        )
    )
    source = copy.joinpath(*module.split(".")[1:]).with_suffix(".py")
    text = source.read_text()
    changed = edit(text)
    assert changed != text
    source.write_text(changed)
    return copy


@pytest.mark.integration
def test_a_kernel_change_makes_its_stages_stale_and_a_module_no_stage_imports_changes_nothing(
    tiny_run, tmp_path
):
    assert {s: v["state"] for s, v in status_with(None, tiny_run).items()} == dict.fromkeys(
        STAGES, "complete"
    )

    slack = edited_copy(
        tmp_path / "a",
        "lfhcp_data.kernels.raycast",
        lambda t: re.sub(r"_CULL_SLACK = 1e-6", "_CULL_SLACK = 2e-6", t),
    )
    after = status_with(slack, tiny_run)
    assert {s: v["state"] for s, v in after.items()} == {
        **dict.fromkeys(STAGES[:5], "complete"),
        **dict.fromkeys(["render", "coverage", "report"], "stale"),
    }
    assert after["render"]["reasons"]["code"] == ["lfhcp_data.kernels.raycast changed"]
    assert after["render"]["reasons"]["config"] == [] and after["render"]["reasons"]["inputs"] == []
    assert after["coverage"]["reasons"]["inputs"] == ["render"] and after["coverage"]["reasons"]["code"] == []
    assert "lfhcp_data.kernels.raycast changed" in after["report"]["reasons"]["code"]

    unrelated = edited_copy(tmp_path / "b", "lfhcp_data.loader", lambda t: t + "\nUNUSED = 1\n")
    assert {s: v["state"] for s, v in status_with(unrelated, tiny_run).items()} == dict.fromkeys(
        STAGES, "complete"
    )


def _cosmetic(text: str) -> str:
    """A docstring rewritten, a comment added and a line re-wrapped: the same code."""
    text = text.replace('"""', '"""Rewritten. ', 1)
    text = text.replace(
        "\n_CULL_SLACK = 1e-6", "\n# a comment added by a typo fix\n_CULL_SLACK = (\n    1e-6\n)"
    )
    return text


@pytest.mark.integration
def test_a_docstring_comment_or_layout_edit_leaves_every_stage_complete(tiny_run, tmp_path):
    """Upgrading to a release whose only change in a kernel is cosmetic re-runs nothing."""
    cosmetic = edited_copy(tmp_path, "lfhcp_data.kernels.raycast", _cosmetic)
    assert {s: v["state"] for s, v in status_with(cosmetic, tiny_run).items()} == dict.fromkeys(
        STAGES, "complete"
    )


def test_status_names_the_config_keys_that_changed(tiny_run):
    result = invoke("status", "--run", str(tiny_run), "--json", "--set", "window.stride=4")
    stages = {s["name"]: s for s in json.loads(result.stdout)["stages"]}
    assert stages["ingest"]["state"] == "complete" and stages["window"]["state"] == "stale"
    assert stages["window"]["reasons"]["config"] == [{"key": "stride", "old": 8, "new": 4}]
    assert (
        stages["hallucinate"]["reasons"]["inputs"] == ["window"]
        and stages["hallucinate"]["reasons"]["config"] == []
    )
    table = invoke("status", "--run", str(tiny_run), "--set", "window.stride=4")
    assert "config: stride 8 -> 4" in table.stdout and "inputs: window changed" in table.stdout


def test_manifests_and_dataset_lineage_record_the_code(tiny_run, tmp_path):
    manifest = json.loads((tiny_run / "render" / "manifest.json").read_text())
    identity = code_identity("lfhcp_data.stages.render")
    assert manifest["code"]["sha256"] == identity.sha256 and manifest["code"]["modules"] == identity.modules
    assert (
        manifest["code"]["packages"]["numpy"] and "lfhcp_data.kernels.raycast" in manifest["code"]["modules"]
    )
    info = publish_run(tiny_run, str(tmp_path / "pub"), "1.0.0", command="test").info
    assert info.lineage["render"].code_version == identity.sha256
    assert info.lineage["render"].code_packages == identity.packages
    assert {s: v["state"] for s, v in status_with(None, tiny_run).items()} == dict.fromkeys(
        STAGES, "complete"
    )
