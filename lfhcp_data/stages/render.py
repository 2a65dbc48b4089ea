"""Stage ``render``: LiDAR scans along every plan, written as dataset format v1 (docs/method.md section 9).

1. Screen: drop critical sequences whose scans would all be max range (they teach nothing);
   open-space sequences are kept. Tasks of ``rows_per_shard`` candidates each evaluate their
   obstacles at the 47 scan steps and render only the doubtful ones. This fixes the layout
   (sequence ids, shards) before any shard is written, so a resumed run, which screens again (the
   same answer: it is deterministic), writes exactly the missing shards.
2. Render each missing shard in a task (exact ray-circle intersection, culled by angular extent)
   and write it kill-safely with :mod:`lfhcp_data.dataset.writer`.
3. Write ``samples.parquet`` and then ``manifest.parquet`` last.

Tasks carry candidate ids, not arrays: each worker reads its own sequences' motion laws (only the
Parquet row groups that hold them) and plans from the run store, a folder or URL every worker
reaches, and writes its shard there; the driver holds one row per sequence and the results.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pyarrow as pa

from lfhcp_data.config.render import RenderConfig
from lfhcp_data.dataset.files import FileRow
from lfhcp_data.dataset.format import MAX_RANGE_MM, SAMPLES_SCHEMA, STEPS
from lfhcp_data.dataset.writer import (
    create_dataset,
    missing_shards,
    write_file_manifest,
    write_samples,
    write_shard,
)
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.raycast import render_scans_mm
from lfhcp_data.kernels.scene import goal_vectors, obstacle_states, scan_poses, scan_steps, surely_seen
from lfhcp_data.kernels.sensor import FOV_DEG, MAX_RANGE, N_BEAMS
from lfhcp_data.layout import (
    DATASET_ZARR,
    RENDER,
    SAMPLE,
    SAMPLE_OBSTACLES,
    SAMPLE_SEQUENCES,
    SAMPLES_FILE,
    WINDOW,
    WINDOW_ARRAYS,
    WINDOW_INDEX,
)
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.motion_tables import MOTION_FIELDS
from lfhcp_data.stages.partitioned import Span, run_spans, spans
from lfhcp_data.store.arrays import array, open_group
from lfhcp_data.store.atomic import clean_temporaries
from lfhcp_data.store.guard import BuildGuard
from lfhcp_data.store.location import StorePath
from lfhcp_data.store.tables import read_parquet, read_parquet_range

STEPS_AT = scan_steps()  # plan steps 0, 5, ..., 230
if len(STEPS_AT) != STEPS:
    raise RuntimeError("scan steps disagree with dataset format v1")


@dataclass(frozen=True)
class Scenes:
    """Everything needed to render a block of m sequences; obstacle slots padded with NaN.

    poses (m, 47, 3); goal (m, 47, 2); cmd (m, 47, 2); motion (m, K, 10) MOTION_FIELDS;
    kind (m, K) int8.
    """

    poses: np.ndarray
    goal: np.ndarray
    cmd: np.ndarray
    motion: np.ndarray
    kind: np.ndarray

    def take(self, rows: np.ndarray) -> Scenes:
        return Scenes(self.poses[rows], self.goal[rows], self.cmd[rows], self.motion[rows], self.kind[rows])

    @cached_property
    def obstacle_tracks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centres and velocities (m, K, 47, 2) at the scan steps, and radii (m, K); NaN when empty.

        Computed once per block: the renderer and the shard writer both need them."""
        f = {name: self.motion[..., i] for i, name in enumerate(MOTION_FIELDS)}
        xy, v, a, j = (np.stack([f[p + "x"], f[p + "y"]], axis=-1) for p in ("", "v", "a", "j"))
        pos, vel = obstacle_states(xy, f["t0"], v, a, j, STEPS_AT)
        return pos, vel, f["radius"]


