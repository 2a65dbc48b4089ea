"""The example planner of docs/evaluation.md runs as written: by import path, with its options."""

from __future__ import annotations

import re
from pathlib import Path

import pyarrow.parquet as pq

from lfhcp_data.evaluate.artefact import evaluate_folder
from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from tests.evaluate.helpers import static, world

DOC = Path(__file__).resolve().parents[2] / "docs" / "evaluation.md"


def example_module() -> str:
    """The first Python block of the page's "Your own planner" section."""
    section = DOC.read_text().split("## Your own planner", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_documented_planner_reaches_the_goal_and_stops_short_of_a_wall_of_obstacles(
    tmp_path, monkeypatch
):
    (tmp_path / "my_planner.py").write_text(example_module())
    monkeypatch.syspath_prepend(str(tmp_path))
    worlds = tmp_path / "worlds.json"
    blocked = world("blocked", obstacles=[static(1.5, y) for y in (-0.9, 0.0, 0.9)], timeout=8.0)
    worlds.write_text(worlds_json(WorldsFile(source="test", worlds=[world("empty"), blocked])))
    planner = "my_planner:make_planner"

    def evaluated():
        return evaluate_folder(
            [planner],
            str(tmp_path / "eval"),
            worlds=str(worlds),
            trials=1,
            planner_options={planner: {"speed": 1.5}},
        )

    done = evaluated()
    outcomes = {
        row["world_name"]: row["outcome"]
        for row in pq.read_table(tmp_path / "eval" / "episodes.parquet").to_pylist()
    }
    assert done.built and done.summary.planners[0].kind == planner
    assert outcomes == {
        "empty": "success",
        "blocked": "timeout",
    }  # it stops short of the obstacles, never touches them
    again = evaluated()
    assert not again.built and again.manifest.fingerprint == done.manifest.fingerprint
