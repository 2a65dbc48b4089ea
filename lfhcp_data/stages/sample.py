"""Stage ``sample``: S2 obstacle-trajectory samples g(K) per accepted window, plus the augmentations.

Outputs (all Parquet, in ``<run>/sample/``):

- ``sequences.parquet``: one row per candidate sequence (window x sample, and open-space ones).
- ``obstacles.parquet``: one row per obstacle of a sequence: its motion law (position ``x, y`` at
  time ``t0``, velocity, acceleration, jerk) and radius; ``render`` evaluates it at the scan steps.
- ``windows.parquet``: what happened to every window (sequences made, or why it was dropped).

Work is split into tasks of ``windows_per_task`` windows; each task's worker writes its tables as
part files straight into the run store (a folder or URL), so a killed run resumes where it
stopped. The driver then streams the parts, in task order, into the three tables, in row groups of
``ROW_GROUP_ROWS`` rows (``render``'s tasks read only the groups of their sequences). Randomness
comes from ``SeedSequence(seed, (window_id, sample_id))``: the result does not depend on workers,
order or the task split.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ..config.sample import SampleConfig
from ..dataset.format import CRITICAL, RANDOM
from ..kernels.trajectories import (
    CriticalFailure,
    TrajectoryParams,
    goal_directions,
    is_open_space,
    odometry_times,
    sample_critical_obstacles,
    sample_random_obstacles,
    sample_rng,
)
from ..progress import progress_bar
from ..store.arrays import open_group
from ..store.location import StorePath, list_files, make_dirs
from ..store.tables import read_parquet, write_parquet, write_parquet_stream
from .base import Stage, StageContext, StageResult
from .window import INDEX_FILE, WINDOWS_ZARR

SEQUENCES_FILE = "sequences.parquet"
OBSTACLES_FILE = "obstacles.parquet"
WINDOWS_FILE = "windows.parquet"
ROW_GROUP_ROWS = 65_536  # rows per Parquet row group of the three tables

MOTION_FIELDS = ("x", "y", "t0", "vx", "vy", "ax", "ay", "jx", "jy", "radius")

SEQUENCES_SCHEMA = pa.schema([
    pa.field("candidate_id", pa.int64(), nullable=False),
    pa.field("window_id", pa.int64(), nullable=False),
    pa.field("sample_id", pa.int32(), nullable=False),
    pa.field("kind", pa.string(), nullable=False),
    pa.field("n_critical", pa.int16(), nullable=False),
    pa.field("n_random", pa.int16(), nullable=False),
])
OBSTACLES_SCHEMA = pa.schema(
    [pa.field("candidate_id", pa.int64(), nullable=False), pa.field("slot", pa.int16(), nullable=False),
     pa.field("kind", pa.int8(), nullable=False)]
    + [pa.field(name, pa.float64(), nullable=False) for name in MOTION_FIELDS]
)
WINDOWS_SCHEMA = pa.schema([
    pa.field("window_id", pa.int64(), nullable=False),
    pa.field("critical_sequences", pa.int32(), nullable=False),
    pa.field("open_space_sequences", pa.int32(), nullable=False),
    pa.field("reason", pa.string(), nullable=True),
])


@dataclass(frozen=True)
class WindowInput:
    """One window as a task sees it. critical_xy (M, 2) m and t_crit_s (M,) s, M = 0 if not accepted."""

    window_id: int
    accepted: bool
    critical_xy: np.ndarray
    t_crit_s: np.ndarray
    plan_pos: np.ndarray  # (233, 2) m
    plan_yaw: np.ndarray  # (233,) rad
    cmd: np.ndarray  # (233, 2) v, omega
    mean_speed: float


@dataclass(frozen=True)
class Task:
    index: int
    windows: tuple[WindowInput, ...]
    config: SampleConfig
    parts: StorePath | None = None  # where sample_task writes this task's part files


def sample_task(task: Task) -> int:
    """Sample one task's windows and write its three part files (atomically, each); returns the windows done."""
    if task.parts is None:
        raise ValueError("sample_task needs Task.parts, the folder its part files go to")
    for i, table in enumerate(sample_windows(task)):
        write_parquet(table, _part_path(task.parts, task.index, i))
    return len(task.windows)


def trajectory_params(config: SampleConfig) -> TrajectoryParams:
    """The trajectory kernel's parameters from the stage's configuration."""
    names = TrajectoryParams.__dataclass_fields__.keys() - {"open_space_turn_horizon_s"}
    return TrajectoryParams(**{name: getattr(config, name) for name in names})


