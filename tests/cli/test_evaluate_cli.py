"""``lfhcp-data evaluate``: an artefact folder keyed by a fingerprint, a no-op when complete, clear refusals."""

from __future__ import annotations

import json
from pathlib import Path

from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from lfhcp_data.layout import COMPLETE, EVALUATION_EPISODES, EVALUATION_SUMMARY, EVALUATION_WORLDS, MANIFEST
from tests.evaluate.helpers import static, world
from tests.runs import invoke


def worlds_file(tmp_path: Path) -> Path:
    """Two small worlds: an empty one and one with a cylinder on the straight line."""
    worlds = WorldsFile(
        source="test", worlds=[world("empty"), world("blocked", obstacles=[static(1.5, 0.0)])]
    )
    path = tmp_path / "worlds.json"
    path.write_text(worlds_json(worlds))
    return path


def test_evaluate_writes_a_complete_folder_then_is_a_noop_and_a_change_runs_again(tmp_path):
    worlds, out = worlds_file(tmp_path), tmp_path / "eval"
    first = invoke(
        "evaluate", "straight", "--out", str(out), "--worlds", str(worlds), "--trials", "1", "--workers", "1"
    )
    assert first.exit_code == 0, first.output
    assert (out / COMPLETE).is_file() and {EVALUATION_EPISODES, EVALUATION_SUMMARY, EVALUATION_WORLDS} <= {
        p.name for p in out.iterdir()
    }
    summary = json.loads((out / EVALUATION_SUMMARY).read_text())
    every = next(g for g in summary["planners"][0]["groups"] if g["group"] == "all")
    assert (
        every["episodes"] == 2 and every["success"]["count"] == 1 and every["collision"]["count"] == 1
    )  # blocked world: straight collides
    manifest = (out / MANIFEST).read_bytes()
    again = invoke(
        "evaluate", "straight", "--out", str(out), "--worlds", str(worlds), "--trials", "1", "--workers", "1"
    )
    assert (
        again.exit_code == 0
        and "complete, skipped" in again.output
        and (out / MANIFEST).read_bytes() == manifest
    )
    more = invoke(
        "evaluate", "straight", "--out", str(out), "--worlds", str(worlds), "--trials", "2", "--workers", "1"
    )
    assert more.exit_code == 0 and "done" in more.output
    assert json.loads((out / MANIFEST).read_text())["config"]["trials"] == 2


def test_evaluate_refuses_a_bad_worlds_file_and_a_foreign_folder(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps(
            {
                "format": "lfhcp-worlds/1",
                "source": "x",
                "worlds": [
                    {
                        "name": "w",
                        "tier": "t",
                        "obstacles": [{"radius": -1, "loop_s": 1, "keyframes": [[0, 0, 0]]}],
                    }
                ],
            }
        )
    )
    refused = invoke("evaluate", "straight", "--out", str(tmp_path / "eval"), "--worlds", str(bad))
    assert (
        refused.exit_code == 1
        and f"{bad}: " in refused.output
        and "radius" in refused.output
        and "Fix:" in refused.output
    )
    assert not (tmp_path / "eval").exists()
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.pdf").write_text("mine")
    kept = invoke(
        "evaluate",
        "straight",
        "--out",
        str(foreign),
        "--worlds",
        str(worlds_file(tmp_path)),
        "--trials",
        "1",
        "--workers",
        "1",
    )
    assert (
        kept.exit_code == 1
        and "did not write" in kept.output
        and (foreign / "thesis.pdf").read_text() == "mine"
    )
    unknown = invoke(
        "evaluate", "teleport", "--out", str(tmp_path / "e2"), "--worlds", str(worlds_file(tmp_path))
    )
    assert unknown.exit_code == 1 and "teleport: planner" in unknown.output


def test_simulator_settings_are_options_recorded_in_the_results_and_the_fingerprint(tmp_path):
    worlds = worlds_file(tmp_path)

    def evaluated(out: str, *sim: str) -> dict:
        args = [
            "evaluate",
            "straight",
            "--out",
            str(tmp_path / out),
            "--worlds",
            str(worlds),
            "--trials",
            "1",
        ]
        result = invoke(*args, "--workers", "1", *sim)
        assert result.exit_code == 0, result.output
        return json.loads((tmp_path / out / MANIFEST).read_text())

    default = evaluated("default")
    finer = evaluated("finer", "--sim", "substeps=8", "--sim", "footprint_width=0.5")
    settings = json.loads((tmp_path / "finer" / EVALUATION_SUMMARY).read_text())["settings"]
    assert settings["substeps"] == 8 and settings["footprint_width"] == 0.5
    assert json.loads((tmp_path / "default" / EVALUATION_SUMMARY).read_text())["settings"]["substeps"] == 5
    assert default["fingerprint"] != finer["fingerprint"] and finer["config"]["settings"]["substeps"] == 8
    refused = invoke(
        "evaluate", "straight", "--out", str(tmp_path / "x"), "--worlds", str(worlds), "--sim", "substep=3"
    )
    assert (
        refused.exit_code == 1 and "did you mean substeps" in refused.output and not (tmp_path / "x").exists()
    )
