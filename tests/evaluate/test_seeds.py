"""Seed groups: learned planners that differ only by training seed, pooled and spread by hand."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from lfhcp_data.evaluate import evaluate
from lfhcp_data.evaluate.seeds import common_label, seed_groups, training_key
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import PlannerSummary, group_summary, wilson
from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from tests.evaluate.helpers import world


def summary(label, outcomes_by_tier, key="k", seed=0):
    groups = [group_summary(t, o, [1.0] * len(o), [0.0] * len(o)) for t, o in outcomes_by_tier.items()]
    return PlannerSummary(
        planner=label,
        kind="learned",
        safety=True,
        groups=groups,
        training_seed=seed,
        training_key=key,
    )


def test_pooled_rates_mean_and_spread_by_hand():
    s, c, t = "success", "collision", "timeout"
    planners = [
        summary("m/s0", {"easy": [s, s, c, c], "all": [s, s, c, c]}, seed=0),
        summary("m/s1", {"easy": [s, c, c, c], "all": [s, c, c, c]}, seed=1),
        summary("m/s2", {"easy": [s, s, s, t], "all": [s, s, s, t]}, seed=2),
        summary("other", {"easy": [s, s, s, s], "all": [s, s, s, s]}, key="x"),  # alone: no group
        PlannerSummary(planner="straight", kind="straight", safety=False, groups=[]),
    ]
    (group,) = seed_groups(planners)
    assert (group.label, group.planners, group.seeds) == ("m/s*", ["m/s0", "m/s1", "m/s2"], [0, 1, 2])
    easy = group.groups[0]
    assert easy.group == "easy" and easy.episodes == 12
    assert easy.success == wilson(6, 12) and easy.collision == wilson(5, 12) and easy.timeout == wilson(1, 12)
    assert easy.seed_success == [0.5, 0.25, 0.75]
    assert easy.mean == pytest.approx(0.5)
    assert easy.sd == pytest.approx(0.25)  # sample sd of 0.5, 0.25, 0.75
    assert 0 < easy.success.low < 0.5 < easy.success.high < 1


def test_the_training_key_ignores_the_seed_and_nothing_else():
    doc = {"planner": {"seed": 0, "steps": 600}, "datasets": [{"url": "a", "fingerprint": "f"}]}
    same = {"planner": {"seed": 7, "steps": 600}, "datasets": [{"url": "a", "fingerprint": "f"}]}
    longer = {"planner": {"seed": 0, "steps": 601}, "datasets": [{"url": "a", "fingerprint": "f"}]}
    other_data = {"planner": {"seed": 0, "steps": 600}, "datasets": [{"url": "a", "fingerprint": "g"}]}
    assert training_key(doc) == training_key(same)
    assert training_key(doc) != training_key(longer)
    assert training_key(doc) != training_key(other_data)


@pytest.mark.parametrize(
    "labels, label",
    [(["runs/p-s0", "runs/p-s1"], "runs/p-s*"), (["a0/x", "a1/x"], "a*/x"), (["one", "two"], "*")],
)
def test_common_label(labels, label):
    assert common_label(labels) == label


def test_evaluate_groups_planner_folders_that_differ_only_by_seed(tmp_path):
    folder_api = pytest.importorskip("lfhcp_data.planner.folder")
    import torch

    from lfhcp_data.config.planner import PlannerConfig
    from lfhcp_data.planner.model import MotionPlannerTransformer

    def folder(name: str, **keys) -> Path:
        config = PlannerConfig(embed_dim=32, feedforward=64, cnn_channels=(8, 16), **keys)
        torch.manual_seed(config.seed)
        model = MotionPlannerTransformer(config)
        path = tmp_path / name
        folder_api.write_weights(path, model)
        folder_api.write_config(path, config, [], model)
        folder_api.write_manifest(path)
        return path

    planners = [str(folder("p-s0", seed=0)), str(folder("p-s1", seed=1)), str(folder("q", seed=0, steps=7))]
    worlds = tmp_path / "worlds.json"
    worlds.write_text(worlds_json(WorldsFile(worlds=[world("w", timeout=2.0)])))
    result = evaluate(
        [*planners, "straight"],
        str(worlds),
        tmp_path / "out",
        trials=1,
        safety=False,
        settings=EvaluationSettings(),
    )
    (group,) = result.seed_groups
    assert group.planners == planners[:2] and group.seeds == [0, 1]
    assert group.label == str(tmp_path / "p-s*")
    every = group.groups[-1]
    assert every.group == "all" and every.episodes == 2
    assert math.isclose(every.mean, sum(every.seed_success) / 2)
