"""Stage ``sample``: S2 obstacle-trajectory samples g(K) per accepted window, plus the augmentations.

Outputs (all Parquet, in ``<run>/sample/``):

- ``sequences.parquet``: one row per candidate sequence (window x sample, and open-space ones).
- ``obstacles.parquet``: one row per obstacle of a sequence: its motion law (position ``x, y`` at
  time ``t0``, velocity, acceleration, jerk) and radius; ``render`` evaluates it at the scan steps.
- ``windows.parquet``: what happened to every window the filter evaluated (sequences made, or why
  it was dropped).

Work is split into tasks of ``windows_per_task`` windows; each task's worker writes its tables as
part files straight into the run store (a folder or URL), so a killed run resumes where it
stopped. The driver then streams the parts, in task order, into the three tables, in row groups of
``ROW_GROUP_ROWS`` rows (``render``'s tasks read only the groups of their sequences). A window's
draw d comes from ``SeedSequence(seed, (window_id, d))``: critical trajectories first, then the
random obstacles from the same generator (under ``validity = "public_batches"`` the critical ones
come from the window's generator, ``window_rng``). The result depends neither on workers, nor on
order, nor on the task split.

``selection = "random"`` makes draws 0 ... S2-1 the samples. ``selection = "coverage"`` runs two
passes before that: a pool pass (in tasks) draws ``pool_factor x S2`` candidates per window and
records the joint (r, theta, s, psi) bins of Table I's grid each valid one's critical obstacles hit
at the scan steps (a window is dropped, as with random, when one of draws 0 ... S2-1 fails); then
the driver walks the windows in window_id order and keeps, for each, the S2 candidates adding the
most bins the windows before it left uncovered (``kernels.coverage.guided``); the sample pass then
writes the kept draws, sample id = pick order. Both passes' results are resumable scratch files.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.dataset.format import CRITICAL, RANDOM
from lfhcp_data.kernels.coverage.bins import PAPER_BINS
from lfhcp_data.kernels.coverage.guided import BinSets, candidate_bins, greedy_choice
from lfhcp_data.kernels.scene import scan_poses, scan_steps
from lfhcp_data.kernels.trajectories import (
    CriticalFailure,
    CriticalSample,
    TrajectoryParams,
    goal_directions,
    is_open_space,
    odometry_times,
    sample_critical_batches,
    sample_critical_obstacles,
    sample_random_obstacles,
    sample_rng,
    window_rng,
)
from lfhcp_data.kernels.trajectories.random_obstacles import RandomSample
from lfhcp_data.layout import (
    CRITICAL_POINTS,
    FILTER,
    FILTER_DRAWS,
    SAMPLE,
    SAMPLE_OBSTACLES,
    SAMPLE_OUTCOMES,
    SAMPLE_SEQUENCES,
    WINDOW,
    WINDOW_ARRAYS,
    WINDOW_INDEX,
)
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.motion_tables import MOTION_FIELDS, OBSTACLES_SCHEMA, OUTCOMES_SCHEMA, SEQUENCES_SCHEMA
from lfhcp_data.stages.partitioned import Span, run_spans, spans
from lfhcp_data.store.arrays import open_group, read
from lfhcp_data.store.guard import BuildGuard
from lfhcp_data.store.location import StorePath, list_files, make_dirs
from lfhcp_data.store.tables import read_parquet, write_parquet, write_parquet_stream

if TYPE_CHECKING:
    from lfhcp_data.executors import Executor

ROW_GROUP_ROWS = 65_536  # rows per Parquet row group of the three tables
SCAN_STEPS = scan_steps()  # the plan steps the coverage of a candidate is scored at, as the rendered scans
SELECTION_FILE = "selection.parquet"  # scratch: the coverage-guided choice, window_id -> draws in pick order

POOL_SCHEMA = pa.schema(
    [
        pa.field("window_id", pa.int64(), nullable=False),
        pa.field("draw", pa.int32(), nullable=False),
        pa.field("bins", pa.list_(pa.int32()), nullable=False),  # sorted joint bins of Table I's grid
    ]
)
SELECTION_SCHEMA = pa.schema(
    [
        pa.field("window_id", pa.int64(), nullable=False),
        pa.field("sample_id", pa.int32(), nullable=False),
        pa.field("draw", pa.int32(), nullable=False),
    ]
)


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
    plan_vel: np.ndarray  # (233, 2) m/s, the recorded velocity (window frame)


@dataclass(frozen=True)
class Task:
    """Windows ``windows`` of task ``index``; ``sample_task`` writes its parts into ``parts`` while ``guard`` holds.

    draws: per window, the draws that become its samples in order (the coverage-guided choice);
    None, or None for a window, means draws 0 ... S2-1.
    """

    index: int
    windows: tuple[WindowInput, ...]
    config: SampleConfig
    parts: StorePath | None = None  # where sample_task writes this task's part files
    guard: BuildGuard | None = None  # the stage folder and fingerprint the task was started for
    draws: tuple[tuple[int, ...] | None, ...] | None = None


def sample_task(task: Task) -> int:
    """Sample one task's windows and write its three part files (atomically, each); returns the windows done.

    Before each part it checks its guard, so a task outliving a killed run never writes into the
    folder of a newer one."""
    parts, guard = _destination(task)
    for i, table in enumerate(sample_windows(task)):
        guard.check()
        write_parquet(table, _part_path(parts, task.index, i))
    return len(task.windows)


def pool_task(task: Task) -> int:
    """Draw one task's coverage-guided pools and write them as one part file (atomically); returns the windows done."""
    parts, guard = _destination(task)
    table = pool_windows(task)
    guard.check()
    write_parquet(table, _pool_path(parts, task.index))
    return len(task.windows)


