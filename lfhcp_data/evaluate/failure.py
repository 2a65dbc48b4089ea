"""What a collision was: what was hit, how the robot and the obstacle moved, and when the robot saw it.

Computed once an episode has ended in contact, from its recorded states (the trajectory's control
steps and its contact instant) and its world; nothing here changes a result.

- ``hit``: the obstacle or wall with the smallest footprint gap at the contact instant (0: the
  thing touched; an obstacle wins a tie), and its index in the world's list.
- ``approach``: the bearing, in the robot frame (0 ahead, positive to the left), from the robot's
  centre to the thing hit: an obstacle's centre, or the nearest point of a wall's box, in
  quarters: ``front`` within FRONT_DEG (45) degrees of ahead, ``rear`` within 45 degrees of behind,
  ``side`` between (the 0.508 x 0.430 m footprint's diagonals, at +-40 degrees, are close to these).
- ``robot_v_mps`` (signed: negative backwards) and ``robot_omega_rps`` at contact;
  ``stopped`` when ``|v| < STOPPED_MPS`` (turning on the spot counts as stopped), ``reversing``
  when ``v <= -STOPPED_MPS``.
- ``obstacle_speed_mps``: the obstacle's speed at contact, over the last OBSTACLE_DT_S before it
  (none for a wall).
- ``first_seen_s``: the episode time of the first scan the planner got in which the obstacle gave
  at least one beam's return, i.e. within range and field of view *and not occluded*: the scan of
  the whole scene differs from the scan of the scene without that obstacle (the simulator's render,
  so exactly the scans the planner was given). None for a wall, and for an obstacle no scan showed
  before the contact; ``warning_s``: from that scan to the contact.
- ``intervened``: the safety check replaced at least one command before the contact;
  ``last_intervention_s``: the episode time of the last control step it did (None: never).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.evaluate.worlds import World
from lfhcp_data.kernels.frames import to_robot_frame
from lfhcp_data.kernels.sim.footprint import box_circle_gaps, box_wall_gaps
from lfhcp_data.kernels.sim.keyframes import Tracks
from lfhcp_data.kernels.sim.lidar import render_scene_mm

HITS = ("obstacle", "wall")
SECTORS = ("front", "side", "rear")
FRONT_DEG = 45.0  # |bearing| up to this is front; from 180 - this on, rear
STOPPED_MPS = 0.05  # |v| below this is stopped
OBSTACLE_DT_S = 0.01  # s: an obstacle's speed is its displacement over this (one physics step) / it


@dataclass(frozen=True)
class Failure:
    """The failure fields of one collision (see the module notes; units m, s, rad, degrees)."""

    hit: str
    hit_index: int
    approach: str
    approach_deg: float
    robot_v_mps: float
    robot_omega_rps: float
    stopped: bool
    reversing: bool
    obstacle_speed_mps: float | None
    first_seen_s: float | None
    warning_s: float | None
    intervened: bool
    last_intervention_s: float | None


def sector(bearing_deg: float) -> str:
    """``front``, ``side`` or ``rear`` for a bearing (degrees, robot frame, in [-180, 180])."""
    size = abs(bearing_deg)
    return "front" if size <= FRONT_DEG else "rear" if size >= 180.0 - FRONT_DEG else "side"


def collision_failure(
    world: World,
    start_offset_s: float,
    trajectory: np.ndarray,
    scan_every: int,
    half: tuple[float, float],
    last_intervention_s: float | None,
) -> Failure:
    """The failure fields of a collision in ``world`` whose obstacles started at ``start_offset_s``.

    trajectory (T, 6): t, x, y, yaw, v, omega at every control step, then at the contact instant
    (:class:`~.episode.EpisodeResult`); the planner got a scan at every ``scan_every``-th control
    step from the first; half: the footprint's half length and half width (m).
    """
    t_end = float(trajectory[-1, 0])
    pose, (v, omega) = trajectory[-1, 1:4], trajectory[-1, 4:6]
    tracks, radii, walls = world.tracks(), world.radii(), world.wall_boxes()
    centres = tracks.positions(t_end + start_offset_s) if len(tracks) else np.zeros((0, 2))
    circle_gaps = box_circle_gaps(pose[None], *half, centres[None], radii[None])[0]
    wall_gaps = box_wall_gaps(pose[None], *half, walls[None])[0] if len(walls) else np.zeros(0)
    is_obstacle = len(circle_gaps) > 0 and (
        not len(wall_gaps) or circle_gaps.min(initial=np.inf) <= wall_gaps.min(initial=np.inf)
    )
    if is_obstacle:
        index = int(circle_gaps.argmin())
        target = centres[index]
        before = tracks.positions(t_end - OBSTACLE_DT_S + start_offset_s)[index]
        speed: float | None = float(np.hypot(*(target - before)) / OBSTACLE_DT_S)
        seen = _first_seen(tracks, radii, walls, start_offset_s, trajectory[:-1:scan_every], index)
    else:
        index = int(wall_gaps.argmin())
        target = np.clip(pose[:2], walls[index, :2], walls[index, 2:])  # the box's nearest point
        speed, seen = None, None
    ahead, left = to_robot_frame(target[0] - pose[0], target[1] - pose[1], pose[2])
    bearing = float(np.degrees(np.arctan2(left, ahead)))
    return Failure(
        hit=HITS[0] if is_obstacle else HITS[1],
        hit_index=index,
        approach=sector(bearing),
        approach_deg=bearing,
        robot_v_mps=float(v),
        robot_omega_rps=float(omega),
        stopped=bool(abs(v) < STOPPED_MPS),
        reversing=bool(v <= -STOPPED_MPS),
        obstacle_speed_mps=speed,
        first_seen_s=seen,
        warning_s=None if seen is None else t_end - seen,
        intervened=last_intervention_s is not None,
        last_intervention_s=last_intervention_s,
    )


def _first_seen(
    tracks: Tracks, radii: np.ndarray, walls: np.ndarray, start_offset_s: float, scans: np.ndarray, index: int
) -> float | None:
    """Episode time (s) of the first of the scans taken at states ``scans`` (S, 6) (t, x, y, yaw, ...)
    in which obstacle ``index`` gives a beam's return; None if it gives none."""
    centres = np.stack([tracks.positions(t + start_offset_s) for t in scans[:, 0]])  # (S, K, 2)
    poses = scans[:, 1:4]
    whole = render_scene_mm(poses, centres, radii, walls)
    hidden = centres.copy()
    hidden[:, index] = np.nan
    shown = (whole != render_scene_mm(poses, hidden, radii, walls)).any(axis=1)
    return float(scans[shown.argmax(), 0]) if shown.any() else None
