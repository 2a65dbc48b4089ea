"""The experiment table from hand-made evaluations and coverage documents: pooled rates, the seeds'
mean and spread, the measures, the costs and Spearman's rho computed by hand."""

from __future__ import annotations

import math

import pytest

from lfhcp_data.errors import StageError
from lfhcp_data.evaluate.seeds import seed_groups
from lfhcp_data.evaluate.summary import ALL, EvaluationSummary, PlannerSummary, group_summary
from lfhcp_data.experiment.figure import success_against_measures
from lfhcp_data.experiment.table import VariantResult, experiment_table, markdown
from lfhcp_data.stages.coverage.document import Coverage


def planner(name: str, successes: int, seed: int, key: str | None = "k", episodes: int = 4) -> PlannerSummary:
    outcomes = ["success"] * successes + ["collision"] * (episodes - successes)
    groups = [group_summary(g, outcomes, [10.0] * episodes, [0.1] * episodes) for g in ("t", ALL)]
    return PlannerSummary(
        planner=name, kind="learned", safety=True, groups=groups, training_seed=seed, training_key=key
    )


def evaluation(*planners: PlannerSummary) -> EvaluationSummary:
    return EvaluationSummary(
        worlds=1,
        trials=4,
        seed=0,
        worlds_source="test",
        intervals="wilson",
        settings={},
        planners=list(planners),
        seed_groups=seed_groups(planners),
    )


def coverage(dcs: float, pair: float, sequences: int, approach: float | None = None) -> Coverage:
    scores = None
    if approach is not None:
        scores = {"dcs": approach, "joint_bins": 1, "bins": {}, "curve": [], "points": {}}
    return Coverage.model_validate(
        {
            "subsets": [{"components": ["r", "theta", "s", "psi"], "dcs": dcs}],
            "curve": [],
            "points": {},
            "bins": {},
            "joint_bins": 1,
            "sequences": sequences,
            "samples_per_window": 1,
            "obstacles": {},
            "random": None,
            "pairs": {"dcs": pair, "reachable_bins": 1, "curve": [], "points": {}},
            "authors_grid": None,
            "approach": scores,
        }
    )


def result(
    name: str, successes: tuple[int, int], dcs: float, pair: float, approach: float = 1.0
) -> VariantResult:
    return VariantResult(
        name=name,
        description="",
        overrides=(f"sample.seed={len(name)}",),
        coverage=coverage(dcs, pair, 100, approach),
        evaluation=evaluation(*(planner(f"{name}-t{s}", n, s) for s, n in enumerate(successes))),
        dataset_s=50.0,
        own_s=20.0,
        shared_stages=("ingest",),
        planner_s=30.0,
    )


def test_rows_pool_the_seeds_and_rho_is_spearmans_by_hand():
    results = [
        result("a", (2, 4), 30, 5),
        result("b", (1, 1), 10, 6),
        result("c", (0, 2), 20, 7, approach=2.0),
    ]
    table = experiment_table("q", "test", 4, results, [planner("straight", 1, 0, key=None)])
    a = table.variants[0]
    everything = a.tiers[-1]
    assert everything.group == ALL and everything.episodes == 8 and everything.success.count == 6
    assert everything.seed_success == [0.5, 1.0] and everything.mean == 0.75
    assert everything.sd == pytest.approx(math.sqrt(0.125))
    assert a.seeds == [0, 1] and a.measures == {
        "dcs": 30,
        "pair_dcs": 5,
        "approach_dcs": 1.0,
        "sequences": 100,
    }
    assert table.variants[1].tiers[-1].sd == 0
    # success ranks (3, 1.5, 1.5); DCS ranks (3, 1, 2): rho = 1.5 / sqrt(1.5 * 2); pairs the opposite
    rho = {c.measure: c.rho for c in table.correlations}
    assert rho["dcs"] == pytest.approx(1.5 / math.sqrt(3.0))
    assert rho["pair_dcs"] == pytest.approx(-1.5 / math.sqrt(3.0))
    assert rho["sequences"] is None  # a constant column ranks nothing
    # approach (1, 1, 2) ranks (1.5, 1.5, 3) against success (3, 1.5, 1.5): cov = -0.75, var 1.5 each
    assert rho["approach_dcs"] == pytest.approx(-0.5)
    assert table.baselines[0].tiers[-1].mean == 0.25 and table.baselines[0].tiers[-1].sd is None
    text = markdown(table)
    assert "| a | 75.0 [" in text and "75.0 ± 35.4" in text and "rho = +0.87 over 3 variants" in text
    assert "| straight (baseline) |" in text and "`sample.seed=1`" in text
    assert success_against_measures(table)[:4] == b"\x89PNG"


def test_two_variants_have_no_correlation_and_one_seed_is_its_planners_rates():
    one = VariantResult(
        name="solo",
        description="",
        overrides=(),
        coverage=coverage(1, 1, 1, 1.0),
        evaluation=evaluation(planner("solo-t0", 3, 0)),
        dataset_s=1.0,
        own_s=1.0,
        shared_stages=(),
        planner_s=1.0,
    )
    table = experiment_table("q", "test", 4, [one, result("b", (1, 1), 10, 6)], [])
    assert table.variants[0].tiers[-1].mean == 0.75 and table.variants[0].tiers[-1].sd is None
    assert all(c.rho is None and c.variants == 2 for c in table.correlations)


def test_planners_that_are_not_one_seed_group_are_refused():
    mixed = result("m", (1, 2), 1, 1)
    mixed = VariantResult(
        **{
            **mixed.__dict__,
            "evaluation": evaluation(planner("x", 1, 0, key="k1"), planner("y", 1, 1, key="k2")),
        }
    )
    with pytest.raises(StageError, match="not one training differing only by seed"):
        experiment_table("q", "test", 4, [mixed], [])