def _destination(task: Task) -> tuple[StorePath, BuildGuard]:
    if task.parts is None or task.guard is None:
        raise ValueError(
            "a sample task needs Task.parts and Task.guard: the folder its part files go to and its build"
        )
    return task.parts, task.guard


def _critical_draws(
    w: WindowInput, draws: list[int], cfg: SampleConfig, params: TrajectoryParams, times: np.ndarray
) -> Iterator[tuple[int, np.random.Generator, CriticalSample | CriticalFailure]]:
    """For each draw d of window ``w``: (d, its generator, its critical trajectories or why none).

    Each generator is left where the critical draw ended, so the random obstacles drawn from it next
    are the same whichever draws are asked for. Under ``public_batches`` the critical trajectories of
    all samples come from one batch draw of the window."""
    if cfg.validity == "public_batches":
        batch = sample_critical_batches(
            window_rng(cfg.seed, w.window_id),
            w.critical_xy,
            w.t_crit_s,
            w.plan_pos,
            w.plan_yaw,
            times,
            cfg.samples_per_window,
            params,
            w.plan_vel,
        )
        for d in draws:
            yield (
                d,
                sample_rng(cfg.seed, w.window_id, d),
                batch if isinstance(batch, CriticalFailure) else batch[d],
            )
        return
    for d in draws:
        rng = sample_rng(cfg.seed, w.window_id, d)
        yield (
            d,
            rng,
            sample_critical_obstacles(
                rng, w.critical_xy, w.t_crit_s, w.plan_pos, w.plan_yaw, times, params, w.plan_vel
            ),
        )


def _extra_critical_sets(
    rng: np.random.Generator, w: WindowInput, n: int, params: TrajectoryParams, times: np.ndarray
) -> list[CriticalSample]:
    """``n`` more sets of trajectories through window ``w``'s critical points (``trajectories_per_point``
    - 1), drawn from ``rng`` after the sample's first; a set with no valid trajectory for some point
    is left out."""
    sets = []
    for _ in range(n):
        more = sample_critical_obstacles(
            rng, w.critical_xy, w.t_crit_s, w.plan_pos, w.plan_yaw, times, params, w.plan_vel
        )
        if not isinstance(more, CriticalFailure):
            sets.append(more)
    return sets


