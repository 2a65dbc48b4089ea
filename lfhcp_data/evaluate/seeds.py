"""Planner folders that differ only by their training seed, summarised as one row.

One training seed is one draw of a learned planner: two seeds of the same data and schedule can
differ by more than one planner's 95 % interval, so a closed-loop figure of a learned planner is a
figure over seeds. ``evaluate`` groups the learned planners whose training was the same but for
``planner.seed`` (same configuration, same datasets: :func:`training_key`) and gives each group of
two or more, per tier and overall: the success, collision and timeout rates pooled over every
episode of every seed, with their Wilson 95 % intervals; each seed's success rate; and their mean
and sample standard deviation (the spread across seeds). The pooled interval treats the seeds'
episodes as independent, so it is a guide to the sampling error, and the spread is the training's.
"""

from __future__ import annotations

import hashlib
import json
import statistics
from collections.abc import Mapping, Sequence
from typing import Any

from lfhcp_data.evaluate.summary import PlannerSummary, SeedGroupSummary, SeedTier, wilson

OUTCOMES = ("success", "collision", "timeout")


def training_key(config_document: Mapping[str, Any]) -> str:
    """A digest of a planner folder's ``config.json`` document without ``planner.seed``: equal for
    two trainings that differ only by their seed (configuration and datasets)."""
    planner = {k: v for k, v in dict(config_document.get("planner", {})).items() if k != "seed"}
    same = {"planner": planner, "datasets": config_document.get("datasets", [])}
    return hashlib.sha256(json.dumps(same, sort_keys=True).encode()).hexdigest()[:16]


def common_label(labels: Sequence[str]) -> str:
    """The labels' longest common prefix and suffix around a '*': ``m/s0``, ``m/s1`` -> ``m/s*``."""
    prefix = _shared_start(labels)
    suffix = _shared_start([label[len(prefix) :][::-1] for label in labels])[::-1]
    return f"{prefix}*{suffix}"


def _shared_start(texts: Sequence[str]) -> str:
    """The characters every one of ``texts`` starts with."""
    n = 0
    while all(len(t) > n and t[n] == texts[0][n] for t in texts):
        n += 1
    return texts[0][:n]


def seed_groups(planners: Sequence[PlannerSummary]) -> list[SeedGroupSummary]:
    """The groups of two or more ``planners`` that share a training key, in the order their first
    member appears; each member's groups must list the same tiers (one evaluation's summaries)."""
    members: dict[str, list[PlannerSummary]] = {}
    for planner in planners:
        if planner.training_key is not None:
            members.setdefault(planner.training_key, []).append(planner)
    out = []
    for key, group in members.items():
        if len(group) < 2:
            continue
        tiers = []
        for i, first in enumerate(group[0].groups):
            rows = [member.groups[i] for member in group]
            episodes = sum(row.episodes for row in rows)
            pooled = {o: wilson(sum(getattr(row, o).count for row in rows), episodes) for o in OUTCOMES}
            rates = [row.success.rate for row in rows]
            tiers.append(
                SeedTier(
                    group=first.group,
                    episodes=episodes,
                    seed_success=rates,
                    mean=statistics.fmean(rates),
                    sd=statistics.stdev(rates) if len(rates) > 1 else None,
                    **pooled,
                )
            )
        out.append(
            SeedGroupSummary(
                label=common_label([m.planner for m in group]),
                planners=[m.planner for m in group],
                seeds=[m.training_seed if m.training_seed is not None else -1 for m in group],
                training_key=key,
                groups=tiers,
            )
        )
    return out
