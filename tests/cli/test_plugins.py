"""Extension points: a third-party distribution, built as a wheel here and installed beside the package,
registers a planner, an exporter and an odometry format through entry points, and the CLI uses all
three; the registry itself finds names and import paths and refuses what is not there."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from lfhcp_data.registry import Registry, load_object
from tests.evaluate.helpers import world
from tests.export.conftest import SPLIT_SPEC, publish
from tests.factories import recording, write_pickle

PLUGIN = '''
"""A planner, an export format and an odometry format from outside lfhcp-data."""
import json
from pathlib import Path

import numpy as np
from pydantic import BaseModel

from lfhcp_data.evaluate.planners.base import goal_direction
from lfhcp_data.export import ExportFormat, ExportSummary
from lfhcp_data.sources import SourceFormat
from lfhcp_data.sources.pickle import read_pickle


class Creeper:
    """Turns to the goal and creeps at ``speed``."""

    def __init__(self, speed):
        self.speed, self.n = speed, 0

    def reset(self, n_episodes):
        self.n = n_episodes

    def act(self, observation):
        direction = goal_direction(observation.pose, observation.goal)
        bearing = np.arctan2(direction[:, 1], direction[:, 0])
        return np.column_stack([np.full(len(bearing), self.speed), 2.0 * bearing])

    def interventions(self):
        return np.zeros(self.n, dtype=np.int64)


def make_planner(speed=1.0):
    return Creeper(float(speed))


class CountOptions(BaseModel):
    label: str = "count"


def write_count(dataset, dest, options, console):
    dest.mkdir(parents=True, exist_ok=True)
    n = dataset.info.counts.sequences
    (dest / "count.json").write_text(json.dumps({options.label: n}))
    return ExportSummary(dest=str(dest), format="count", status="exported", episodes=n, frames=47 * n, splits={}, files=1, written=1, reused=0)


COUNT = ExportFormat(CountOptions, write_count, "the number of sequences, as JSON")
ODOM = SourceFormat(read_pickle, lambda path: path.suffix == ".odom", "an LfH pickle under another name")
'''

PYPROJECT = """
[build-system]
requires = ["setuptools>=70"]
build-backend = "setuptools.build_meta"

[project]
name = "lfhcp-plugin-demo"
version = "0.1.0"

[project.entry-points."lfhcp_data.planners"]
creeper = "lfhcp_plugin_demo:make_planner"

[project.entry-points."lfhcp_data.exporters"]
count = "lfhcp_plugin_demo:COUNT"

[project.entry-points."lfhcp_data.sources"]
odom = "lfhcp_plugin_demo:ODOM"

[tool.setuptools]
py-modules = ["lfhcp_plugin_demo"]
"""


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo distribution built as a wheel and installed into a folder of its own (not the venv)."""
    root = tmp_path_factory.mktemp("plugin")
    source = root / "src"
    source.mkdir()
    (source / "pyproject.toml").write_text(textwrap.dedent(PYPROJECT))
    (source / "lfhcp_plugin_demo.py").write_text(textwrap.dedent(PLUGIN))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input", "-q"]
    subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(root / "dist"), str(source)],
        check=True,
    )
    wheel = next((root / "dist").glob("lfhcp_plugin_demo-0.1.0-*.whl"))
    subprocess.run([*pip, "install", "--no-deps", "--target", str(root / "site"), str(wheel)], check=True)
    return root / "site"


@pytest.fixture(scope="module")
def split_dataset(tmp_path_factory: pytest.TempPathFactory) -> str:
    return publish(tmp_path_factory.mktemp("dataset"), SPLIT_SPEC)


def cli(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]),
        "COLUMNS": "200",
    }
    return subprocess.run(
        [sys.executable, "-m", "lfhcp_data.cli", *args], capture_output=True, text=True, env=env, cwd=cwd
    )