def sample_windows(task: Task) -> tuple[pa.Table, pa.Table, pa.Table]:
    """Sequences, obstacles and window outcomes of one task (candidate ids local to the task)."""
    cfg, params, times = task.config, task.config.trajectory_params(), odometry_times()
    seqs: list[tuple] = []
    obstacles: list[np.ndarray] = []
    outcomes: list[tuple] = []
    chosen = task.draws or (None,) * len(task.windows)
    for w, draws in zip(task.windows, chosen):
        made: list[tuple[tuple, np.ndarray]] = []
        reason = None
        if w.accepted and len(w.critical_xy):
            order = list(range(cfg.samples_per_window)) if draws is None else list(draws)
            for sample_id, (draw, rng, crit) in enumerate(_critical_draws(w, order, cfg, params, times)):
                if isinstance(crit, CriticalFailure):
                    made, reason = [], crit.reason
                    break
                sets = [crit, *_extra_critical_sets(rng, w, cfg.trajectories_per_point - 1, params, times)]
                parts = [
                    _motion_rows(
                        CRITICAL,
                        w.critical_xy,
                        w.t_crit_s,
                        _polar(c.speed, c.heading),
                        c.acceleration,
                        c.jerk,
                        cfg.radius,
                    )
                    for c in sets
                ]
                n_random = 0
                if cfg.random_obstacles and cfg.random_count_max > 0:
                    rand = sample_random_obstacles(
                        rng,
                        None,
                        w.plan_pos,
                        w.plan_yaw,
                        times,
                        params,
                        existing=np.concatenate([c.positions for c in sets]),
                        plan_vel=w.plan_vel,
                    )
                    n_random = rand.count
                    parts.append(random_rows(rand, times, cfg.radius))
                made.append(
                    (
                        (w.window_id, sample_id, draw, "critical", len(sets) * len(w.critical_xy), n_random),
                        np.concatenate(parts),
                    )
                )
        elif w.accepted:
            reason = "no_critical_points"
        else:
            reason = "not_accepted_by_filter"
        n_open = 0
        if cfg.open_space:
            goal = goal_directions(w.plan_pos, w.plan_yaw)
            if is_open_space(w.mean_speed, w.cmd, goal, params):
                made.append(((w.window_id, 0, 0, "open_space", 0, 0), np.zeros((0, 3 + len(MOTION_FIELDS)))))
                n_open = 1
        for meta, drawn_rows in made:
            candidate = len(seqs)
            seqs.append(meta)
            if len(drawn_rows):
                rows = drawn_rows.copy()
                rows[:, 0] = candidate
                rows[:, 1] = np.arange(len(rows))
                obstacles.append(rows)
        outcomes.append((w.window_id, len(made) - n_open, n_open, reason))
    return _tables(seqs, obstacles, outcomes)


def pool_windows(task: Task) -> pa.Table:
    """The coverage-guided pools of one task's windows: one row per valid draw (POOL_SCHEMA).

    Draws 0 ... pool_factor x S2 - 1 per accepted window with critical points; a window one of whose
    draws 0 ... S2-1 fails has no rows (sampling it drops it, as with random), a failing later draw
    is left out. bins: the Table I joint bins the draw's critical obstacles hit at the scan steps."""
    cfg, params, times = task.config, task.config.trajectory_params(), odometry_times()
    s2 = cfg.samples_per_window
    window_ids: list[np.ndarray] = []
    draw_ids: list[np.ndarray] = []
    bin_sets: list[BinSets] = []
    for w in task.windows:
        if not (w.accepted and len(w.critical_xy)):
            continue
        valid: list[tuple[int, CriticalSample]] = []
        for draw, _, crit in _critical_draws(w, list(range(cfg.pool_factor * s2)), cfg, params, times):
            if isinstance(crit, CriticalSample):
                valid.append((draw, crit))
            elif draw < s2:
                valid = []
                break
        if not valid:
            continue
        positions = np.stack([c.positions[:, SCAN_STEPS] for _, c in valid])
        velocities = np.stack([c.velocities[:, SCAN_STEPS] for _, c in valid])
        bin_sets.append(
            candidate_bins(
                scan_poses(w.plan_pos, w.plan_yaw, SCAN_STEPS), positions, velocities, cfg.radius, PAPER_BINS
            )
        )
        window_ids.append(np.full(len(valid), w.window_id, np.int64))
        draw_ids.append(np.array([d for d, _ in valid], np.int32))
    offsets, values = [np.zeros(1, np.int64)], []
    for sets in bin_sets:
        offsets.append(sets.offsets[1:] + offsets[-1][-1])
        values.append(sets.values)
    bins = pa.ListArray.from_arrays(
        pa.array(np.concatenate(offsets).astype(np.int32)),
        pa.array(np.concatenate(values) if values else np.zeros(0, np.int32), pa.int32()),
    )
    return pa.Table.from_arrays(
        [
            pa.array(np.concatenate(window_ids) if window_ids else np.zeros(0, np.int64)),
            pa.array(np.concatenate(draw_ids) if draw_ids else np.zeros(0, np.int32)),
            bins,
        ],
        schema=POOL_SCHEMA,
    )