def scans_of(scenes: Scenes) -> np.ndarray:
    """LiDAR ranges (m, 47, 720) uint16 mm of a block of sequences."""
    pos, _, radius = scenes.obstacle_tracks
    m, k = radius.shape
    if m == 0:
        return np.zeros((0, STEPS, N_BEAMS), np.uint16)
    centres = pos.transpose(0, 2, 1, 3).reshape(m * STEPS, k, 2)
    radii = np.repeat(radius, STEPS, axis=0)  # empty slots' NaN radii are never read
    scans = render_scans_mm(
        scenes.poses.reshape(m * STEPS, 3),
        centres,
        radii,
        n_beams=N_BEAMS,
        fov_deg=FOV_DEG,
        max_range=MAX_RANGE,
    )
    return scans.reshape(m, STEPS, N_BEAMS)


def has_return(scenes: Scenes, block: int = 2048) -> np.ndarray:
    """(m,) bool: some beam of some scan reads below max range. Renders only the doubtful sequences.

    Works through ``block`` sequences at a time so memory stays bounded on paper-size datasets.
    """
    seen = np.zeros(len(scenes.poses), bool)
    for a in range(0, len(seen), block):
        part = scenes.take(np.arange(a, min(a + block, len(seen))))
        pos, _, radius = part.obstacle_tracks
        sure = surely_seen(
            part.poses, pos, radius, FOV_DEG, MAX_RANGE, n_beams=N_BEAMS
        )  # NaN (empty) slots are never seen
        doubtful = np.flatnonzero(~sure & (part.kind != 0).any(axis=1))
        if len(doubtful):
            sure[doubtful] = (scans_of(part.take(doubtful)) < MAX_RANGE_MM).any(axis=(1, 2))
        seen[a : a + len(sure)] = sure
    return seen


@dataclass(frozen=True)
class SceneSource:
    """Where a task reads its sequences from: the sample and window stage folders (paths or URLs)."""

    sample_dir: StorePath
    window_dir: StorePath
    k_slots: int

    def scenes(self, candidate_ids: np.ndarray, window_ids: np.ndarray) -> Scenes:
        """The padded scenes of the candidates (m,) int64, sorted, of windows (m,) int64."""
        m, k = len(candidate_ids), self.k_slots
        motion = np.full((m, k, len(MOTION_FIELDS)), np.nan)
        kind = np.zeros((m, k), np.int8)
        if m == 0:
            empty = np.zeros((0, STEPS, 2))
            return Scenes(np.zeros((0, STEPS, 3)), empty, empty.astype(np.float32), motion, kind)
        obstacles = read_parquet_range(
            self.sample_dir / SAMPLE_OBSTACLES, "candidate_id", int(candidate_ids[0]), int(candidate_ids[-1])
        )
        owner = obstacles.column("candidate_id").to_numpy()
        rows = np.searchsorted(candidate_ids, owner)
        mine = candidate_ids[np.minimum(rows, m - 1)] == owner
        slots = obstacles.column("slot").to_numpy().astype(np.int64)[mine]
        motion[rows[mine], slots] = np.stack(
            [obstacles.column(name).to_numpy()[mine] for name in MOTION_FIELDS], axis=-1
        )
        kind[rows[mine], slots] = obstacles.column("kind").to_numpy()[mine]

        group = open_group(self.window_dir / WINDOW_ARRAYS)
        used, inverse = np.unique(window_ids, return_inverse=True)
        plan_pos = np.asarray(array(group, "plan_pos").get_orthogonal_selection((used,)), np.float64)[inverse]
        plan_yaw = np.asarray(array(group, "plan_yaw").get_orthogonal_selection((used,)), np.float64)[inverse]
        cmd = np.asarray(array(group, "cmd").get_orthogonal_selection((used, STEPS_AT)), np.float32)[inverse]
        return Scenes(
            scan_poses(plan_pos, plan_yaw, STEPS_AT),
            goal_vectors(plan_pos, plan_yaw, STEPS_AT),
            cmd,
            motion,
            kind,
        )


@dataclass(frozen=True)
class ScreenTask:
    """Screen candidates ``[start, start + len(window_ids))`` of windows ``window_ids``."""

    source: SceneSource
    start: int
    window_ids: np.ndarray


