"""Rates and means per planner and tier with 95 % intervals: ``summary.json``'s model.

Rates (success, collision, timeout) carry the Wilson score interval, which stays inside [0, 1]
and behaves at 0 and 1 successes, unlike the normal approximation. Means (time of the successful
episodes, BARN score of all episodes) carry Student's t interval, mean +- t(0.975, n - 1) s / sqrt(n),
clipped to the values' range (times >= 0, scores in [0, 0.5]); with fewer than two values the
bounds are absent. Trials of one world are not independent, so
the intervals are a guide, not an exact statement.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import NormalDist
from typing import Any

import numpy as np
from pydantic import Field

from lfhcp_data.config.base import StrictModel
from lfhcp_data.evaluate.failure import SECTORS, Failure

SUMMARY_FORMAT = "lfhcp-evaluation/1"
Z_95 = NormalDist().inv_cdf(0.975)
ALL = "all"
MAX_SCORE = 0.5  # the BARN score's best: T_opt / (2 T_opt)


class Rate(StrictModel):
    """A share of episodes with its 95 % Wilson score interval."""

    count: int = Field(ge=0, description="Episodes with this outcome.")
    rate: float = Field(ge=0, le=1, description="count / episodes.")
    low: float = Field(ge=0, le=1, description="Lower end of the 95 % Wilson interval.")
    high: float = Field(ge=0, le=1, description="Upper end of the 95 % Wilson interval.")


class Mean(StrictModel):
    """A mean with its 95 % Student t interval (bounds absent below two values)."""

    n: int = Field(ge=0, description="Values averaged.")
    mean: float | None = Field(description="Their mean (absent without values).")
    low: float | None = Field(description="Lower end of the 95 % t interval.")
    high: float | None = Field(description="Upper end of the 95 % t interval.")


class FailureCounts(StrictModel):
    """What a group's collisions were (lfhcp_data/evaluate/failure.py): counts of collisions."""

    collisions: int = Field(ge=0, description="Collisions these counts break down.")
    obstacle: int = Field(ge=0, description="Collisions with an obstacle.")
    wall: int = Field(ge=0, description="Collisions with a wall.")
    front: int = Field(ge=0, description="The thing hit within 45 degrees of the robot's heading.")
    side: int = Field(ge=0, description="The thing hit 45 to 135 degrees off the heading.")
    rear: int = Field(ge=0, description="The thing hit within 45 degrees of behind.")
    stopped: int = Field(ge=0, description="The robot at |v| < 0.05 m/s.")
    reversing: int = Field(ge=0, description="The robot backing up at v <= -0.05 m/s.")
    intervened: int = Field(ge=0, description="The safety check had replaced a command before the contact.")
    unseen: int = Field(ge=0, description="Obstacle hits no scan before the contact showed.")
    warning_s: Mean = Field(
        description="Seconds from the scan that first showed the obstacle to the contact, over the obstacle hits shown."
    )


class GroupSummary(StrictModel):
    """One planner's results over one tier, or over every episode (group ``all``)."""

    group: str = Field(description="Tier name, or 'all'.")
    episodes: int = Field(ge=0, description="Episodes in the group (worlds x trials).")
    success: Rate
    collision: Rate
    timeout: Rate
    time_s: Mean = Field(description="Time of the successful episodes, from the clock start (s).")
    score: Mean = Field(description="BARN score of all episodes (0 for a failure; at most 0.5).")
    failures: FailureCounts | None = Field(
        None,
        description="What the collisions were (absent from summaries written before the failure fields).",
    )


class PlannerSummary(StrictModel):
    """One planner's rows."""

    planner: str = Field(description="The planner as named on the command line.")
    kind: str = Field(
        description="learned (a planner folder), or the registered name or import path of the planner's factory (straight, dwa, ...)."
    )
    safety: bool = Field(description="Whether the deployment's safety check was on (learned planners only).")
    privileged: bool = Field(
        False,
        description="Whether the planner read the worlds: a reference (oracle), not a deployable planner.",
    )
    groups: list[GroupSummary] = Field(description="Per tier in the worlds' order, then 'all'.")
    training_seed: int | None = Field(None, description="A learned planner's training seed (planner.seed).")
    training_key: str | None = Field(
        None,
        description="A learned planner's training without its seed (seeds.training_key): planners "
        "sharing it differ only by seed and form a seed group.",
    )


class SeedTier(StrictModel):
    """One seed group's results over one tier, or over every episode (group ``all``)."""

    group: str = Field(description="Tier name, or 'all'.")
    episodes: int = Field(ge=0, description="Episodes of every seed together.")
    success: Rate = Field(description="Success pooled over every seed's episodes, Wilson 95 %.")
    collision: Rate = Field(description="Collision pooled over every seed's episodes, Wilson 95 %.")
    timeout: Rate = Field(description="Timeout pooled over every seed's episodes, Wilson 95 %.")
    seed_success: list[float] = Field(description="Each seed's success rate, in the order of seeds.")
    mean: float = Field(ge=0, le=1, description="Mean of the seeds' success rates.")
    sd: float | None = Field(description="Their sample standard deviation (absent below two seeds).")


