"""Episodes in lockstep: the control loop, contact, the outcome and the BARN score.

B episodes (each a world, a trial and the world time its obstacles start at) run on one clock.
Every control step (20 Hz) the planner gets an :class:`~.planners.base.Observation` (a new scan
every second step: the LiDAR at 10 Hz) and returns commands, which are clipped to the drive limits
and held through a control step: the same one (``latency_steps`` 0), or ``latency_steps`` steps
later, the first steps holding (0, 0) (a command acts one control step after its observation at
1). In between, ``substeps`` physics steps (100 Hz) ramp the velocity
towards the command under the acceleration limits, move the robot along the exact arc, and check
the footprint against every obstacle and wall. An episode ends at the first of: contact (gap 0;
touching counts, at any time, before the clock starts too), the robot's centre within the goal
tolerance (success), or the timeout counted from the clock start, which is the moment the robot
is ``start_distance_m`` from its start (or ``start_wait_s``, if it never moves that far).
Metrics: outcome, time (from the clock start), path length (the arc length driven), the smallest
gap to any obstacle or wall, safety interventions, the BARN score
``success x T_opt / clip(T, 2 T_opt, 8 T_opt)`` with ``T_opt = path length / 2 m/s``, and for a
collision its failure fields (:mod:`.failure`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfhcp_data.evaluate.failure import Failure, collision_failure
from lfhcp_data.evaluate.planners.base import Observation, Planner, WorldView
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.worlds import World
from lfhcp_data.kernels.raycast import N_BEAMS
from lfhcp_data.kernels.sim.footprint import box_circle_gaps, box_wall_gaps
from lfhcp_data.kernels.sim.keyframes import make_tracks
from lfhcp_data.kernels.sim.kinematics import DriveLimits, advance_pose, clip_command, ramp_velocity
from lfhcp_data.kernels.sim.lidar import render_scene_mm, scan_metres

OUTCOMES = ("success", "collision", "timeout")
BARN_SPEED = 2.0  # m/s: the BARN score's optimal time is the path length at this speed (run.py)


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode: a world (its index in the worlds file), a trial number and the world time (s)
    at which the obstacles stand when the episode starts."""

    world: World
    world_index: int
    trial: int
    start_offset_s: float


@dataclass(frozen=True)
class EpisodeResult:
    """The metrics of one episode and its robot states.

    outcome: one of OUTCOMES. time_s: from the clock start to the end (0 if the clock never
    started). sim_time_s: from the episode start to the end. path_length_m: arc length driven.
    min_clearance_m: smallest footprint gap to any obstacle or wall (inf in an empty world).
    trajectory (T, 6) float64: t (s), x, y (m), yaw (rad), v (m/s), omega (rad/s) at every control
    step, then once more at the end. failure: what a collision was (None for any other outcome).
    """

    world_index: int
    trial: int
    start_offset_s: float
    outcome: str
    time_s: float
    sim_time_s: float
    path_length_m: float
    min_clearance_m: float
    score: float
    interventions: int
    trajectory: np.ndarray
    failure: Failure | None = None


def barn_score(success: bool, time_s: float, path_length_m: float) -> float:
    """``success x T_opt / clip(T, 2 T_opt, 8 T_opt)``, ``T_opt = path_length_m / 2`` (s); in [0, 0.5]."""
    optimal = path_length_m / BARN_SPEED
    return float(success) * optimal / float(np.clip(time_s, 2 * optimal, 8 * optimal))


class _Scene:
    """The obstacles and walls of B episodes as padded arrays (K and W slots per episode)."""

    def __init__(self, specs: Sequence[EpisodeSpec]):
        worlds = [s.world for s in specs]
        self.offset = np.array([s.start_offset_s for s in specs], dtype=np.float64)
        counts = [len(w.obstacles) for w in worlds]
        self.owner = np.repeat(np.arange(len(worlds)), counts)
        self.slot = np.concatenate([np.arange(c) for c in counts]) if counts else np.zeros(0, int)
        frames = [np.array(o.keyframes) for w in worlds for o in w.obstacles]
        self.tracks = make_tracks(
            frames,
            [o.loop_s for w in worlds for o in w.obstacles],
            [o.interpolation == "gazebo" for w in worlds for o in w.obstacles],
        )
        self.k = max(counts, default=0)
        self.radii = np.full((len(worlds), self.k), np.nan)
        self.radii[self.owner, self.slot] = [o.radius for w in worlds for o in w.obstacles]
        n_walls = max((len(w.walls) for w in worlds), default=0)
        self.walls = np.full((len(worlds), n_walls, 4), np.nan)
        for b, w in enumerate(worlds):
            self.walls[b, : len(w.walls)] = w.wall_boxes()

    def centres(self, t: float) -> np.ndarray:
        """Obstacle centres (B, K, 2) m at episode time ``t`` s; NaN in empty slots."""
        out = np.full((len(self.offset), self.k, 2), np.nan)
        if len(self.owner):
            out[self.owner, self.slot] = self.tracks.positions(t + self.offset[self.owner])
        return out