def choose_draws(pool: pa.Table, samples_per_window: int) -> pa.Table:
    """The coverage-guided choice (SELECTION_SCHEMA) from the pools of every window (POOL_SCHEMA rows).

    Windows in ascending window_id order, each keeping ``samples_per_window`` of its draws by
    ``greedy_choice`` against the Table I bins the windows before it cover, then adding its own.
    The table's schema metadata ``curves`` holds ``selection_curves`` of the pool and the choice."""
    pool = pool.sort_by([("window_id", "ascending"), ("draw", "ascending")])
    window_id, draw = pool.column("window_id").to_numpy(), pool.column("draw").to_numpy()
    bins = pool.column("bins").combine_chunks()
    offsets = bins.offsets.to_numpy().astype(np.int64)
    offsets, values = offsets - offsets[0], bins.flatten().to_numpy()
    n_bins = int(np.prod([b.n_bins for b in PAPER_BINS]))
    covered = np.zeros(n_bins, dtype=bool)
    ids, starts = np.unique(window_id, return_index=True)
    stops = np.append(starts[1:], len(window_id))
    chosen: list[np.ndarray] = []
    rank = np.full(len(draw), -1, np.int64)  # each pool row's place in its window's choice, -1 if not chosen
    for a, b in zip(starts, stops):
        sets = BinSets(offsets[a : b + 1] - offsets[a], values[offsets[a] : offsets[b]])
        pick = greedy_choice(sets, covered, samples_per_window)
        covered[sets.union(pick)] = True
        chosen.append(draw[a:b][pick])
        rank[a + pick] = np.arange(samples_per_window)
    n = samples_per_window
    owner = np.repeat(np.arange(len(draw)), np.diff(offsets))
    curves = selection_curves(values, draw[owner], rank[owner], n, n_bins)
    return pa.Table.from_pydict(
        {
            "window_id": np.repeat(ids, n),
            "sample_id": np.tile(np.arange(n, dtype=np.int32), len(ids)),
            "draw": np.concatenate(chosen).astype(np.int32) if chosen else np.zeros(0, np.int32),
        },
        schema=SELECTION_SCHEMA.with_metadata({"curves": json.dumps(curves)}),
    )


def selection_curves(
    values: np.ndarray, draw: np.ndarray, rank: np.ndarray, samples_per_window: int, n_bins: int
) -> dict[str, list[list[float]]]:
    """DCS (percent of Table I's joint bins) against S of the pooled candidates, before render.

    values (k,) int32: joint bins hit, each by one candidate of draw (k,) and rank (k,) in its window's
    choice (-1: not chosen). "random": draws below S (the random selection's samples); "coverage":
    the first S picks of the choice. S runs over 1, 2, 5, 10, 20, 50 below S2, then S2."""
    counts = [s for s in (1, 2, 5, 10, 20, 50) if s < samples_per_window] + [samples_per_window]
    out = {}
    for name, order in (
        ("random", draw.astype(np.int64)),
        ("coverage", np.where(rank >= 0, rank, np.iinfo(np.int64).max)),
    ):
        first = np.full(n_bins, np.iinfo(np.int64).max)
        np.minimum.at(first, values, order)
        out[name] = [[s, 100.0 * int((first < s).sum()) / n_bins] for s in counts]
    return out


