"""Cut plans out of odometry (docs/method.md section 2): one window per base step, robot frame of the base pose.

A window with base step ``b`` reads odometry rows ``b - 8 ... b + 240`` (249 rows, the encoder input),
its plan is rows ``b ... b + 232`` (233 rows) and its 34 reference points are the rows at the
B-spline reference offsets. Positions are ``R_b^T (p - p_b)`` and velocities ``R_b^T v`` with the full
3-D base rotation, then the x, y components are kept (as the public code does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.kernels.bspline import PLAN_STEPS, reference_offsets
from lfhcp_data.kernels.frames import body_x_axis, quat_to_matrix

REFERENCE_OFFSETS = reference_offsets()  # (34,) -8, 0, 8, 15, ..., 240
FIRST_OFFSET = int(REFERENCE_OFFSETS[0])  # -8
LAST_OFFSET = int(REFERENCE_OFFSETS[-1])  # 240
ENCODER_STEPS = LAST_OFFSET - FIRST_OFFSET + 1  # 249
ENCODER_OFFSETS = np.arange(FIRST_OFFSET, LAST_OFFSET + 1)  # (249,)


def window_bases(n_steps: int, stride: int = 1) -> np.ndarray:
    """Base steps of every window of a recording with ``n_steps`` rows: (W,) int64, W = ceil((n - 248) / stride)."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    return np.arange(-FIRST_OFFSET, n_steps - LAST_OFFSET, stride, dtype=np.int64)


@dataclass(frozen=True)
class Windows:
    """A batch of W windows; every array float32 except where noted."""

    encoder: np.ndarray  # (W, 249, 4) x, y, vx, vy at offsets -8 ... 240, base robot frame
    plan_pos: np.ndarray  # (W, 233, 2) m, offsets 0 ... 232 (first row is the origin)
    plan_vel: np.ndarray  # (W, 233, 2) m/s
    plan_yaw: np.ndarray  # (W, 233) rad, heading relative to the base pose, unwrapped
    reference_pts: np.ndarray  # (W, 34, 2) m, positions at the reference offsets
    odom_pos: np.ndarray  # (W, 233, 3) m, the plan's rows in the odometry (world) frame
    odom_ori: np.ndarray  # (W, 233, 4) quaternion x y z w, odometry frame
    cmd: np.ndarray  # (W, 233, 2) commanded v (m/s), omega (rad/s) over the plan
    goal: np.ndarray  # (W, 2) m, the plan's last position (robot frame)
    path_length: np.ndarray  # (W,) float64 m, sum of plan step lengths
    mean_speed: np.ndarray  # (W,) float64 m/s, mean of |plan_vel|
    heading_change: np.ndarray  # (W,) float64 rad, plan_yaw at the end


def cut_windows(
    pos: np.ndarray, ori: np.ndarray, vel: np.ndarray, cmd: np.ndarray, bases: np.ndarray
) -> Windows:
    """Cut the windows whose base steps are ``bases`` (W,) from one recording.

    pos (T, 3), ori (T, 4) x y z w, vel (T, 3) world frame, cmd (T, 2) v and omega. Every base must
    satisfy ``8 <= b <= T - 241`` (use :func:`window_bases`).
    """
    n = len(pos)
    if len(bases) and (bases.min() < -FIRST_OFFSET or bases.max() > n - 1 - LAST_OFFSET):
        raise ValueError(f"window bases must lie in [{-FIRST_OFFSET}, {n - 1 - LAST_OFFSET}] for {n} rows")
    pos = np.asarray(pos, dtype=np.float64)
    vel = np.asarray(vel, dtype=np.float64)
    ori = np.asarray(ori, dtype=np.float64)
    rot_base = quat_to_matrix(ori[bases])  # (W, 3, 3); row vectors times R apply R^T
    rows = bases[:, None] + ENCODER_OFFSETS[None, :]  # (W, 249)
    rel_pos = (pos[rows] - pos[bases][:, None, :]) @ rot_base
    rel_vel = vel[rows] @ rot_base
    encoder = np.concatenate([rel_pos[..., :2], rel_vel[..., :2]], axis=-1)

    plan = slice(-FIRST_OFFSET, -FIRST_OFFSET + PLAN_STEPS)  # encoder rows of offsets 0 ... 232
    plan_pos, plan_vel = rel_pos[:, plan, :2], rel_vel[:, plan, :2]
    plan_rows = rows[:, plan]
    heading_rel = body_x_axis(ori[plan_rows]) @ rot_base  # (W, 233, 3)
    plan_yaw = np.unwrap(np.arctan2(heading_rel[..., 1], heading_rel[..., 0]), axis=1)

    steps = np.linalg.norm(np.diff(plan_pos, axis=1), axis=-1)
    return Windows(
        encoder=encoder.astype(np.float32),
        plan_pos=plan_pos.astype(np.float32),
        plan_vel=plan_vel.astype(np.float32),
        plan_yaw=plan_yaw.astype(np.float32),
        reference_pts=rel_pos[:, REFERENCE_OFFSETS - FIRST_OFFSET, :2].astype(np.float32),
        odom_pos=pos[plan_rows].astype(np.float32),
        odom_ori=ori[plan_rows].astype(np.float32),
        cmd=np.asarray(cmd, dtype=np.float64)[plan_rows].astype(np.float32),
        goal=plan_pos[:, -1, :].astype(np.float32),
        path_length=steps.sum(axis=1),
        mean_speed=np.linalg.norm(plan_vel, axis=-1).mean(axis=1),
        heading_change=plan_yaw[:, -1],
    )
