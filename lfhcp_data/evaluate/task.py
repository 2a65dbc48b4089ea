"""The parallel task of an evaluation: one planner over a fixed chunk of episodes, in a worker.

A worker process imports this module to call :func:`run_task`, so it imports only what episodes
need: the simulator, the planners' protocol and the worlds' and settings' models; no table,
storage or console library, and torch only when a learned planner's policy is unpickled. Each
episode's obstacle start time is drawn here, in the task, so the driver prepares nothing per trial
before the progress bar shows: trial start times come from ``SeedSequence([seed, world, trial])``,
the obstacles standing at a random time of their loops when the robot starts, redrawn while one
is within ``start_clearance_m`` of the footprint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.evaluate.episode import EpisodeResult, EpisodeSpec, run_episodes
from lfhcp_data.evaluate.planners import PlannerSpec, open_planner
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.worlds import World
from lfhcp_data.kernels.sim.footprint import box_circle_gaps
from lfhcp_data.kernels.sim.keyframes import Tracks

OFFSET_TRIES = 100


@dataclass(frozen=True)
class EpisodeTask:
    """A parallel task (picklable): one planner over episodes given as (world, world index, trial)."""

    planner_index: int
    planner: PlannerSpec
    episodes: tuple[tuple[World, int, int], ...]
    seed: int
    settings: EvaluationSettings


def run_task(task: EpisodeTask) -> list[EpisodeResult]:
    """Draw the episodes' start times and run them in lockstep (module level, so workers can call it)."""
    tracks: dict[int, Tracks] = {}
    specs = []
    for world, index, trial in task.episodes:
        if index not in tracks:
            tracks[index] = world.tracks()
        offset = trial_offset(world, index, trial, task.seed, task.settings, tracks[index])
        specs.append(EpisodeSpec(world, index, trial, offset))
    with open_planner(task.planner, task.settings) as planner:
        return run_episodes(specs, planner, task.settings)


def trial_offset(
    world: World, world_index: int, trial: int, seed: int, settings: EvaluationSettings, tracks: Tracks
) -> float:
    """The start time (s) of the obstacles in one trial of a world whose obstacle tracks are
    ``tracks`` (see the module notes); when no draw of ``OFFSET_TRIES`` is clear, the clearest one."""
    pose = np.array([[world.start.x, world.start.y, world.start.yaw]])
    radii = world.radii()
    rng = np.random.default_rng([seed, world_index, trial])
    best, best_gap = 0.0, -np.inf
    for _ in range(OFFSET_TRIES):
        offset = (
            float(rng.uniform(0.0, settings.trial_offset_max_s)) if settings.trial_offset_max_s > 0 else 0.0
        )
        gap = np.inf
        if len(tracks):
            centres = tracks.positions(offset)[None]
            gap = float(
                box_circle_gaps(
                    pose, settings.footprint_length / 2, settings.footprint_width / 2, centres, radii
                ).min()
            )
        if gap > best_gap:
            best, best_gap = offset, gap
        if gap >= settings.start_clearance_m:
            break
    return best
