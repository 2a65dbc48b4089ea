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

#: A collision's failure fields (lfhcp_data/evaluate/failure.py); null in every other row.
FAILURE_FIELDS = [
    described_field("hit", pa.string(), "Collision: what was touched, obstacle or wall.", nullable=True),
    described_field(
        "hit_index", pa.int32(), "Collision: its index in the world's obstacles or walls.", nullable=True
    ),
    described_field(
        "approach",
        pa.string(),
        "Collision: the sector of the thing hit in the robot frame: front (|bearing| <= 45 deg), side, rear (>= 135 deg).",
        nullable=True,
    ),
    described_field(
        "approach_deg",
        pa.float64(),
        "Collision: bearing from the robot's centre to the obstacle's centre or the wall's nearest point (0 ahead, + left).",
        "deg",
        nullable=True,
    ),
    described_field(
        "robot_v_mps",
        pa.float64(),
        "Collision: the robot's speed (negative: backwards).",
        "m/s",
        nullable=True,
    ),
    described_field(
        "robot_omega_rps", pa.float64(), "Collision: the robot's yaw rate.", "rad/s", nullable=True
    ),
    described_field("stopped", pa.bool_(), "Collision: |v| < 0.05 m/s.", nullable=True),
    described_field("reversing", pa.bool_(), "Collision: v <= -0.05 m/s.", nullable=True),
    described_field(
        "obstacle_speed_mps",
        pa.float64(),
        "Collision with an obstacle: its speed over the last 0.01 s (null for a wall).",
        "m/s",
        nullable=True,
    ),
    described_field(
        "first_seen_s",
        pa.float64(),
        "Collision with an obstacle: episode time of the first scan in which it gave a beam's return "
        "(in range and field of view, not occluded); null for a wall or one never seen.",
        "s",
        nullable=True,
    ),
    described_field(
        "warning_s",
        pa.float64(),
        "Collision with an obstacle: from the scan that first showed it to the contact (null: never shown).",
        "s",
        nullable=True,
    ),
    described_field(
        "intervened",
        pa.bool_(),
        "Collision: whether the safety check had replaced a command before the contact.",
        nullable=True,
    ),
    described_field(
        "last_intervention_s",
        pa.float64(),
        "Collision: episode time of the last control step whose command the safety check replaced (null: none).",
        "s",
        nullable=True,
    ),
]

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
        *FAILURE_FIELDS,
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
        **{
            f.name: [None if e.failure is None else getattr(e.failure, f.name) for _, e in rows]
            for f in FAILURE_FIELDS
        },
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
                    group,
                    [e.outcome for e in chosen],
                    [e.time_s for e in chosen],
                    [e.score for e in chosen],
                    failures=[e.failure for e in chosen if e.failure is not None],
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