def _physics(
    pose: np.ndarray, velocity: np.ndarray, command: np.ndarray, substeps: int, dt: float, limits: DriveLimits
) -> tuple[np.ndarray, np.ndarray]:
    """Poses (J, A, 3) and velocities (J, A, 2) after each of J = ``substeps`` physics steps of ``dt``
    s from poses (A, 3) and velocities (A, 2) under held commands (A, 2)."""
    poses = np.empty((substeps, *pose.shape))
    velocities = np.empty((substeps, *velocity.shape))
    for j in range(substeps):
        velocity = ramp_velocity(velocity, command, dt, limits)
        pose = advance_pose(pose, velocity, dt)
        poses[j], velocities[j] = pose, velocity
    return poses, velocities


class _Lockstep:
    """The state of B episodes on one clock (arrays over the B episodes) and the protocol's numbers."""

    def __init__(self, specs: Sequence[EpisodeSpec], settings: EvaluationSettings):
        n = len(specs)
        self.scene = _Scene(specs)
        self.settings, self.limits = settings, settings.limits()
        self.half = (settings.footprint_length / 2, settings.footprint_width / 2)
        self.sub_dt = 1.0 / settings.control_hz / settings.substeps
        self.start = np.array([[s.world.start.x, s.world.start.y, s.world.start.yaw] for s in specs])
        self.goal = np.array([[s.world.goal.x, s.world.goal.y] for s in specs])
        self.tolerance = np.array([s.world.goal_tolerance_m for s in specs])
        self.timeout = np.array([s.world.timeout_s for s in specs])
        self.start_distance = np.array([s.world.start_distance_m for s in specs])
        self.pose, self.velocity = self.start.copy(), np.zeros((n, 2))
        self.scan = np.zeros((n, N_BEAMS), dtype=np.float32)
        self.active = np.ones(n, dtype=bool)
        self.clock = np.full(n, np.nan)  # s: clock start; NaN until it starts
        self.end = np.zeros(n)
        self.path = np.zeros(n)
        self.clearance = np.full(n, np.inf)
        self.outcome = np.full(n, -1)
        self.rows: list[list[np.ndarray]] = [[] for _ in range(n)]

    def observe(self, step: int, privileged: bool = False) -> Observation:
        """What the robots know at control step ``step`` (a new scan every ``scan_every`` steps);
        with ``privileged``, the worlds too."""
        t = step / self.settings.control_hz
        new = step % self.settings.scan_every == 0
        if new:
            a = np.flatnonzero(self.active)
            self.scan = self.scan.copy()  # observations keep the arrays they were given
            centres = self.scene.centres(t)[a]
            self.scan[a] = scan_metres(
                render_scene_mm(self.pose[a], centres, self.scene.radii[a], self.scene.walls[a])
            )
        for b in np.flatnonzero(self.active):
            self.rows[b].append(np.array([t, *self.pose[b], *self.velocity[b]]))
        world = WorldView(self.scene.centres, self.scene.radii, self.scene.walls) if privileged else None
        return Observation(
            t, self.scan, new, self.pose.copy(), self.velocity.copy(), self.goal, self.active.copy(), world
        )

    def advance(self, step: int, command: np.ndarray) -> None:
        """Hold ``command`` (B, 2) through control step ``step``'s physics steps; end the episodes
        whose robot touches something, reaches its goal or runs out of time, at that physics step."""
        a = np.flatnonzero(self.active)
        j, dt = self.settings.substeps, self.sub_dt
        times = (step * j + np.arange(1, j + 1)) * dt  # (J,)
        poses, velocities = _physics(self.pose[a], self.velocity[a], command[a], j, dt, self.limits)
        gap = self._gaps(a, times, poses)
        moved = (_distance(poses, self.start[a, :2]) >= self.start_distance[a]) | (
            times[:, None] >= self.settings.start_wait_s
        )
        since = np.where(
            np.isnan(self.clock[a]),
            np.where(moved.any(axis=0), times[moved.argmax(axis=0)], np.inf),
            self.clock[a],
        )
        hit = gap <= 0
        reached = ~hit & (_distance(poses, self.goal[a]) <= self.tolerance[a])
        late = ~hit & ~reached & (times[:, None] >= since) & (times[:, None] - since >= self.timeout[a])
        event = hit | reached | late
        done = event.any(axis=0)
        last = np.where(done, event.argmax(axis=0), j - 1)  # the physics step each episode stops at
        cols = np.arange(len(a))
        upto = np.arange(j)[:, None] <= last
        self.path[a] += (np.abs(velocities[..., 0]) * dt * upto).sum(axis=0)
        self.clearance[a] = np.minimum(self.clearance[a], np.where(upto, gap, np.inf).min(axis=0))
        self.pose[a], self.velocity[a] = poses[last, cols], velocities[last, cols]
        self.clock[a] = np.where(since <= times[last], since, np.nan)
        code = np.select(
            [hit[last, cols], reached[last, cols]],
            [OUTCOMES.index("collision"), OUTCOMES.index("success")],
            OUTCOMES.index("timeout"),
        )
        finished = a[done]
        self.outcome[finished] = code[done]
        self.end[finished] = times[last[done]]
        self.active[finished] = False
        for b in finished:
            self.rows[b].append(np.array([self.end[b], *self.pose[b], *self.velocity[b]]))

    def _gaps(self, a: np.ndarray, times: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Footprint gaps (J, A) m to the nearest obstacle or wall at each physics step of episodes ``a``."""
        j = len(times)
        flat = poses.reshape(-1, 3)  # physics-step major, as the centres below
        centres = np.concatenate([self.scene.centres(ts)[a] for ts in times])
        circles = box_circle_gaps(flat, *self.half, centres, np.tile(self.scene.radii[a], (j, 1)))
        walls = box_wall_gaps(flat, *self.half, np.tile(self.scene.walls[a], (j, 1, 1)))
        return np.minimum(circles.min(axis=1, initial=np.inf), walls.min(axis=1, initial=np.inf)).reshape(
            j, len(a)
        )


def _distance(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distances (J, A) m from the positions of poses (J, A, 3) to points (A, 2)."""
    return np.hypot(poses[..., 0] - points[:, 0], poses[..., 1] - points[:, 1])


def run_episodes(
    specs: Sequence[EpisodeSpec], planner: Planner, settings: EvaluationSettings
) -> list[EpisodeResult]:
    """Run the episodes of ``specs`` in lockstep under ``planner``; results in the order of ``specs``."""
    state = _Lockstep(specs, settings)
    planner.reset(len(specs))
    privileged = bool(getattr(planner, "privileged", False))
    # Commands computed but not yet acting, oldest first: latency_steps of them, (0, 0) at the start.
    pending = deque(np.zeros((len(specs), 2)) for _ in range(settings.latency_steps))
    interventions = np.zeros(len(specs), dtype=np.int64)
    last_intervention = np.full(len(specs), np.nan)  # s: the last step whose command the check replaced
    step = 0
    while state.active.any():
        observation = state.observe(step, privileged)
        pending.append(clip_command(planner.act(observation), state.limits))
        counts = np.asarray(planner.interventions(), dtype=np.int64)
        last_intervention[counts > interventions] = observation.t
        interventions = counts
        state.advance(step, pending.popleft())
        step += 1
    results = []
    for b, spec in enumerate(specs):
        started = not np.isnan(state.clock[b])
        time_s = float(state.end[b] - state.clock[b]) if started else 0.0
        name = OUTCOMES[state.outcome[b]]
        trajectory = np.stack(state.rows[b])
        failure = None
        if name == "collision":
            last = None if np.isnan(last_intervention[b]) else float(last_intervention[b])
            failure = collision_failure(
                spec.world, spec.start_offset_s, trajectory, settings.scan_every, state.half, last
            )
        results.append(
            EpisodeResult(
                world_index=spec.world_index,
                trial=spec.trial,
                start_offset_s=spec.start_offset_s,
                outcome=name,
                time_s=time_s,
                sim_time_s=float(state.end[b]),
                path_length_m=float(state.path[b]),
                min_clearance_m=float(state.clearance[b]),
                score=barn_score(name == "success", time_s, spec.world.optimal_path_m()),
                interventions=int(interventions[b]),
                trajectory=trajectory,
                failure=failure,
            )
        )
    return results
