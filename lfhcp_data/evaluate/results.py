"""The files of an evaluation, written atomically into its output folder.

``episodes.parquet`` (one row per planner, world and trial), ``trajectories.parquet`` (every
episode's robot state at the control rate, and once more at its end), ``summary.json``
(:class:`~.summary.EvaluationSummary`), ``worlds.json`` (the worlds in the worlds format, so any
row can be replayed) and ``page.html`` (:mod:`.page`). Rows are in the order planners were named,
then world, trial and time, so the bytes depend on the inputs and the seed only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from lfhcp_data.evaluate.episode import EpisodeResult
from lfhcp_data.evaluate.page import evaluation_page
from lfhcp_data.evaluate.planners import PlannerSpec
from lfhcp_data.evaluate.seeds import seed_groups
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import ALL, INTERVALS, EvaluationSummary, PlannerSummary, group_summary
from lfhcp_data.evaluate.worlds import WorldsFile, worlds_json
from lfhcp_data.layout import (
    EVALUATION_EPISODES,
    EVALUATION_PAGE,
    EVALUATION_SUMMARY,
    EVALUATION_TRAJECTORIES,
    EVALUATION_WORLDS,
)
from lfhcp_data.store.atomic import write_text
from lfhcp_data.store.location import StorePath
from lfhcp_data.store.tables import described_field, write_parquet

EPISODES_SCHEMA = pa.schema(
    [
        described_field("planner", pa.string(), "The planner as named on the command line."),
        described_field(
            "kind",
            pa.string(),
            "learned (a planner folder), or the registered name or import path of the planner's factory (straight, dwa, ...).",
        ),
        described_field("safety", pa.bool_(), "Whether the deployment's safety check was on."),
        described_field(
            "privileged",
            pa.bool_(),
            "Whether the planner read the worlds (a reference such as oracle, not a deployable planner).",
        ),
        described_field("world", pa.int32(), "Index of the world in worlds.json."),
        described_field("world_name", pa.string(), "Name of the world."),
        described_field("tier", pa.string(), "Tier of the world."),
        described_field("trial", pa.int32(), "Trial number, from 0."),
        described_field(
            "start_offset_s",
            pa.float64(),
            "World time at which the obstacles stand when the episode starts.",
            "s",
        ),
        described_field("outcome", pa.string(), "success, collision or timeout."),
        described_field(
            "time_s",
            pa.float64(),
            "From the clock start (robot moved 0.1 m) to the end; 0 if it never started.",
            "s",
        ),
        described_field("sim_time_s", pa.float64(), "From the episode start to the end.", "s"),
        described_field("path_length_m", pa.float64(), "Arc length the robot drove.", "m"),
        described_field(
            "min_clearance_m",
            pa.float64(),
            "Smallest gap between the footprint and any obstacle or wall (inf: nothing in the world).",
            "m",
        ),
        described_field(
            "score",
            pa.float64(),
            "BARN score: success x T_opt / clip(T, 2 T_opt, 8 T_opt), T_opt = path length / 2 m/s.",
        ),
        described_field(
            "interventions", pa.int64(), "Commands the safety check replaced by a stop or a back-up."
        ),
    ]
)

TRAJECTORIES_SCHEMA = pa.schema(
    [
        described_field("planner", pa.string(), "The planner as named on the command line."),
        described_field("world", pa.int32(), "Index of the world in worlds.json."),
        described_field("trial", pa.int32(), "Trial number, from 0."),
        described_field("t", pa.float64(), "Episode time (control steps, then the end instant).", "s"),
        described_field("x", pa.float64(), "Robot x, world frame.", "m"),
        described_field("y", pa.float64(), "Robot y, world frame.", "m"),
        described_field("yaw", pa.float64(), "Robot heading.", "rad"),
        described_field("v", pa.float64(), "Robot speed.", "m/s"),
        described_field("omega", pa.float64(), "Robot yaw rate.", "rad/s"),
    ]
)


@dataclass(frozen=True)
class PlannerResults:
    """One planner's episodes, ordered by world, then trial."""

    spec: PlannerSpec
    episodes: list[EpisodeResult]


