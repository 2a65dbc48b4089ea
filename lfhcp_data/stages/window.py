"""Stage ``window``: cut every plan (docs/method.md section 2) into Zarr arrays plus a Parquet index."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from lfhcp_data.config.window import WindowConfig
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.bspline import KNOT_DT, ODOM_HZ, PLAN_STEPS, basis_matrices
from lfhcp_data.kernels.windowing import ENCODER_STEPS, REFERENCE_OFFSETS, cut_windows, window_bases
from lfhcp_data.layout import INGEST, ODOMETRY_TABLE, WINDOW, WINDOW_ARRAYS, WINDOW_INDEX
from lfhcp_data.progress import progress_bar
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.store.arrays import create_array, open_new_group
from lfhcp_data.store.atomic import staged_path
from lfhcp_data.store.tables import read_parquet, write_parquet

#: Per-window arrays: name -> (trailing shape, dtype). Axis 0 is the window.
PLAN_ARRAYS: dict[str, tuple[tuple[int, ...], str]] = {
    "encoder": ((ENCODER_STEPS, 4), "float32"),
    "plan_pos": ((PLAN_STEPS, 2), "float32"),
    "plan_vel": ((PLAN_STEPS, 2), "float32"),
    "plan_yaw": ((PLAN_STEPS,), "float32"),
    "reference_pts": ((len(REFERENCE_OFFSETS), 2), "float32"),
    "odom_pos": ((PLAN_STEPS, 3), "float32"),
    "odom_ori": ((PLAN_STEPS, 4), "float32"),
    "cmd": ((PLAN_STEPS, 2), "float32"),
    "goal": ((2,), "float32"),
}

#: ``index.parquet``: one row per window.
INDEX_SCHEMA = pa.schema(
    [
        pa.field(
            "window_id",
            pa.int64(),
            nullable=False,
            metadata={"description": "row of the window in windows.zarr"},
        ),
        pa.field(
            "recording", pa.int32(), nullable=False, metadata={"description": "index of the source recording"}
        ),
        pa.field(
            "source", pa.string(), nullable=False, metadata={"description": "the source as given to ingest"}
        ),
        pa.field(
            "base_step",
            pa.int64(),
            nullable=False,
            metadata={"unit": "step", "description": "odometry row of the base pose within its recording"},
        ),
        pa.field(
            "base_time",
            pa.float64(),
            nullable=False,
            metadata={"unit": "s", "description": "recording time of the base pose"},
        ),
        pa.field(
            "path_length",
            pa.float64(),
            nullable=False,
            metadata={"unit": "m", "description": "length of the 233-step plan"},
        ),
        pa.field(
            "mean_speed",
            pa.float64(),
            nullable=False,
            metadata={"unit": "m/s", "description": "mean |velocity| over the plan"},
        ),
        pa.field(
            "heading_change",
            pa.float64(),
            nullable=False,
            metadata={"unit": "rad", "description": "yaw at the plan's end relative to its start"},
        ),
    ]
)


class WindowStage(Stage[WindowConfig]):
    """``odometry.parquet`` -> ``windows.zarr`` (arrays above + ``basis/``) and ``index.parquet``."""

    name = WINDOW
    upstream = (INGEST,)

    def run(self, ctx: StageContext[WindowConfig]) -> StageResult:
        config = ctx.config
        odom_path = ctx.upstream_dir(INGEST) / ODOMETRY_TABLE
        table = read_parquet(odom_path)
        recording = table.column("recording").to_numpy()
        sources = [s["source"] for s in ctx.upstream[INGEST].extra["sources"]]
        cols = {name: table.column(name).to_numpy() for name in table.column_names if name != "recording"}
        pos = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
        ori = np.stack([cols["qx"], cols["qy"], cols["qz"], cols["qw"]], axis=1)
        vel = np.stack([cols["vx"], cols["vy"], cols["vz"]], axis=1)
        cmd = np.stack([cols["cmd_v"], cols["cmd_w"]], axis=1)

        # Global rows of every window's base, recording by recording (windows never cross recordings).
        bounds = np.flatnonzero(np.diff(recording)) + 1
        starts, stops = np.r_[0, bounds], np.r_[bounds, len(recording)]
        base_rows = (
            np.concatenate(
                [start + window_bases(stop - start, config.stride) for start, stop in zip(starts, stops)]
            )
            if len(recording)
            else np.zeros(0, np.int64)
        )
        n = len(base_rows)
        if n == 0:
            raise InputError(
                str(odom_path),
                "rows",
                "no recording is long enough for one window (249 steps)",
                "ingest a longer recording",
            )
        rec_of = recording[base_rows]
        rec_start = starts[np.searchsorted(starts, base_rows, side="right") - 1]

        stats = {k: np.empty(n) for k in ("path_length", "mean_speed", "heading_change")}
        with staged_path(ctx.out / WINDOW_ARRAYS) as tmp:
            group = open_new_group(
                tmp,
                attributes={
                    "reference_offsets": REFERENCE_OFFSETS.tolist(),
                    "knot_dt": KNOT_DT,
                    "odom_hz": ODOM_HZ,
                    "stride": config.stride,
                    "frame": "robot frame of the base pose; plan starts at the origin",
                },
            )
            arrays = {
                name: create_array(group, name, (n, *shape), dtype, config.chunk_windows, config.zstd_level)
                for name, (shape, dtype) in PLAN_ARRAYS.items()
            }
            basis = basis_matrices()
            basis_group = group.create_group("basis", attributes={"times_s": basis.times.tolist()})
            for name, matrix in (("position", basis.position), ("velocity", basis.velocity)):
                create_array(basis_group, name, matrix.shape, "float64", matrix.shape[0], config.zstd_level)[
                    :
                ] = matrix

            with progress_bar(ctx.options.console, "window", n, unit="windows") as bar:
                for a in range(0, n, config.chunk_windows):
                    b = min(n, a + config.chunk_windows)
                    # Global rows never cross recordings: window_bases keeps every window inside its own.
                    batch = cut_windows(pos, ori, vel, cmd, base_rows[a:b])
                    for name in PLAN_ARRAYS:
                        arrays[name][a:b] = getattr(batch, name)
                    for k, column in stats.items():
                        column[a:b] = getattr(batch, k)
                    bar.advance(b - a)

        index = pa.Table.from_pydict(
            {
                "window_id": pa.array(np.arange(n), pa.int64()),
                "recording": pa.array(rec_of.astype(np.int32)),
                "source": pa.array([sources[r] for r in rec_of], pa.string()),
                "base_step": pa.array(base_rows - rec_start, pa.int64()),
                "base_time": pa.array(cols["t"][base_rows], pa.float64()),
                **{k: pa.array(v, pa.float64()) for k, v in stats.items()},
            },
            schema=INDEX_SCHEMA,
        )
        write_parquet(index, ctx.out / WINDOW_INDEX)
        return StageResult(rows={"windows": n})