def sample_windows(task: Task) -> tuple[pa.Table, pa.Table, pa.Table]:
    """Sequences, obstacles and window outcomes of one task (candidate ids local to the task)."""
    cfg, params, times = task.config, trajectory_params(task.config), odometry_times()
    seqs: list[tuple] = []
    obstacles: list[np.ndarray] = []
    outcomes: list[tuple] = []
    for w in task.windows:
        made, reason = [], None
        if w.accepted and len(w.critical_xy):
            for sample_id in range(cfg.samples_per_window):
                rng = sample_rng(cfg.seed, w.window_id, sample_id)
                crit = sample_critical_obstacles(rng, w.critical_xy, w.t_crit_s, w.plan_pos, w.plan_yaw, times, params)
                if isinstance(crit, CriticalFailure):
                    made, reason = [], crit.reason
                    break
                rows = [_motion_rows(CRITICAL, w.critical_xy, w.t_crit_s, _polar(crit.speed, crit.heading), crit.acceleration, crit.jerk, cfg.radius)]
                n_random = 0
                if cfg.random_obstacles and cfg.random_count_max > 0:
                    rand = sample_random_obstacles(rng, None, w.plan_pos, w.plan_yaw, times, params, existing=crit.positions)
                    n_random = rand.count
                    zeros = np.zeros((n_random, 2))
                    rows.append(_motion_rows(RANDOM, rand.positions[:, 0], times[:1].repeat(n_random), _polar(rand.speed, rand.heading), zeros, zeros, cfg.radius))
                made.append(((w.window_id, sample_id, "critical", len(w.critical_xy), n_random), np.concatenate(rows)))
        elif w.accepted:
            reason = "no_critical_points"
        else:
            reason = "not_accepted_by_filter"
        n_open = 0
        if cfg.open_space:
            goal = goal_directions(w.plan_pos, w.plan_yaw)
            if is_open_space(w.mean_speed, w.cmd, goal, params):
                made.append(((w.window_id, 0, "open_space", 0, 0), np.zeros((0, 3 + len(MOTION_FIELDS)))))
                n_open = 1
        for meta, rows in made:
            candidate = len(seqs)
            seqs.append(meta)
            if len(rows):
                rows = rows.copy()
                rows[:, 0] = candidate
                rows[:, 1] = np.arange(len(rows))
                obstacles.append(rows)
        outcomes.append((w.window_id, len(made) - n_open, n_open, reason))
    return _tables(seqs, obstacles, outcomes)


