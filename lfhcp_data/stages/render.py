"""Stage ``render``: LiDAR scans along every plan, written as dataset format v1 (METHOD.md section 9).

1. Evaluate every candidate sequence's obstacles at the 47 scan steps and drop critical sequences
   whose scans would be all max range (they teach nothing); open-space sequences are kept. This is
   decided before any shard is written, so the layout (sequence ids, shards) is fixed and a resumed
   run writes exactly the missing shards.
2. Render each missing shard in a worker (exact ray-circle intersection, culled by angular extent)
   and write it kill-safely with :mod:`lfhcp_data.dataset.writer`.
3. Write ``samples.parquet`` and then ``manifest.parquet`` last.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..config.render import RenderConfig
from ..dataset.format import DATASET_ZARR, MAX_RANGE_MM, SAMPLES_SCHEMA, STEPS
from ..dataset.writer import create_dataset, missing_shards, write_file_manifest, write_samples, write_shard
from ..errors import InputError
from ..kernels.raycast import FOV_DEG, MAX_RANGE, N_BEAMS, quantise_mm, render_scans
from ..kernels.scene import goal_vectors, obstacle_states, scan_poses, scan_steps, surely_seen
from ..progress import progress_bar
from ..store.arrays import open_group
from ..store.atomic import clean_temporaries
from ..store.tables import read_parquet
from .base import Stage, StageContext, StageResult
from .sample import MOTION_FIELDS, OBSTACLES_FILE, SEQUENCES_FILE
from .window import INDEX_FILE, WINDOWS_ZARR

SAMPLES_FILE = "samples.parquet"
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

    def obstacle_tracks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centres and velocities (m, K, 47, 2) at the scan steps, and radii (m, K); NaN when empty."""
        f = {name: self.motion[..., i] for i, name in enumerate(MOTION_FIELDS)}
        xy, v, a, j = (np.stack([f[p + "x"], f[p + "y"]], axis=-1) for p in ("", "v", "a", "j"))
        pos, vel = obstacle_states(xy, f["t0"], v, a, j, STEPS_AT)
        return pos, vel, f["radius"]


def scans_of(scenes: Scenes) -> np.ndarray:
    """LiDAR ranges (m, 47, 720) uint16 mm of a block of sequences."""
    pos, _, radius = scenes.obstacle_tracks()
    m, k = radius.shape
    if m == 0:
        return np.zeros((0, STEPS, N_BEAMS), np.uint16)
    centres = pos.transpose(0, 2, 1, 3).reshape(m * STEPS, k, 2)
    radii = np.repeat(np.nan_to_num(radius, nan=1.0), STEPS, axis=0)
    ranges = render_scans(scenes.poses.reshape(m * STEPS, 3), centres, radii, n_beams=N_BEAMS, fov_deg=FOV_DEG, max_range=MAX_RANGE)
    return quantise_mm(ranges, MAX_RANGE).reshape(m, STEPS, N_BEAMS)


def has_return(scenes: Scenes, block: int = 2048) -> np.ndarray:
    """(m,) bool: some beam of some scan reads below max range. Renders only the doubtful sequences.

    Works through ``block`` sequences at a time so memory stays bounded on paper-size datasets.
    """
    seen = np.zeros(len(scenes.poses), bool)
    for a in range(0, len(seen), block):
        part = scenes.take(np.arange(a, min(a + block, len(seen))))
        pos, _, radius = part.obstacle_tracks()
        sure = surely_seen(part.poses, pos, np.nan_to_num(radius, nan=0.0), FOV_DEG, MAX_RANGE)
        doubtful = np.flatnonzero(~sure & (part.kind != 0).any(axis=1))
        if len(doubtful):
            sure[doubtful] = (scans_of(part.take(doubtful)) < MAX_RANGE_MM).any(axis=(1, 2))
        seen[a : a + len(sure)] = sure
    return seen


@dataclass(frozen=True)
class ShardTask:
    zarr_path: str
    index: int
    scenes: Scenes


def render_shard(task: ShardTask) -> int:
    """Render and write one shard; returns the number of scans rendered."""
    scenes = task.scenes
    pos, vel, radius = scenes.obstacle_tracks()
    write_shard(task.zarr_path, task.index, {
        "scans": scans_of(scenes),
        "pose": scenes.poses,
        "cmd": scenes.cmd,
        "goal": scenes.goal,
        "obstacles": pos,
        "obstacle_velocity": vel,
        "obstacle_kind": scenes.kind,
        "obstacle_radius": radius,
    })
    return len(scenes.poses) * STEPS


