"""Parameters and per-(window, sample) randomness of the obstacle trajectory kernels.

All lengths are metres, speeds m/s, accelerations m/s^2, jerks m/s^3, angles degrees, times
seconds. Defaults are the paper's numbers where it gives them and the public code's
(``Saadmaghani/LfH-CP``, ``LfD_2D/render_demo_2D_mpi.py``) where it is silent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

FovAxis = Literal["heading", "velocity"]
CheckSteps = Literal["plan", "reference"]


@dataclass(frozen=True)
class TrajectoryParams:
    """Everything g(K) and the augmentations need, as plain numbers (frozen, hashable).

    The configuration layer checks every range (:class:`lfhcp_data.config.sample.SampleConfig`,
    whose ``trajectory_params()`` builds these); the kernels take them as they are.

    Critical obstacles (paper "Generating D_train"; public ``generate_obstacle_trajectories``):
        radius: obstacle radius, m (0.5, public ``gen_obst_size``).
        speed_min, speed_max: speed at t_crit drawn U[speed_min, speed_max], m/s (1, 2).
        plan_clearance: a trajectory is rejected where centre distance to the robot centre
            minus ``radius`` is <= this at any plan step, m (0.15, public ``clearance``).
        fov_deg: field of view, centred on ``fov_axis``; a trajectory whose centre bearing
            is outside it at every plan step is rejected, deg (270). No range limit: the
            public code ignores range here (the renderer drops all-max-range sequences).
        fov_axis: "heading" (the robot's yaw, the sensor's actual axis; default) or
            "velocity" (the direction of the robot's recorded velocity, what the public code uses).
        check_steps: where a critical trajectory's clearance and view are tested: "plan" (all
            plan steps; default) or "reference" (only the 32 reference steps 0, 8, 15, ..., 232
            that fall on the plan, as the public renderer). Random obstacles are always tested
            at every plan step (the public ``generate_random_dynamic_obs`` does too).
        max_tries: candidate trajectories drawn per obstacle (critical) or per requested
            obstacle (random), all at once (100); in ``sample_critical_batches``, the size of
            one batch (the public ``S_samples``).
        max_batches: batches ``sample_critical_batches`` draws before it gives up (11: the
            public ``max_sample_trials`` 10, tested with ``>``).
        motion_order: 1 (S + V dt), 2 (+ A dt^2 / 2) or 3 (+ J dt^3 / 6).
        accel_max, jerk_max: magnitude bounds; |A| ~ U[0, accel_max] and |J| ~ U[0, jerk_max]
            with uniform directions (1.0 m/s^2, 0.2 m/s^3: about two standard deviations of
            the public code's intended per-axis N(0, 0.5) and N(0, 0.1)).

    Random obstacles (paper "up to 20"; public ``generate_random_dynamic_obs``):
        spawn_radius: start distance from the robot at plan time 0 drawn U[0, spawn_radius]
            (uniform in distance, as the public code), m (3).
        spawn_span_deg: start bearing drawn U[-span/2, span/2) around the robot's heading at
            plan time 0, deg (270, public ``loc_span``).
        random_clearance: like plan_clearance, for random obstacles, m (0.3).
        random_count_min, random_count_max: inclusive range of the count drawn when the
            caller asks for none in particular (10, 20: public run "1020ro").
        random_avoid_obstacles: also reject a random obstacle that overlaps (centre distance
            <= 2 radius at some step) a critical or an earlier random obstacle. The public
            code does not check this (False).

    Open-space augmentation (paper; public ``no_obst_augmentation``):
        open_space_min_speed: mean speed must be above this, m/s (0.9; paper only).
        open_space_min_cosine: a step is aligned where cos(command, goal) >= this (0.9).
        open_space_min_fraction: share of aligned steps needed, inclusive (0.9).
        open_space_turn_horizon_s: the command direction is the heading after turning at
            omega for this long, s (1.0, public ``velocity_to_euclidean_vector(dt=1)``).
    """

    radius: float = 0.5
    speed_min: float = 1.0
    speed_max: float = 2.0
    plan_clearance: float = 0.15
    fov_deg: float = 270.0
    fov_axis: FovAxis = "heading"
    check_steps: CheckSteps = "plan"
    max_tries: int = 100
    max_batches: int = 11
    motion_order: Literal[1, 2, 3] = 1
    accel_max: float = 1.0
    jerk_max: float = 0.2
    spawn_radius: float = 3.0
    spawn_span_deg: float = 270.0
    random_clearance: float = 0.3
    random_count_min: int = 10
    random_count_max: int = 20
    random_avoid_obstacles: bool = False
    open_space_min_speed: float = 0.9
    open_space_min_cosine: float = 0.9
    open_space_min_fraction: float = 0.9
    open_space_turn_horizon_s: float = 1.0


def sample_rng(run_seed: int, window_id: int, sample_id: int) -> np.random.Generator:
    """The generator of one (window, sample).

    ``default_rng(SeedSequence(run_seed, spawn_key=(window_id, sample_id)))``.

    Each sequence's randomness depends only on these three integers, never on which worker
    handles it or in what order, so any partition of the work gives the same dataset. Use it
    for the critical obstacles first and then the random ones, in that fixed order.
    """
    for name, value in (("run_seed", run_seed), ("window_id", window_id), ("sample_id", sample_id)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    seq = np.random.SeedSequence(int(run_seed), spawn_key=(int(window_id), int(sample_id)))
    return np.random.default_rng(seq)


def window_rng(run_seed: int, window_id: int) -> np.random.Generator:
    """The generator of one window's batches of critical trajectories (``sample_critical_batches``).

    ``default_rng(SeedSequence(run_seed, spawn_key=(window_id,)))``: a key of another length than
    ``sample_rng``'s, so its stream is none of theirs.
    """
    for name, value in (("run_seed", run_seed), ("window_id", window_id)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return np.random.default_rng(np.random.SeedSequence(int(run_seed), spawn_key=(int(window_id),)))
