"""Stage ``sample`` of the Dyna-LfLH method: the hallucinated obstacles themselves, plus LfH-CP's augmentations.

Each accepted filter slot of a window is one sequence (the first ``samples_per_window`` accepted
slots, in slot order; ``filter.draws_per_window`` draws are made, so one sequence per window by
default, the paper's column: one draw of 3 obstacles per window): its N obstacles move at their
drawn velocity from their drawn centre at t0, kind ``critical``, no acceleration or jerk, radius
``sample.radius``. No g(K) is sampled and no clearance or view test is made (the filter judged
the draw). The augmentations are LfH-CP's (``stages.sample``): random obstacles from
``sample_rng(seed, window_id, sample_id)`` avoiding the hallucinated ones, and the open-space
sequence of a window that qualifies. The tables are LfH-CP's, so ``render`` reads them unchanged.
The stage runs in this process (one sequence per window is little work): ``--workers`` is unused.
"""

from __future__ import annotations

import numpy as np

from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.dataset.format import CRITICAL
from lfhcp_data.kernels.trajectories import (
    goal_directions,
    is_open_space,
    motion_positions,
    odometry_times,
    sample_random_obstacles,
    sample_rng,
)
from lfhcp_data.layout import (
    CRITICAL_POINTS,
    FILTER,
    FILTER_DRAWS,
    SAMPLE_OBSTACLES,
    SAMPLE_OUTCOMES,
    SAMPLE_SEQUENCES,
    WINDOW,
    WINDOW_ARRAYS,
    WINDOW_INDEX,
)
from lfhcp_data.stages.base import StageContext, StageResult
from lfhcp_data.stages.motion_tables import MOTION_FIELDS
from lfhcp_data.stages.sample import SampleStage, _motion_rows, _tables, random_rows
from lfhcp_data.store.arrays import open_group, read
from lfhcp_data.store.tables import read_parquet, write_parquet


def window_sequences(
    window_id: int,
    slots: list[tuple[int, np.ndarray]],
    plan: dict[str, np.ndarray],
    cfg: SampleConfig,
    times: np.ndarray,
) -> tuple[list[tuple[tuple, np.ndarray]], int]:
    """The sequences of one window and how many are open-space ones.

    slots: its accepted filter slots in order, each (slot, rows (N, 5): x, y, t0 s, vx, vy);
    plan: plan_pos (233, 2), plan_yaw (233,), plan_vel (233, 2), cmd (233, 2), mean_speed ();
    times (233,) s. Each sequence is (its sequences.parquet fields, its obstacle rows (k, 13))."""
    params = cfg.trajectory_params()
    made: list[tuple[tuple, np.ndarray]] = []
    for sample_id, (slot, obstacles) in enumerate(slots[: cfg.samples_per_window]):
        xy, t0, velocity = obstacles[:, :2], obstacles[:, 2], obstacles[:, 3:5]
        zeros2 = np.zeros((len(xy), 2))
        parts = [_motion_rows(CRITICAL, xy, t0, velocity, zeros2, zeros2, cfg.radius)]
        n_random = 0
        if cfg.random_obstacles and cfg.random_count_max > 0:
            rand = sample_random_obstacles(
                sample_rng(cfg.seed, window_id, sample_id),
                None,
                plan["plan_pos"],
                plan["plan_yaw"],
                times,
                params,
                existing=motion_positions(xy, t0, velocity, times),
                plan_vel=plan["plan_vel"],
            )
            n_random = rand.count
            parts.append(random_rows(rand, times, cfg.radius))
        made.append(((window_id, sample_id, slot, "critical", len(xy), n_random), np.concatenate(parts)))
    n_open = 0
    if cfg.open_space:
        goal = goal_directions(plan["plan_pos"], plan["plan_yaw"])
        if is_open_space(float(plan["mean_speed"]), plan["cmd"], goal, params):
            made.append(((window_id, 0, 0, "open_space", 0, 0), np.zeros((0, 3 + len(MOTION_FIELDS)))))
            n_open = 1
    return made, n_open


class MotionSampleStage(SampleStage):
    """Accepted Dyna-LfLH draws -> obstacle motion laws for every sequence (the drawn obstacles themselves)."""

    def run(self, ctx: StageContext[SampleConfig]) -> StageResult:
        config, times = ctx.config, odometry_times()
        window_dir, filt = ctx.upstream_dir(WINDOW), ctx.upstream_dir(FILTER)
        group = open_group(window_dir / WINDOW_ARRAYS)
        plans = {
            name: read(group, name).astype(np.float64) for name in ("plan_pos", "plan_vel", "plan_yaw", "cmd")
        }
        plans["mean_speed"] = read_parquet(window_dir / WINDOW_INDEX, ["mean_speed"]).column(0).to_numpy()
        slots = read_parquet(filt / FILTER_DRAWS, ["window_id", "sample", "accepted"])
        points = read_parquet(filt / CRITICAL_POINTS).sort_by(
            [("window_id", "ascending"), ("sample", "ascending"), ("rank", "ascending")]
        )
        columns = ("x", "y", "t_crit_s", "vx", "vy")
        values = np.stack([points.column(c).to_numpy() for c in columns], axis=1)
        keys = np.stack([points.column("window_id").to_numpy(), points.column("sample").to_numpy()], axis=1)
        by_window: dict[int, list[tuple[int, np.ndarray]]] = {}
        if len(keys):
            unique, starts = np.unique(keys, axis=0, return_index=True)  # sorted by window, then slot
            stops = np.append(starts[1:], len(keys))
            for (w, s), a, b in zip(unique, starts, stops):
                by_window.setdefault(int(w), []).append((int(s), values[a:b]))
        evaluated = np.unique(slots.column("window_id").to_numpy())
        seqs: list[tuple] = []
        obstacles: list[np.ndarray] = []
        outcomes: list[tuple] = []
        for w in evaluated.tolist():
            plan = {name: value[w] for name, value in plans.items()}
            made, n_open = window_sequences(w, by_window.get(w, []), plan, config, times)
            for meta, drawn_rows in made:
                candidate = len(seqs)
                seqs.append(meta)
                if len(drawn_rows):
                    rows = drawn_rows.copy()
                    rows[:, 0], rows[:, 1] = candidate, np.arange(len(rows))
                    obstacles.append(rows)
            n_critical = len(made) - n_open
            outcomes.append((w, n_critical, n_open, None if n_critical else "not_accepted_by_filter"))
        final = [ctx.out / name for name in (SAMPLE_SEQUENCES, SAMPLE_OBSTACLES, SAMPLE_OUTCOMES)]
        for table, path in zip(_tables(seqs, obstacles, outcomes), final):
            write_parquet(table, path)
        return self._summary(final, None)