class RenderStage(Stage):
    """Obstacle motion laws and plans -> ``dataset.zarr``, ``samples.parquet``, ``manifest.parquet``."""

    name = "render"
    code_version = "1"
    upstream = ("window", "sample")

    def run(self, ctx: StageContext) -> StageResult:
        config: RenderConfig = ctx.config  # type: ignore[assignment]
        console, start = ctx.options.console, time.perf_counter()
        candidates, scenes = self._scenes(ctx, config)
        visible = has_return(scenes)
        keep = np.flatnonzero(visible | (candidates.column("kind").to_numpy(zero_copy_only=False) == "open_space"))
        scenes, kept = scenes.take(keep), candidates.take(pa.array(keep))
        n = len(keep)

        zarr_path = ctx.out / DATASET_ZARR
        layout = create_dataset(zarr_path, n, config.obstacle_slots, config.rows_per_chunk, config.rows_per_shard,
                                attributes={"lidar": {"beams": N_BEAMS, "fov_deg": FOV_DEG, "max_range_m": MAX_RANGE, "scan_steps": STEPS_AT.tolist()}})
        todo = missing_shards(zarr_path)
        # An absolute path: a Dask worker elsewhere has its own working directory.
        tasks = (ShardTask(str(zarr_path.absolute()), i, scenes.take(np.arange(*layout.shard_rows(i)))) for i in todo)
        done_rows = n - sum(np.subtract(*layout.shard_rows(i)[::-1]) for i in todo)
        with ctx.options.open_executor() as executor, progress_bar(console, "render", n, unit="sequences") as bar:
            bar.advance(done_rows)
            t0 = time.perf_counter()
            rendered = {"scans": 0}

            def finished(task: ShardTask, scans: int) -> None:
                rendered["scans"] += scans
                bar.advance(len(task.scenes.poses), status=f"{rendered['scans'] / max(time.perf_counter() - t0, 1e-9):,.0f} scans/s")

            executor.run(render_shard, tasks, finished)
        clean_temporaries(ctx.out)  # what attempts on workers that died left behind (their tasks ran again elsewhere)

        seed = ctx.upstream["sample"].config["seed"]
        samples = pa.Table.from_pydict({
            "sequence_id": np.arange(n, dtype=np.int64),
            "window_id": kept.column("window_id"),
            "sample_id": kept.column("sample_id"),
            "kind": kept.column("kind"),
            "n_critical": kept.column("n_critical").cast(pa.int32()),
            "n_random": kept.column("n_random").cast(pa.int32()),
            "seed": pa.array(np.full(n, seed, np.uint64)),
            "recording": kept.column("recording"),
            "base_step": kept.column("base_step"),
        }, schema=SAMPLES_SCHEMA)
        write_samples(ctx.out / SAMPLES_FILE, samples)
        write_file_manifest(ctx.out)

        stored = sum(p.stat().st_size for p in zarr_path.rglob("*") if p.is_file())
        raw = n * STEPS * N_BEAMS * 2
        scans_stored = sum(p.stat().st_size for p in (zarr_path / "scans").rglob("*") if p.is_file())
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
        )

    def _scenes(self, ctx: StageContext, config: RenderConfig) -> tuple[pa.Table, Scenes]:
        """The candidate sequences (with recording and base_step) and their padded scene arrays."""
        sample_dir, window_dir = ctx.upstream_dir("sample"), ctx.upstream_dir("window")
        candidates = read_parquet(sample_dir / SEQUENCES_FILE)
        obstacles = read_parquet(sample_dir / OBSTACLES_FILE)
        index = read_parquet(window_dir / INDEX_FILE, ["recording", "base_step"])
        window_id = candidates.column("window_id").to_numpy()
        candidates = candidates.append_column("recording", index.column("recording").take(pa.array(window_id)))
        candidates = candidates.append_column("base_step", index.column("base_step").take(pa.array(window_id)))

        group = open_group(window_dir / WINDOWS_ZARR)
        used = np.unique(window_id)
        plan_pos = np.zeros((group["plan_pos"].shape[0], 233, 2), np.float64)
        plan_yaw = np.zeros((group["plan_yaw"].shape[0], 233), np.float64)
        cmd = np.zeros((group["cmd"].shape[0], STEPS, 2), np.float32)
        if len(used):
            plan_pos[used] = group["plan_pos"].get_orthogonal_selection((used,))
            plan_yaw[used] = group["plan_yaw"].get_orthogonal_selection((used,))
            cmd[used] = group["cmd"].get_orthogonal_selection((used, STEPS_AT))
        poses = scan_poses(plan_pos[window_id], plan_yaw[window_id], STEPS_AT)
        goal = goal_vectors(plan_pos[window_id], plan_yaw[window_id], STEPS_AT)

        k = config.obstacle_slots
        slots = obstacles.column("slot").to_numpy().astype(np.int64)
        if len(slots) and slots.max() >= k:
            raise InputError(str(sample_dir / OBSTACLES_FILE), "slot", f"a sequence has {slots.max() + 1} obstacles but render.obstacle_slots is {k}",
                             f"raise render.obstacle_slots to at least {slots.max() + 1}")
        rows = obstacles.column("candidate_id").to_numpy()
        motion = np.full((len(candidates), k, len(MOTION_FIELDS)), np.nan)
        motion[rows, slots] = np.stack([obstacles.column(name).to_numpy() for name in MOTION_FIELDS], axis=-1)
        kind = np.zeros((len(candidates), k), np.int8)
        kind[rows, slots] = obstacles.column("kind").to_numpy()
        return candidates, Scenes(poses, goal, cmd[window_id], motion, kind)
