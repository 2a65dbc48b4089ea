"""The layering of pyproject's import-linter contracts holds, and schemas/ matches the models."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lfhcp_data.cli.schemas import render_all, shipped_schemas

REPO = Path(__file__).resolve().parents[1]


def test_import_layers_hold():
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint is None:
        pytest.skip("import-linter is not installed (pip install -e '.[dev]')")
    result = subprocess.run([lint, "--no-cache"], cwd=REPO, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr


def test_schemas_folder_is_up_to_date():
    expected = render_all()
    on_disk = {p.name: p.read_text() for p in shipped_schemas().iterdir() if p.name.endswith(".json")}
    stale = sorted(n for n in expected if on_disk.get(n) != expected[n])
    extra = sorted(set(on_disk) - set(expected))
    assert not stale and not extra, (
        f"schemas/ is out of date ({stale} differ, {extra} unexpected): run `make schemas`"
    )
