"""``lfhcp-data worlds stats``: a worlds file's per-tier rows as a table and as JSON, dynabarn-like
accepted as a file, a bad file refused in one line."""

from __future__ import annotations

import json
from pathlib import Path

from lfhcp_data.evaluate.worlds import Obstacle, WorldsFile, worlds_json
from tests.evaluate.helpers import world
from tests.runs import invoke


def worlds_file(tmp_path: Path) -> Path:
    """An easy world with a line crossing the corridor and a hard one with a parabola beside it."""
    line = Obstacle(radius=0.5, loop_s=10.0, keyframes=[(0.0, 0.0, -5.0), (10.0, 0.0, 5.0)])
    parabola = Obstacle(
        radius=0.5,
        loop_s=4.0,
        interpolation="gazebo",
        keyframes=[(float(t), float(x), 5.0 + 0.1 * x**2) for t, x in enumerate(range(-2, 3))],
    )
    worlds = WorldsFile(
        source="test",
        worlds=[world("a", obstacles=[line], tier="easy"), world("b", obstacles=[parabola], tier="hard")],
    )
    path = tmp_path / "worlds.json"
    path.write_text(worlds_json(worlds))
    return path


def test_stats_as_json_and_as_a_table_beside_dynabarn_like(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a short name: a long temporary path would wrap in the table's file column
    path = worlds_file(tmp_path).relative_to(tmp_path)
    result = invoke("worlds", "stats", str(path), "--json")
    assert result.exit_code == 0, result.output
    rows = {r["tier"]: r for r in json.loads(result.stdout)[str(path)]}
    assert list(rows) == ["easy", "hard", "all"]
    assert rows["easy"]["order_p50"] == 1 and rows["hard"]["order_p50"] == 2
    assert rows["easy"]["corridor_entering"] == 1 and rows["hard"]["corridor_entering"] == 0
    assert rows["hard"]["interpolation"] == "gazebo" and rows["all"]["interpolation"] == "mixed"
    table = invoke("worlds", "stats", str(path), "dynabarn-like", "--seed", "1")
    assert table.exit_code == 0, table.output
    lines = [line for line in table.stdout.splitlines() if "dynabarn-like" in line]
    assert [line.split()[1] for line in lines] == ["easy", "hard", "medium", "all"]  # as tiers first appear
    assert sum(str(path) in line for line in table.stdout.splitlines()) == 3


def test_a_bad_worlds_file_is_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    result = invoke("worlds", "stats", str(bad))
    assert result.exit_code == 1 and "error:" in result.output and "Traceback" not in result.output