def screen(task: ScreenTask) -> np.ndarray:
    """(m,) bool: which of the task's candidates have some LiDAR return (see :func:`has_return`)."""
    ids = np.arange(task.start, task.start + len(task.window_ids), dtype=np.int64)
    return has_return(task.source.scenes(ids, task.window_ids))


@dataclass(frozen=True)
class ShardTask:
    """Render shard ``index`` of the dataset at ``zarr_path``: the kept candidates ``candidate_ids`` (sorted)."""

    zarr_path: StorePath
    index: int
    source: SceneSource
    candidate_ids: np.ndarray
    window_ids: np.ndarray
    guard: BuildGuard  # the stage folder and fingerprint the task was started for


def render_shard(task: ShardTask) -> list[FileRow]:
    """Read, render and write one shard; returns the manifest rows of the files it wrote."""
    scenes = task.source.scenes(task.candidate_ids, task.window_ids)
    pos, vel, radius = scenes.obstacle_tracks
    return write_shard(
        task.zarr_path,
        task.index,
        guard=task.guard.check,
        arrays={
            "scans": scans_of(scenes),
            "pose": scenes.poses,
            "cmd": scenes.cmd,
            "goal": scenes.goal,
            "obstacles": pos,
            "obstacle_velocity": vel,
            "obstacle_kind": scenes.kind,
            "obstacle_radius": radius,
        },
    )