def episodes_table(results: Sequence[PlannerResults], worlds: WorldsFile) -> pa.Table:
    """One row per episode (EPISODES_SCHEMA)."""
    rows = [(r.spec, e) for r in results for e in r.episodes]
    world = [worlds.worlds[e.world_index] for _, e in rows]
    columns = {
        "planner": [s.label for s, _ in rows],
        "kind": [s.kind for s, _ in rows],
        "safety": [s.safety for s, _ in rows],
        "privileged": [s.privileged for s, _ in rows],
        "world": [e.world_index for _, e in rows],
        "world_name": [w.name for w in world],
        "tier": [w.tier for w in world],
        "trial": [e.trial for _, e in rows],
        "start_offset_s": [e.start_offset_s for _, e in rows],
        "outcome": [e.outcome for _, e in rows],
        "time_s": [e.time_s for _, e in rows],
        "sim_time_s": [e.sim_time_s for _, e in rows],
        "path_length_m": [e.path_length_m for _, e in rows],
        "min_clearance_m": [e.min_clearance_m for _, e in rows],
        "score": [e.score for _, e in rows],
        "interventions": [e.interventions for _, e in rows],
    }
    return pa.table(columns, schema=EPISODES_SCHEMA)


def trajectories_table(results: Sequence[PlannerResults]) -> pa.Table:
    """Every episode's states (TRAJECTORIES_SCHEMA)."""
    parts = [(r.spec.label, e) for r in results for e in r.episodes]
    states = np.concatenate([e.trajectory for _, e in parts]) if parts else np.zeros((0, 6))
    counts = [len(e.trajectory) for _, e in parts]
    columns = {
        "planner": np.repeat(np.array([label for label, _ in parts], dtype=object), counts).tolist(),
        "world": np.repeat([e.world_index for _, e in parts], counts).astype(np.int32),
        "trial": np.repeat([e.trial for _, e in parts], counts).astype(np.int32),
        **{name: states[:, i] for i, name in enumerate(("t", "x", "y", "yaw", "v", "omega"))},
    }
    return pa.table(columns, schema=TRAJECTORIES_SCHEMA)


def summarise(
    results: Sequence[PlannerResults],
    worlds: WorldsFile,
    trials: int,
    seed: int,
    settings: EvaluationSettings,
) -> EvaluationSummary:
    """Rates and means of every planner per tier (in the order tiers first appear) and overall, and
    the settings the episodes were simulated with."""
    tiers = list(dict.fromkeys(w.tier for w in worlds.worlds))
    planners = []
    for r in results:
        groups = []
        for group in [*tiers, ALL]:
            chosen = [e for e in r.episodes if group == ALL or worlds.worlds[e.world_index].tier == group]
            groups.append(
                group_summary(
                    group, [e.outcome for e in chosen], [e.time_s for e in chosen], [e.score for e in chosen]
                )
            )
        planners.append(
            PlannerSummary(
                planner=r.spec.label,
                kind=r.spec.kind,
                safety=r.spec.safety,
                privileged=r.spec.privileged,
                groups=groups,
                training_seed=r.spec.training_seed,
                training_key=r.spec.training_key,
            )
        )
    return EvaluationSummary(
        worlds=len(worlds.worlds),
        trials=trials,
        seed=seed,
        worlds_source=worlds.source,
        intervals=INTERVALS,
        settings=settings.model_dump(mode="json"),
        planners=planners,
        seed_groups=seed_groups(planners),
    )


def write_results(
    out: StorePath, results: Sequence[PlannerResults], worlds: WorldsFile, summary: EvaluationSummary
) -> list[StorePath]:
    """Write the five files into ``out`` (created if needed); returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    write_parquet(episodes_table(results, worlds), out / EVALUATION_EPISODES)
    write_parquet(trajectories_table(results), out / EVALUATION_TRAJECTORIES)
    write_text(out / EVALUATION_WORLDS, worlds_json(worlds))
    write_text(out / EVALUATION_SUMMARY, summary.model_dump_json(indent=2) + "\n")
    write_text(out / EVALUATION_PAGE, evaluation_page(results, worlds, summary))
    return [
        out / name
        for name in (
            EVALUATION_EPISODES,
            EVALUATION_TRAJECTORIES,
            EVALUATION_WORLDS,
            EVALUATION_SUMMARY,
            EVALUATION_PAGE,
        )
    ]
