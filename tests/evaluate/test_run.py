"""The whole evaluation: the same bytes on one and two workers, the five files, and refusals."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate import evaluate
from lfhcp_data.evaluate.planners import PlannerSpec, planner_spec
from lfhcp_data.evaluate.run import run_evaluation
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.task import trial_offset
from lfhcp_data.evaluate.worlds import WorldsFile, read_worlds, worlds_json
from lfhcp_data.kernels.sim.footprint import box_circle_gaps
from lfhcp_data.layout import (
    EVALUATION_EPISODES,
    EVALUATION_PAGE,
    EVALUATION_SUMMARY,
    EVALUATION_TRAJECTORIES,
    EVALUATION_WORLDS,
)
from tests.evaluate.helpers import goal_seeker, mover, static, world

WORLDS = WorldsFile(
    source="tests",
    worlds=[
        world(
            "crossing",
            tier="easy",
            obstacles=[mover([(0, 1.5, 4), (4, 1.5, -4)], 8.0), static(0.5, 2.5)],
            timeout=8.0,
        ),
        world("blocked", tier="hard", obstacles=[static(1.5, 0.1)], start=(4.0, 0.0, math.pi), timeout=8.0),
        world("empty", tier="hard", walls=[(-1.5, -3, -1.2, 3)], timeout=8.0),
    ],
)
SETTINGS = EvaluationSettings(episodes_per_task=2, trial_offset_max_s=4.0)
FILES = (EVALUATION_EPISODES, EVALUATION_TRAJECTORIES, EVALUATION_SUMMARY, EVALUATION_WORLDS, EVALUATION_PAGE)


def specs() -> list[PlannerSpec]:
    return [
        planner_spec("straight", safety=True),
        planner_spec("dwa", safety=True),
        PlannerSpec("stub", "learned", policy=goal_seeker, safety=True),
    ]


@pytest.mark.integration  # worker processes
def test_one_and_two_workers_write_the_same_bytes(tmp_path):
    for workers in (1, 2):
        run_evaluation(
            specs(), WORLDS, tmp_path / str(workers), trials=2, seed=3, workers=workers, settings=SETTINGS
        )
    for name in FILES:
        assert (tmp_path / "1" / name).read_bytes() == (tmp_path / "2" / name).read_bytes(), name


def test_the_files_agree_with_each_other(tmp_path):
    planners = [s for s in specs() if s.kind != "dwa"]  # dwa, the slowest, has its own tests
    summary = run_evaluation(planners, WORLDS, tmp_path, trials=2, seed=3, settings=SETTINGS)
    episodes = pq.read_table(tmp_path / EVALUATION_EPISODES).to_pylist()
    assert len(episodes) == 2 * 3 * 2
    assert [(e["planner"], e["world"], e["trial"]) for e in episodes[:3]] == [
        ("straight", 0, 0),
        ("straight", 0, 1),
        ("straight", 1, 0),
    ]
    assert {e["safety"] for e in episodes if e["kind"] == "learned"} == {True}
    assert {e["safety"] for e in episodes if e["kind"] != "learned"} == {False}
    blocked = [e for e in episodes if e["world_name"] == "blocked" and e["planner"] == "straight"]
    assert {e["outcome"] for e in blocked} == {"collision"}

    trajectories = pq.read_table(tmp_path / EVALUATION_TRAJECTORIES)
    assert trajectories.column_names == ["planner", "world", "trial", "t", "x", "y", "yaw", "v", "omega"]
    first = trajectories.slice(0, 1).to_pylist()[0]
    assert (first["planner"], first["world"], first["trial"], first["t"], first["x"]) == (
        "straight",
        0,
        0,
        0.0,
        3.0,
    )

    on_disk = json.loads((tmp_path / EVALUATION_SUMMARY).read_text())
    assert on_disk == json.loads(summary.model_dump_json())
    for planner in summary.planners:
        assert [g.group for g in planner.groups] == ["easy", "hard", "all"]
        rows = [e for e in episodes if e["planner"] == planner.planner]
        overall = planner.groups[-1]
        assert overall.episodes == len(rows)
        assert overall.success.count == sum(e["outcome"] == "success" for e in rows)
        assert overall.success.count + overall.collision.count + overall.timeout.count == len(rows)
        assert overall.score.mean == pytest.approx(sum(e["score"] for e in rows) / len(rows))

    assert read_worlds(tmp_path / EVALUATION_WORLDS) == WORLDS
    page = (tmp_path / EVALUATION_PAGE).read_text()
    assert "<script" not in page and "://" not in page and page.count("<svg") >= 3  # nothing to fetch


def trial_offsets(world, trials, seed, settings=SETTINGS):
    return [trial_offset(world, 0, t, seed, settings, world.tracks()) for t in range(trials)]


def test_trial_starts_are_seeded_per_world_and_trial_and_clear_of_the_robot():
    w = WORLDS.worlds[0]
    offsets = trial_offsets(w, 3, seed=3)
    assert offsets == trial_offsets(w, 3, seed=3)
    assert offsets != trial_offsets(w, 3, seed=4) and len(set(offsets)) == 3
    assert all(0 <= o < SETTINGS.trial_offset_max_s for o in offsets)
    tracks, radii = w.tracks(), w.radii()
    for offset in offsets:
        gaps = box_circle_gaps(
            np.array([[w.start.x, w.start.y, w.start.yaw]]),
            SETTINGS.footprint_length / 2,
            SETTINGS.footprint_width / 2,
            tracks.positions(offset)[None],
            radii,
        )
        assert gaps.min() >= SETTINGS.start_clearance_m
    assert trial_offsets(w, 2, seed=3, settings=SETTINGS.model_copy(update={"trial_offset_max_s": 0.0})) == [
        0.0,
        0.0,
    ]


def test_evaluate_refuses_bad_arguments_naming_them(tmp_path):
    bad = tmp_path / "worlds.json"
    bad.write_text(json.dumps({"format": "lfhcp-worlds/1", "worlds": [{"name": "w", "timeout_s": -1}]}))
    cases = [
        (dict(planners=["straight"], worlds=str(bad)), str(bad), "worlds[0].timeout_s"),
        (dict(planners=["no-such-planner"], worlds=str(bad)), "no-such-planner", "planner"),
        (dict(planners=["straight", "straight"], worlds=str(bad)), "evaluate", "planners"),
        (dict(planners=["straight"], worlds=str(bad), trials=0), "evaluate", "trials"),
    ]
    for kwargs, file, field in cases:
        with pytest.raises(InputError) as caught:
            evaluate(out=tmp_path / "out", **kwargs)
        assert (caught.value.file, caught.value.field) == (file, field)
    assert not (tmp_path / "out").exists()


def test_evaluate_a_planner_folder_from_train_planner(tmp_path):
    folder_api = pytest.importorskip("lfhcp_data.planner.folder")
    from lfhcp_data.config.planner import PlannerConfig
    from lfhcp_data.planner.model import MotionPlannerTransformer

    config = PlannerConfig()
    model = MotionPlannerTransformer(config)
    folder = tmp_path / "planner"
    folder_api.write_weights(folder, model)
    folder_api.write_config(folder, config, [], model)
    folder_api.write_manifest(folder)
    worlds = tmp_path / "worlds.json"
    worlds.write_text(worlds_json(WorldsFile(worlds=[world("w", timeout=2.0)])))
    summary = evaluate(
        [str(folder), "straight"], str(worlds), tmp_path / "out", trials=1, safety=False, settings=SETTINGS
    )
    learned = summary.planners[0]
    assert (learned.kind, learned.safety, learned.groups[-1].episodes) == ("learned", False, 1)