def _polar(speed: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Velocity vectors (k, 2) m/s of speeds (k,) and headings (k,) rad."""
    return np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=-1)


def random_rows(rand: RandomSample, times: np.ndarray, radius: float) -> np.ndarray:
    """(k, 13) rows of k random obstacles (``sample_random_obstacles``' draw): constant velocity from
    their first position at the first of ``times`` (s)."""
    still = np.zeros((rand.count, 2))
    velocity = _polar(rand.speed, rand.heading)
    return _motion_rows(
        RANDOM, rand.positions[:, 0], times[:1].repeat(rand.count), velocity, still, still, radius
    )


def _motion_rows(kind: int, origin, t0, velocity, acceleration, jerk, radius: float) -> np.ndarray:
    """(k, 13) rows: candidate (filled later), slot (filled later), kind, then MOTION_FIELDS."""
    k = len(origin)
    return np.column_stack(
        [
            np.zeros(k),
            np.zeros(k),
            np.full(k, kind),
            origin,
            t0,
            velocity,
            acceleration,
            jerk,
            np.full(k, radius),
        ]
    )


def _tables(
    seqs: list[tuple], obstacles: list[np.ndarray], outcomes: list[tuple]
) -> tuple[pa.Table, pa.Table, pa.Table]:
    cols: list[tuple] = list(zip(*seqs)) if seqs else [()] * 6
    sequences = pa.Table.from_pydict(
        {
            "candidate_id": np.arange(len(seqs), dtype=np.int64),
            "window_id": np.asarray(cols[0], np.int64),
            "sample_id": np.asarray(cols[1], np.int32),
            "draw": np.asarray(cols[2], np.int32),
            "kind": pa.array(cols[3], pa.string()),
            "n_critical": np.asarray(cols[4], np.int16),
            "n_random": np.asarray(cols[5], np.int16),
        },
        schema=SEQUENCES_SCHEMA,
    )
    rows = np.concatenate(obstacles) if obstacles else np.zeros((0, 3 + len(MOTION_FIELDS)))
    obstacle_table = pa.Table.from_pydict(
        {
            "candidate_id": rows[:, 0].astype(np.int64),
            "slot": rows[:, 1].astype(np.int16),
            "kind": rows[:, 2].astype(np.int8),
            **{name: rows[:, 3 + i] for i, name in enumerate(MOTION_FIELDS)},
        },
        schema=OBSTACLES_SCHEMA,
    )
    ocols: list[tuple] = list(zip(*outcomes)) if outcomes else [()] * 4
    windows = pa.Table.from_pydict(
        {
            "window_id": np.asarray(ocols[0], np.int64),
            "critical_sequences": np.asarray(ocols[1], np.int32),
            "open_space_sequences": np.asarray(ocols[2], np.int32),
            "reason": pa.array(ocols[3], pa.string()),
        },
        schema=OUTCOMES_SCHEMA,
    )
    return sequences, obstacle_table, windows


class SampleStage(Stage[SampleConfig]):
    """Accepted windows and their critical points -> obstacle motion laws for every sequence."""

    name = SAMPLE
    upstream = (WINDOW, FILTER)
    uses = frozenset({"workers"})

    def run(self, ctx: StageContext[SampleConfig]) -> StageResult:
        config = ctx.config
        final = [ctx.out / name for name in (SAMPLE_SEQUENCES, SAMPLE_OBSTACLES, SAMPLE_OUTCOMES)]
        if not all(p.is_file() for p in final):
            parts = ctx.scratch
            make_dirs(parts)
            inputs = SampleInputs.read(ctx.upstream_dir(WINDOW), ctx.upstream_dir(FILTER))
            windows = spans(len(inputs.evaluated), config.windows_per_task)
            listed = set(list_files(parts))  # one listing, not a request per task on a URL store
            with ctx.options.open_executor() as executor:
                draws = (
                    self._choose(ctx, inputs, windows, listed, executor)
                    if config.selection == "coverage"
                    else {}
                )
                run_spans(
                    executor,
                    ctx.options.console,
                    "sample",
                    "windows",
                    windows,
                    lambda span: inputs.task(ctx, span, draws),
                    sample_task,
                    done=lambda span: _part_path(parts, span.index, 2).name in listed,
                )
            self._concatenate(parts, len(windows), final)
        # the scratch folder (and the choice in it) lasts until the stage commits, even past a kill after the tables
        curves = (
            json.loads(read_parquet(ctx.scratch / SELECTION_FILE).schema.metadata[b"curves"])
            if config.selection == "coverage"
            else None
        )
        return self._summary(final, curves)

    @staticmethod
    def _choose(
        ctx: StageContext[SampleConfig],
        inputs: SampleInputs,
        windows: list[Span],
        listed: set[str],
        executor: Executor,
    ) -> dict[int, tuple[int, ...]]:
        """The coverage-guided draws of every window: the pool pass (tasks), then the choice (here), both resumable."""
        parts, config = ctx.scratch, ctx.config
        if SELECTION_FILE not in listed:
            run_spans(
                executor,
                ctx.options.console,
                "sample pools",
                "windows",
                windows,
                lambda span: inputs.task(ctx, span, {}),
                pool_task,
                done=lambda span: _pool_path(parts, span.index).name in listed,
            )
            pools = [read_parquet(_pool_path(parts, span.index)) for span in windows]
            pool = pa.concat_tables(pools) if pools else POOL_SCHEMA.empty_table()
            ctx.guard.check()
            write_parquet(choose_draws(pool, config.samples_per_window), parts / SELECTION_FILE)
        selection = read_parquet(parts / SELECTION_FILE)
        window_id, draw = selection.column("window_id").to_numpy(), selection.column("draw").to_numpy()
        s2 = config.samples_per_window
        return {
            int(window_id[a]): tuple(int(d) for d in draw[a : a + s2]) for a in range(0, len(window_id), s2)
        }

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
                yield (
                    part.set_column(0, "candidate_id", pc.add(part.column(0), int(offsets[t])))
                    if table < 2
                    else part
                )

        for table, (path, schema) in enumerate(
            zip(final, (SEQUENCES_SCHEMA, OBSTACLES_SCHEMA, OUTCOMES_SCHEMA))
        ):
            write_parquet_stream(stream(table), schema, path, ROW_GROUP_ROWS)

    @staticmethod
    def _summary(final: list[StorePath], curves: dict[str, list[list[float]]] | None) -> StageResult:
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
        return StageResult(
            rows=rows, counts=counts, extra={"selection_curves": curves} if curves is not None else {}
        )


@dataclass(frozen=True)
class SampleInputs:
    """What the tasks are built from: the windows the filter evaluated (E,) int64 ascending, every
    window's plan, and the critical points of each accepted window's first accepted draw."""

    evaluated: np.ndarray
    accepted: frozenset[int]
    plans: dict[
        str, np.ndarray
    ]  # plan_pos, plan_vel (W, 233, 2), plan_yaw (W, 233), cmd (W, 233, 2), mean_speed (W,)
    points: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray
    ]  # xy (P, 2), t_crit_s (P,), starts (W,), stops (W,)

    @classmethod
    def read(cls, window_dir: StorePath, filt: StorePath) -> SampleInputs:
        """The inputs from a run's window and filter stage folders."""
        group = open_group(window_dir / WINDOW_ARRAYS)
        plans = {name: read(group, name) for name in ("plan_pos", "plan_vel", "plan_yaw", "cmd")}
        plans["mean_speed"] = read_parquet(window_dir / WINDOW_INDEX, ["mean_speed"]).column(0).to_numpy()
        slots = read_parquet(filt / FILTER_DRAWS, ["window_id", "sample", "accepted"])
        evaluated = np.unique(slots.column("window_id").to_numpy())
        first = slots.filter(slots.column("accepted")).group_by("window_id").aggregate([("sample", "min")])
        first = first.select(["window_id", "sample_min"]).rename_columns(["window_id", "sample"])
        # A window's critical points are those of its first accepted draw: with filter.draws_per_window > 1
        # each draw is a whole answer of its own, and merging their points would make another one.
        points = read_parquet(filt / CRITICAL_POINTS).join(
            first, keys=["window_id", "sample"], join_type="inner"
        )
        points = points.sort_by([("window_id", "ascending"), ("rank", "ascending")])
        pid = points.column("window_id").to_numpy()
        every = np.arange(len(plans["plan_pos"]))
        located = (
            np.stack([points.column("x").to_numpy(), points.column("y").to_numpy()], axis=1),
            points.column("t_crit_s").to_numpy(),
            np.searchsorted(pid, every, side="left"),
            np.searchsorted(pid, every, side="right"),
        )
        return cls(evaluated, frozenset(first.column("window_id").to_pylist()), plans, located)

    def window(self, w: int) -> WindowInput:
        """Window ``w`` as a task sees it."""
        xy, t_crit, starts, stops = self.points
        a, b = starts[w], stops[w]
        p = self.plans
        return WindowInput(
            w,
            w in self.accepted,
            xy[a:b],
            t_crit[a:b],
            p["plan_pos"][w].astype(np.float64),
            p["plan_yaw"][w].astype(np.float64),
            p["cmd"][w].astype(np.float64),
            float(p["mean_speed"][w]),
            p["plan_vel"][w].astype(np.float64),
        )

    def task(self, ctx: StageContext[SampleConfig], span: Span, draws: dict[int, tuple[int, ...]]) -> Task:
        """The task of the evaluated windows ``span`` covers; ``draws`` maps a window to its chosen draws
        (coverage-guided; empty: draws 0 ... S2-1)."""
        ids = self.evaluated[span.start : span.stop].tolist()
        return Task(
            span.index,
            tuple(self.window(w) for w in ids),
            ctx.config,
            ctx.scratch,
            ctx.guard,
            tuple(draws.get(w) for w in ids) if draws else None,
        )


def _part_path(parts: StorePath, task: int, table: int) -> StorePath:
    return parts / f"task-{task:06d}-{table}.parquet"


def _pool_path(parts: StorePath, task: int) -> StorePath:
    return parts / f"pool-{task:06d}.parquet"