@pytest.mark.integration
def test_a_planner_from_another_distribution_is_evaluated_by_name_with_its_options(plugin_site, tmp_path):
    worlds = tmp_path / "worlds.json"
    worlds.write_text(worlds_json(WorldsFile(source="test", worlds=[world("empty")])))
    out = tmp_path / "eval"
    done = cli(
        plugin_site,
        "evaluate",
        "creeper",
        "straight",
        "--planner-option",
        "creeper:speed=0.5",
        "--worlds",
        str(worlds),
        "--trials",
        "1",
        "--workers",
        "1",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    episodes = pq.read_table(out / "episodes.parquet").to_pylist()
    by_planner = {row["planner"]: row for row in episodes}
    assert by_planner["creeper"]["kind"] == "creeper" and by_planner["creeper"]["outcome"] == "success"
    assert (
        by_planner["creeper"]["time_s"] > 1.8 * by_planner["straight"]["time_s"]
    )  # 0.5 m/s against straight's 1 m/s
    refused = cli(
        plugin_site,
        "evaluate",
        "creeper",
        "--planner-option",
        "creeper:warp=9",
        "--worlds",
        str(worlds),
        "--out",
        str(tmp_path / "e2"),
        cwd=tmp_path,
    )
    assert (
        refused.returncode == 1
        and "creeper" in refused.stderr
        and "warp" in refused.stderr
        and "Traceback" not in refused.stderr
    )


@pytest.mark.integration
def test_an_exporter_from_another_distribution_is_a_format_with_options(plugin_site, split_dataset, tmp_path):
    done = cli(
        plugin_site,
        "export",
        split_dataset,
        "--format",
        "count",
        "--option",
        "label=sequences",
        "--to",
        str(tmp_path / "out"),
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "out" / "count.json").read_text()) == {"sequences": 160}
    wrong = cli(
        plugin_site,
        "export",
        split_dataset,
        "--format",
        "count",
        "--option",
        "colour=red",
        "--to",
        str(tmp_path / "o2"),
        cwd=tmp_path,
    )
    assert wrong.returncode == 1 and "--option colour" in wrong.stderr and "label" in wrong.stderr


@pytest.mark.integration
def test_an_odometry_format_from_another_distribution_reads_its_files(plugin_site, tmp_path):

    source = write_pickle(tmp_path / "drive.odom", recording(400))
    done = cli(plugin_site, "ingest", str(source), "--run", str(tmp_path / "run"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    manifest = json.loads((tmp_path / "run" / "ingest" / "manifest.json").read_text())
    assert manifest["extra"]["sources"][0]["format"] == "odom" and "format0" in manifest["inputs"]
    forced = cli(
        plugin_site,
        "ingest",
        str(source),
        "--source-format",
        "csv",
        "--run",
        str(tmp_path / "r2"),
        cwd=tmp_path,
    )
    assert forced.returncode == 1 and "Traceback" not in forced.stderr


def test_the_registry_finds_names_and_import_paths_and_refuses_what_is_not_there():
    planners: Registry[object] = Registry("planner", "lfhcp_data.no-such-group")
    planners.register("ones", "numpy:ones")
    assert planners.load("ones") is np.ones and planners.load("numpy:zeros") is np.zeros
    assert planners.names() == ["ones"]
    with pytest.raises(InputError, match="no planner of that name.*ones.*lfhcp_data.no-such-group"):
        planners.load("twos")
    with pytest.raises(InputError, match="no_such_module_here cannot be imported"):
        load_object("no_such_module_here:thing")
    with pytest.raises(InputError, match="numpy has no attribute nope"):
        load_object("numpy:nope")
    with pytest.raises(ValueError, match="not an import path"):
        planners.register("bad", "numpy.ones")


def test_the_built_in_planners_exporters_and_formats_are_registered_the_same_way():
    from lfhcp_data.evaluate.planners import PLANNERS
    from lfhcp_data.export import EXPORTERS, ExportFormat
    from lfhcp_data.sources import SOURCES, SourceFormat

    assert {"straight", "dwa"} <= set(PLANNERS.names())
    assert all(isinstance(EXPORTERS.load(name), ExportFormat) for name in ("lerobot", "hf"))
    assert all(
        isinstance(SOURCES.load(name), SourceFormat) for name in ("pickle", "parquet", "csv", "rosbag")
    )