def _polar(speed: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Velocity vectors (k, 2) m/s of speeds (k,) and headings (k,) rad."""
    return np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=-1)


def _motion_rows(kind: int, origin, t0, velocity, acceleration, jerk, radius: float) -> np.ndarray:
    """(k, 13) rows: candidate (filled later), slot (filled later), kind, then MOTION_FIELDS."""
    k = len(origin)
    return np.column_stack([
        np.zeros(k), np.zeros(k), np.full(k, kind), origin, t0, velocity, acceleration, jerk, np.full(k, radius),
    ])


def _tables(seqs: list[tuple], obstacles: list[np.ndarray], outcomes: list[tuple]) -> tuple[pa.Table, pa.Table, pa.Table]:
    cols = list(zip(*seqs)) if seqs else [[]] * 5
    sequences = pa.Table.from_pydict({
        "candidate_id": np.arange(len(seqs), dtype=np.int64),
        "window_id": np.asarray(cols[0], np.int64), "sample_id": np.asarray(cols[1], np.int32),
        "kind": pa.array(cols[2], pa.string()), "n_critical": np.asarray(cols[3], np.int16),
        "n_random": np.asarray(cols[4], np.int16),
    }, schema=SEQUENCES_SCHEMA)
    rows = np.concatenate(obstacles) if obstacles else np.zeros((0, 3 + len(MOTION_FIELDS)))
    obstacle_table = pa.Table.from_pydict({
        "candidate_id": rows[:, 0].astype(np.int64), "slot": rows[:, 1].astype(np.int16), "kind": rows[:, 2].astype(np.int8),
        **{name: rows[:, 3 + i] for i, name in enumerate(MOTION_FIELDS)},
    }, schema=OBSTACLES_SCHEMA)
    ocols = list(zip(*outcomes)) if outcomes else [[]] * 4
    windows = pa.Table.from_pydict({
        "window_id": np.asarray(ocols[0], np.int64), "critical_sequences": np.asarray(ocols[1], np.int32),
        "open_space_sequences": np.asarray(ocols[2], np.int32), "reason": pa.array(ocols[3], pa.string()),
    }, schema=WINDOWS_SCHEMA)
    return sequences, obstacle_table, windows


class SampleStage(Stage):
    """Accepted windows and their critical points -> obstacle motion laws for every sequence."""

    name = "sample"
    code_version = "2"  # 2: tables written in fixed row groups of ROW_GROUP_ROWS
    upstream = ("window", "filter")

    def run(self, ctx: StageContext) -> StageResult:
        config: SampleConfig = ctx.config  # type: ignore[assignment]
        final = [ctx.out / name for name in (SEQUENCES_FILE, OBSTACLES_FILE, WINDOWS_FILE)]
        if not all(p.is_file() for p in final):
            parts = ctx.scratch
            make_dirs(parts)
            n_windows = read_parquet(ctx.upstream_dir("window") / INDEX_FILE, ["window_id"]).num_rows
            step = config.windows_per_task
            spans = [(i, a, min(a + step, n_windows)) for i, a in enumerate(range(0, n_windows, step))]
            done = set(list_files(parts))  # one listing, not a request per task on a URL store
            todo = [span for span in spans if _part_path(parts, span[0], 2).name not in done]
            with ctx.options.open_executor() as executor, progress_bar(ctx.options.console, "sample", n_windows, unit="windows") as bar:
                bar.advance(n_windows - sum(b - a for _, a, b in todo))
                executor.run(sample_task, self._tasks(ctx, config, parts, todo), lambda task, windows: bar.advance(windows))
            self._concatenate(parts, len(spans), final)
        return self._summary(final)

    def _tasks(self, ctx: StageContext, config: SampleConfig, parts: StorePath, spans: list[tuple[int, int, int]]) -> Iterator[Task]:
        """The tasks of ``spans`` (task index, first window, stop), built as they are submitted."""
        group = open_group(ctx.upstream_dir("window") / WINDOWS_ZARR)
        plan_pos, plan_yaw, cmd = group["plan_pos"][:], group["plan_yaw"][:], group["cmd"][:]
        speed = read_parquet(ctx.upstream_dir("window") / INDEX_FILE, ["mean_speed"]).column(0).to_numpy()
        filt = ctx.upstream_dir("filter")
        # filter's WINDOWS_FILE and CRITICAL_POINTS_FILE, spelled here: importing stages.filter loads torch into sample's workers
        slots = read_parquet(filt / "windows.parquet", ["window_id", "sample", "accepted"])
        first = slots.filter(slots.column("accepted")).group_by("window_id").aggregate([("sample", "min")])
        first = first.select(["window_id", "sample_min"]).rename_columns(["window_id", "sample"])
        accepted_ids = set(first.column("window_id").to_pylist())
        # A window's critical points are those of its first accepted draw: with filter.samples_per_window > 1
        # each draw is a whole answer of its own, and merging their points would make another one.
        points = read_parquet(filt / "critical_points.parquet").join(first, keys=["window_id", "sample"], join_type="inner")
        points = points.sort_by([("window_id", "ascending"), ("rank", "ascending")])
        pid = points.column("window_id").to_numpy()
        pxy = np.stack([points.column("x").to_numpy(), points.column("y").to_numpy()], axis=1)
        pt = points.column("t_crit_s").to_numpy()
        starts = np.searchsorted(pid, np.arange(len(plan_pos)), side="left")
        stops = np.searchsorted(pid, np.arange(len(plan_pos)), side="right")

        def window(w: int) -> WindowInput:
            a, b = starts[w], stops[w]
            return WindowInput(w, w in accepted_ids, pxy[a:b], pt[a:b], plan_pos[w].astype(np.float64),
                               plan_yaw[w].astype(np.float64), cmd[w].astype(np.float64), float(speed[w]))

        for index, a, b in spans:
            yield Task(index, tuple(window(w) for w in range(a, b)), config, parts)

    @staticmethod
    def _concatenate(parts: StorePath, n_tasks: int, final: list[StorePath]) -> None:
        """Stream the parts in task order into the three tables, renumbering candidate ids globally."""
        offsets = np.zeros(n_tasks + 1, np.int64)
        for t in range(n_tasks):
            with _part_path(parts, t, 0).open("rb") as f:
                offsets[t + 1] = offsets[t] + pq.read_metadata(f).num_rows

        def stream(table: int) -> Iterator[pa.Table]:
            for t in range(n_tasks):
                part = read_parquet(_part_path(parts, t, table))
                yield part.set_column(0, "candidate_id", pc.add(part.column(0), int(offsets[t]))) if table < 2 else part

        for table, (path, schema) in enumerate(zip(final, (SEQUENCES_SCHEMA, OBSTACLES_SCHEMA, WINDOWS_SCHEMA))):
            write_parquet_stream(stream(table), schema, path, ROW_GROUP_ROWS)

    @staticmethod
    def _summary(final: list[StorePath]) -> StageResult:
        sequences, windows = read_parquet(final[0]), read_parquet(final[2])
        kinds = sequences.column("kind").to_numpy(zero_copy_only=False)
        reasons = windows.column("reason").to_pylist()
        counts: dict[str, float] = {
            "critical_sequences": float((kinds == "critical").sum()),
            "open_space_sequences": float((kinds == "open_space").sum()),
            "windows_sampled": float((windows.column("critical_sequences").to_numpy() > 0).sum()),
        }
        for reason in sorted({r for r in reasons if r}):
            counts[f"windows_dropped.{reason}"] = float(reasons.count(reason))
        with final[1].open("rb") as f:
            rows = {"sequences": sequences.num_rows, "obstacles": pq.read_metadata(f).num_rows}
        return StageResult(rows=rows, counts=counts)


def _part_path(parts: StorePath, task: int, table: int) -> StorePath:
    return parts / f"task-{task:06d}-{table}.parquet"
