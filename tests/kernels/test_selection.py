"""Greedy forward selection and the acceptance rules on hand-built windows.

Every window drives along x at 1 m/s (reference point i at ((i - 1) 0.15 m, 0)); its "recorded"
plan is what the decoder makes of known obstacles, so the right answer is known.
"""

from __future__ import annotations

import itertools

import pytest
import torch

from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.kernels.decoder.params import DecoderParams
from lfhcp_data.kernels.selection import one_hot_presence, select
from lfhcp_data.kernels.selection_rules import (
    ACCEPTED,
    LOSS_RATIO,
    NO_USEFUL_OBSTACLE,
    REASONS,
    TOO_CLOSE,
    SelectionRules,
)

DECODER = DecoderParams()
RADIUS = 0.5
MIDDLE = 17  # reference point (2.4, 0)
FAR = [20.0, 20.0]


def straight_reference(n: int = 1) -> torch.Tensor:
    """(n, 34, 2) reference points along x at 1 m/s."""
    reference = torch.zeros(n, 34, 2, dtype=torch.float64)
    reference[..., 0] = (torch.arange(34, dtype=torch.float64) - 1) * 0.15
    return reference


def window(makers: list[list[float]], when: list[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The reference points and the plan (positions, velocities) the decoder makes of obstacles
    ``makers`` (M, 2) present only at reference times ``when`` (M,): each (1, ...)."""
    reference = straight_reference()
    centres = torch.tensor([makers], dtype=torch.float64)
    result = solve(reference, centres, RADIUS, one_hot_presence(torch.tensor([when]), torch.float64), DECODER)
    return reference, result.positions, result.velocities


def run(plan, candidates: list[list[float]], when: list[int], rules: SelectionRules = SelectionRules()):
    reference, pos, vel = plan
    return select(
        reference,
        pos,
        vel,
        torch.tensor([candidates], dtype=torch.float64),
        torch.tensor([when]),
        RADIUS,
        DECODER,
        rules,
    )


def test_the_obstacle_that_made_the_plan_is_chosen_and_far_ones_never():
    plan = window([[2.4, -0.75]], [MIDDLE])  # 0.75 m below the path: pushes it up
    result = run(plan, [FAR, [2.4, -0.75], [-15.0, 3.0], [2.4, 9.0]], [3, MIDDLE, 20, MIDDLE])
    assert result.order[0].tolist() == [1, -1, -1, -1]
    assert result.n_selected.tolist() == [1]
    assert float(result.final_loss) < 1e-9 * float(result.baseline_loss)
    assert float(result.loss_after[0, 0]) == pytest.approx(float(result.final_loss))
    assert result.reason.tolist() == [ACCEPTED] and bool(result.accepted)


def test_the_improvement_rule_stops_at_the_first_round_below_the_threshold():
    """Twelve copies of one obstacle make the plan; each copy picked helps less than the one before."""
    twelve = [[2.4, -0.75]] * 12
    plan = window(twelve, [MIDDLE] * 12)
    free = run(plan, twelve, [MIDDLE] * 12, SelectionRules(max_obstacles=12, min_improvement=0.0))
    losses = [float(free.baseline_loss)] + free.loss_after[0].tolist()
    gains = [(a - b) / a for a, b in itertools.pairwise(losses)]
    assert all(g > 0.4 for g in gains[:10])  # each copy pushes a little further
    for threshold in (0.52, 0.6, 0.7, 0.8):
        stop = next(i for i, g in enumerate(gains) if g < threshold)
        result = run(plan, twelve, [MIDDLE] * 12, SelectionRules(max_obstacles=12, min_improvement=threshold))
        assert int(result.n_selected) == stop, (threshold, gains)


def test_the_default_one_percent_rule_adds_nothing_after_an_exact_reconstruction():
    plan = window([[2.4, -0.75]], [MIDDLE])
    slight = [1.2, 0.89]  # just inside the activation reach: a tiny, wrong push
    result = run(plan, [slight, [2.4, -0.75], [1.6, -0.8]], [9, MIDDLE, 12])
    assert result.order[0].tolist() == [1, -1, -1]


def test_at_most_seven_obstacles_are_kept():
    twelve = [[2.4, -0.75]] * 12
    plan = window(twelve, [MIDDLE] * 12)
    assert int(run(plan, twelve, [MIDDLE] * 12).n_selected) == 7
    assert int(run(plan, twelve, [MIDDLE] * 12, SelectionRules(max_obstacles=3)).n_selected) == 3
    assert run(plan, twelve, [MIDDLE] * 12).order.shape == (1, 7)


def test_a_window_whose_obstacles_explain_nothing_is_rejected_with_its_reason():
    plan = window([[2.4, -0.75]], [MIDDLE])
    result = run(plan, [FAR, [-10.0, 0.0], [2.4, 6.0]], [MIDDLE, 5, MIDDLE])
    assert result.n_selected.tolist() == [0] and result.order[0].tolist() == [-1, -1, -1]
    assert float(result.final_loss) == pytest.approx(float(result.baseline_loss))
    assert REASONS[int(result.reason)] == "no_useful_obstacle" and not bool(result.accepted)


def test_a_partial_explanation_fails_the_ninety_percent_rule_unless_the_absolute_rule_keeps_it():
    plan = window([[2.4, -0.6]], [MIDDLE])  # the true obstacle is 0.6 m below (too close to keep)
    weaker = [[2.4, -0.8]]  # a weaker push at the same place explains part of the plan
    result = run(plan, weaker, [MIDDLE])
    ratio = float(result.final_loss) / float(result.baseline_loss)
    assert int(result.n_selected) == 1 and 0.1 < ratio < 1.0
    assert int(result.reason) == LOSS_RATIO
    loose = run(plan, weaker, [MIDDLE], SelectionRules(absolute_loss_keep=float(result.final_loss) * 1.01))
    assert int(loose.reason) == ACCEPTED
    strict = run(plan, weaker, [MIDDLE], SelectionRules(absolute_loss_keep=float(result.final_loss) * 0.99))
    assert int(strict.reason) == LOSS_RATIO


def test_a_critical_point_too_close_to_its_reference_point_rejects_the_window():
    plan = window([[2.4, -0.65]], [MIDDLE])  # 0.65 m < 0.5 + 0.2 m from (2.4, 0) at its t_crit
    result = run(plan, [[2.4, -0.65]], [MIDDLE])
    assert int(result.n_selected) == 1 and float(result.final_loss) < 1e-9
    assert int(result.reason) == TOO_CLOSE
    assert int(run(plan, [[2.4, -0.65]], [MIDDLE], SelectionRules(t_crit_clearance=0.1)).reason) == ACCEPTED
    # only its own t_crit counts: 0.78 m from (2.4, 0) at t_crit, 0.5 m from (3.0, 0) four steps on
    beside = window([[3.0, -0.5]], [MIDDLE])
    assert int(run(beside, [[3.0, -0.5]], [MIDDLE]).reason) == ACCEPTED


def test_windows_batched_together_get_what_they_get_alone():
    cases = [
        (window([[2.4, -0.75]], [MIDDLE]), [FAR, [2.4, -0.75], [1.0, 0.85]], [3, MIDDLE, 8]),
        (window([[1.2, 0.75], [3.3, -0.8]], [9, 23]), [[3.3, -0.8], FAR, [1.2, 0.75]], [23, 2, 9]),
        (window([[2.4, -0.75]], [MIDDLE]), [FAR, [-10.0, 0.0], [2.4, 6.0]], [MIDDLE, 5, MIDDLE]),
    ]
    alone = [run(plan, cands, when) for plan, cands, when in cases]
    together = select(
        torch.cat([p[0] for p, _, _ in cases]),
        torch.cat([p[1] for p, _, _ in cases]),
        torch.cat([p[2] for p, _, _ in cases]),
        torch.tensor([c for _, c, _ in cases], dtype=torch.float64),
        torch.tensor([w for _, _, w in cases]),
        RADIUS,
        DECODER,
    )
    for i, single in enumerate(alone):
        assert together.order[i].tolist() == single.order[0].tolist()
        assert together.reason[i] == single.reason[0]
        assert float(together.final_loss[i]) == pytest.approx(
            float(single.final_loss[0]), rel=1e-9, abs=1e-15
        )
    assert together.reason.tolist()[2] == NO_USEFUL_OBSTACLE


def test_bad_inputs_are_value_errors():
    plan = window([[2.4, -0.75]], [MIDDLE])
    with pytest.raises(ValueError, match="t_crit must lie"):
        run(plan, [FAR], [34])
    with pytest.raises(ValueError, match="N >= 1"):
        select(
            plan[0],
            plan[1],
            plan[2],
            torch.zeros(1, 0, 2, dtype=torch.float64),
            torch.zeros(1, 0, dtype=torch.int64),
            RADIUS,
            DECODER,
        )
    with pytest.raises(ValueError, match="max_obstacles"):
        SelectionRules(max_obstacles=0)


def test_the_public_ratio_keeps_a_window_the_paper_ratio_rejects():
    """The public rule scores positions only, against the chord of the plan (LfH/eval.py:74, 122-130)."""
    plan = window([[2.4, -0.6]], [MIDDLE])
    weaker = [[2.4, -0.71]]  # 0.71 m from (2.4, 0) at t_crit: not too close, a partial explanation
    paper = run(plan, weaker, [MIDDLE])
    public = run(plan, weaker, [MIDDLE], SelectionRules(loss_ratio="public"))
    assert int(paper.reason) == LOSS_RATIO and 0.1 < float(paper.ratio) < 0.2
    assert int(public.reason) == ACCEPTED and float(public.ratio) < 0.1
    assert float(paper.ratio) == pytest.approx(
        float(paper.final_loss) / float(paper.baseline_loss), rel=1e-12
    )
    assert public.order.tolist() == paper.order.tolist()  # the rounds use the training loss either way


def test_the_public_ratio_is_positions_only_against_the_chord():
    reference, pos, vel = window([[2.4, -0.6]], [MIDDLE])
    result = select(
        reference,
        pos,
        vel,
        torch.tensor([[[2.4, -0.8]]], dtype=torch.float64),
        torch.tensor([[MIDDLE]]),
        RADIUS,
        DECODER,
        SelectionRules(loss_ratio="public"),
    )
    decoded = solve(
        reference,
        torch.tensor([[[2.4, -0.8]]], dtype=torch.float64),
        RADIUS,
        one_hot_presence(torch.tensor([[MIDDLE]]), torch.float64),
        DECODER,
    )
    numerator = float(((pos - decoded.positions) ** 2).sum(dim=1).mean())  # sum over steps, mean over x, y
    chord = pos[:, :1] + torch.linspace(0, 1, pos.shape[1], dtype=torch.float64)[None, :, None] * (
        pos[:, -1:] - pos[:, :1]
    )
    denominator = float(((chord - pos) ** 2).sum())  # sum over steps and over x, y
    assert int(result.n_selected) == 1
    assert float(result.ratio) == pytest.approx(numerator / denominator, rel=1e-9)


def test_keeping_the_first_obstacle_turns_no_useful_obstacle_into_the_low_loss_keep():
    """The public code appends round 0's best obstacle without the 1 % test (LfH/eval.py:76-84)."""
    plan = window([[2.4, -0.75]], [MIDDLE])
    useless = [[1.2, 0.89]]  # its push makes the loss worse
    low_loss = SelectionRules(absolute_loss_keep=5.0)
    paper = run(plan, useless, [9], low_loss)
    public = run(plan, useless, [9], SelectionRules(absolute_loss_keep=5.0, keep_first_obstacle=True))
    assert int(paper.n_selected) == 0 and int(paper.reason) == NO_USEFUL_OBSTACLE
    assert int(public.n_selected) == 1 and float(public.final_loss) > float(public.baseline_loss)
    assert float(public.final_loss) < 5.0 and int(public.reason) == ACCEPTED
    assert int(run(plan, useless, [9], SelectionRules(keep_first_obstacle=True)).reason) == LOSS_RATIO
