"""The paper's schedule: phase 1 ones, tau 2048 -> 0.1 over 1000 epochs, 500 hard epochs; the weights."""

from __future__ import annotations

import itertools

import pytest

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.models.schedule import epoch_plan, gumbel_tau, overlap_ramp, prior_weight

PAPER = HallucinateConfig()


def test_phase_one_is_all_ones_for_1000_epochs():
    for epoch in (0, 500, 999):
        plan = epoch_plan(epoch, PAPER)
        assert plan.phase == 1 and plan.mask.kind == "ones" and plan.tau is None and not plan.hard


def test_tau_hits_2048_then_0_1_then_one_hot_at_the_right_epochs():
    first, last_soft, first_hard, last = (epoch_plan(e, PAPER) for e in (1000, 1999, 2000, 2499))
    assert first.phase == 2 and first.mask.kind == "soft" and first.tau == pytest.approx(2048.0)
    assert last_soft.mask.kind == "soft" and last_soft.tau == pytest.approx(0.1)
    assert first_hard.hard and first_hard.tau == pytest.approx(0.1)
    assert last.hard and last.epoch == PAPER.total_epochs - 1
    with pytest.raises(ValueError, match="outside"):
        epoch_plan(2500, PAPER)


def test_tau_decays_exponentially():
    taus = [gumbel_tau(e, PAPER) for e in range(1000)]
    ratios = [b / a for a, b in itertools.pairwise(taus)]
    assert max(ratios) == pytest.approx(min(ratios))  # a constant factor per epoch
    assert ratios[0] == pytest.approx((0.1 / 2048) ** (1 / 999))
    assert gumbel_tau(300, PAPER) * gumbel_tau(699, PAPER) == pytest.approx(2048 * 0.1)  # geometric


def test_prior_weight_anneals_from_0_3_to_30_percent_over_750_epochs():
    assert prior_weight(0, PAPER) == pytest.approx(0.3)
    assert prior_weight(375, PAPER) == pytest.approx(0.3 * (0.5 * 0.7 + 0.3))
    assert prior_weight(750, PAPER) == pytest.approx(0.09)
    assert prior_weight(2400, PAPER) == pytest.approx(0.09)
    assert epoch_plan(10, PAPER).weights.prior == pytest.approx(prior_weight(10, PAPER))


def test_overlap_weights_ramp_in_over_750_epochs_of_phase_two():
    assert overlap_ramp(999, PAPER) == 0.0 and epoch_plan(999, PAPER).weights.plan_overlap == 0.0
    assert epoch_plan(1000, PAPER).weights.plan_overlap == pytest.approx(100.0 / 750)
    assert epoch_plan(1748, PAPER).weights.plan_overlap == pytest.approx(100.0 * 749 / 750)
    assert epoch_plan(1749, PAPER).weights.plan_overlap == pytest.approx(100.0)
    assert epoch_plan(2499, PAPER).weights.plan_overlap == pytest.approx(100.0)
    assert epoch_plan(2499, PAPER).weights.obstacle_overlap == 0.0  # public weight 0
    scaled = HallucinateConfig(obstacle_overlap_weight=2.0)
    assert epoch_plan(1749, scaled).weights.obstacle_overlap == pytest.approx(2.0)


def test_short_schedules_keep_both_ends():
    short = HallucinateConfig(phase1_epochs=1, phase2_epochs=3, tau_anneal_epochs=2)
    assert [epoch_plan(e, short).mask.kind for e in range(4)] == ["ones", "soft", "soft", "hard"]
    assert epoch_plan(1, short).tau == pytest.approx(2048.0) and epoch_plan(2, short).tau == pytest.approx(
        0.1
    )
    with pytest.raises(ValueError, match="tau_anneal_epochs"):
        HallucinateConfig(phase2_epochs=10, tau_anneal_epochs=11)