class RenderStage(Stage[RenderConfig]):
    """Obstacle motion laws and plans -> ``dataset.zarr``, ``samples.parquet``, ``manifest.parquet``."""

    name = RENDER
    upstream = (WINDOW, SAMPLE)
    uses = frozenset({"workers"})

    def run(self, ctx: StageContext[RenderConfig]) -> StageResult:
        config = ctx.config
        console, start = ctx.options.console, time.perf_counter()
        candidates = self._candidates(ctx, config)
        source = SceneSource(ctx.upstream_dir(SAMPLE), ctx.upstream_dir(WINDOW), config.obstacle_slots)
        window_ids = candidates.column("window_id").to_numpy()
        visible = np.zeros(len(candidates), bool)
        with ctx.options.open_executor() as executor:

            def screened(span: Span, seen: np.ndarray) -> None:
                visible[span.start : span.stop] = seen

            run_spans(
                executor,
                console,
                "render: screen",
                "sequences",
                spans(len(candidates), config.rows_per_shard),
                lambda span: ScreenTask(source, span.start, window_ids[span.start : span.stop]),
                screen,
                on_result=screened,
            )
            keep = np.flatnonzero(
                visible | (candidates.column("kind").to_numpy(zero_copy_only=False) == "open_space")
            )
            kept, n = candidates.take(pa.array(keep)), len(keep)

            zarr_path = ctx.out / DATASET_ZARR  # absolute, or a URL (RunDir): workers elsewhere write to it
            layout = create_dataset(
                zarr_path,
                n,
                config.obstacle_slots,
                config.rows_per_chunk,
                config.rows_per_shard,
                attributes={
                    "lidar": {
                        "beams": N_BEAMS,
                        "fov_deg": FOV_DEG,
                        "max_range_m": MAX_RANGE,
                        "scan_steps": STEPS_AT.tolist(),
                    }
                },
            )
            missing = set(missing_shards(zarr_path))

            def shard(span: Span) -> ShardTask:
                rows = keep[span.start : span.stop]
                return ShardTask(
                    zarr_path, span.index, source, rows.astype(np.int64), window_ids[rows], ctx.guard
                )

            written: list[FileRow] = []  # every shard file this run wrote, hashed by its writer
            rendered, t0 = [0], time.perf_counter()

            def finished(span: Span, rows: list[FileRow]) -> str:
                written.extend(rows)
                rendered[0] += span.size * STEPS
                return f"{rendered[0] / max(time.perf_counter() - t0, 1e-9):,.0f} scans/s"

            shards = [Span(i, *layout.shard_rows(i)) for i in range(layout.n_shards)]
            run_spans(
                executor,
                console,
                "render",
                "sequences",
                shards,
                shard,
                render_shard,
                done=lambda span: span.index not in missing,
                on_result=finished,
            )
        clean_temporaries(
            ctx.out
        )  # what attempts on workers that died left behind (their tasks ran again elsewhere)

        seed = ctx.upstream[SAMPLE].config["seed"]
        samples = pa.Table.from_pydict(
            {
                "sequence_id": np.arange(n, dtype=np.int64),
                "window_id": kept.column("window_id"),
                "sample_id": kept.column("sample_id"),
                "kind": kept.column("kind"),
                "n_critical": kept.column("n_critical").cast(pa.int32()),
                "n_random": kept.column("n_random").cast(pa.int32()),
                "seed": pa.array(np.full(n, seed, np.uint64)),
                "recording": kept.column("recording"),
                "base_step": kept.column("base_step"),
            },
            schema=SAMPLES_SCHEMA,
        )
        write_samples(ctx.out / SAMPLES_FILE, samples)
        manifest = write_file_manifest(ctx.out, known=written)

        sizes = dict(zip(manifest.column("path").to_pylist(), manifest.column("bytes").to_pylist()))
        stored = sum(size for rel, size in sizes.items() if rel.startswith(f"{DATASET_ZARR}/"))
        scans_stored = sum(size for rel, size in sizes.items() if rel.startswith(f"{DATASET_ZARR}/scans/"))
        raw = n * STEPS * N_BEAMS * 2
        kinds = kept.column("kind").to_numpy(zero_copy_only=False)
        dropped = int(len(candidates) - n)
        wall = time.perf_counter() - start
        console.print(
            f"render: {n:,} sequences, {n * STEPS:,} scans, {stored / 1e6:,.1f} MB on disk, "
            f"scans compressed {raw / max(scans_stored, 1):.1f}x, {dropped:,} all-max-range sequences dropped, {wall:.1f} s"
        )
        return StageResult(
            rows={"sequences": n, "scans": n * STEPS},
            counts={
                "critical_sequences": float((kinds == "critical").sum()),
                "open_space_sequences": float((kinds == "open_space").sum()),
                "dropped.all_max_range": float(dropped),
                "bytes_on_disk": float(stored),
                "scans_compression_ratio": raw / max(scans_stored, 1),
                "shards": float(layout.n_shards),
            },
            hashed={row.path: row for row in written},
        )

    def _candidates(self, ctx: StageContext[RenderConfig], config: RenderConfig) -> pa.Table:
        """The candidate sequences, with their recording and base_step; refuses more obstacles than slots."""
        sample_dir, window_dir = ctx.upstream_dir(SAMPLE), ctx.upstream_dir(WINDOW)
        candidates = read_parquet(sample_dir / SAMPLE_SEQUENCES)
        slots = read_parquet(sample_dir / SAMPLE_OBSTACLES, ["slot"]).column(0).to_numpy()
        k = config.obstacle_slots
        if len(slots) and slots.max() >= k:
            raise InputError(
                str(sample_dir / SAMPLE_OBSTACLES),
                "slot",
                f"a sequence has {slots.max() + 1} obstacles but render.obstacle_slots is {k}",
                f"raise render.obstacle_slots to at least {slots.max() + 1}",
            )
        if not np.array_equal(candidates.column("candidate_id").to_numpy(), np.arange(len(candidates))):
            raise InputError(
                str(sample_dir / SAMPLE_SEQUENCES),
                "candidate_id",
                "not 0 .. n-1 in order",
                "re-run stage sample",
            )
        index = read_parquet(window_dir / WINDOW_INDEX, ["recording", "base_step"])
        window_id = pa.array(candidates.column("window_id").to_numpy())
        candidates = candidates.append_column("recording", index.column("recording").take(window_id))
        return candidates.append_column("base_step", index.column("base_step").take(window_id))