class SeedGroupSummary(StrictModel):
    """Learned planners trained alike but for the seed, as one row per tier (the seeds module)."""

    label: str = Field(description="The members' common label, '*' where they differ.")
    planners: list[str] = Field(description="The members as named on the command line.")
    seeds: list[int] = Field(description="Their training seeds (planner.seed), in the same order.")
    training_key: str = Field(description="The training the members share but for the seed.")
    groups: list[SeedTier] = Field(description="Per tier in the worlds' order, then 'all'.")


class EvaluationSummary(StrictModel):
    """What ``summary.json`` holds: every planner's rates and means per tier and overall."""

    format: str = Field(SUMMARY_FORMAT, description="Format name and major version.")
    worlds: int = Field(ge=1, description="Worlds evaluated.")
    trials: int = Field(ge=1, description="Trials per world and planner.")
    seed: int = Field(ge=0, description="Seed of the trials' start times (and of generated worlds).")
    worlds_source: str = Field(description="Where the worlds came from (worlds.json holds them).")
    intervals: str = Field(description="How the 95 % intervals are computed.")
    settings: dict[str, Any] = Field(
        description="The simulator's and the deployment's settings the episodes ran with (EvaluationSettings), "
        "substeps as simulated: at least the one asked for, more where the worlds' fastest obstacle needs them."
    )
    planners: list[PlannerSummary]
    seed_groups: list[SeedGroupSummary] = Field(
        [], description="Learned planners that differ only by training seed, aggregated (seeds module)."
    )


INTERVALS = "rates: Wilson score 95 %; means: Student t 95 % (mean +- t(0.975, n-1) s / sqrt(n)), clipped to the values' range"


def wilson(count: int, n: int, z: float = Z_95) -> Rate:
    """The rate count / n with its Wilson score interval (0 episodes: rate 0 in [0, 1])."""
    if n == 0:
        return Rate(count=0, rate=0.0, low=0.0, high=1.0)
    p = count / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = (
        0.0 if count == 0 else max(0.0, centre - half)
    )  # exactly the ends where the formula is, but for rounding
    high = 1.0 if count == n else min(1.0, centre + half)
    return Rate(count=count, rate=p, low=low, high=high)


def t_mean(values: Sequence[float], low: float = -math.inf, high: float = math.inf) -> Mean:
    """The mean of ``values`` with its Student t 95 % interval, clipped to the values' range [low, high]."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        return Mean(n=0, mean=None, low=None, high=None)
    mean = float(x.mean())
    if len(x) < 2:
        return Mean(n=1, mean=mean, low=None, high=None)
    from scipy.special import stdtrit  # here, not at the top: worker processes never need it

    half = float(stdtrit(len(x) - 1, 0.975) * x.std(ddof=1) / math.sqrt(len(x)))
    return Mean(n=len(x), mean=mean, low=max(low, mean - half), high=min(high, mean + half))


def failure_counts(failures: Sequence[Failure]) -> FailureCounts:
    """The counts of a group's collisions from their failure fields."""
    hits = [f for f in failures if f.hit == "obstacle"]
    return FailureCounts(
        collisions=len(failures),
        obstacle=len(hits),
        wall=len(failures) - len(hits),
        **{side: sum(1 for f in failures if f.approach == side) for side in SECTORS},
        stopped=sum(1 for f in failures if f.stopped),
        reversing=sum(1 for f in failures if f.reversing),
        intervened=sum(1 for f in failures if f.intervened),
        unseen=sum(1 for f in hits if f.first_seen_s is None),
        warning_s=t_mean([f.warning_s for f in hits if f.warning_s is not None], low=0.0),
    )


def group_summary(
    group: str,
    outcomes: Sequence[str],
    times: Sequence[float],
    scores: Sequence[float],
    failures: Sequence[Failure] | None = None,
) -> GroupSummary:
    """The rows of one group from its episodes' outcomes, times (s) and scores, in one order, and
    the failure fields of its collisions (counted when given)."""
    n = len(outcomes)
    count = {o: sum(1 for x in outcomes if x == o) for o in ("success", "collision", "timeout")}
    success_times = [t for o, t in zip(outcomes, times) if o == "success"]
    return GroupSummary(
        group=group,
        episodes=n,
        success=wilson(count["success"], n),
        collision=wilson(count["collision"], n),
        timeout=wilson(count["timeout"], n),
        time_s=t_mean(success_times, low=0.0),
        score=t_mean(scores, low=0.0, high=MAX_SCORE),
        failures=None if failures is None else failure_counts(failures),
    )
