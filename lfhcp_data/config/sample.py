"""Parameters of the ``sample`` stage: g(K) through the critical points, and the augmentations.

Defaults are the paper's (docs/method.md section 6). The public renderer
(``LfD_2D/render_demo_2D_mpi.py`` of ``Saadmaghani/LfH-CP`` at ``cbe19ed``) tests trajectories
differently; each of its rules is an option set by ``pipelines/public.toml``: the tested steps
(``check_steps``), the view axis (``fov_axis``) and the batch rule that drops a window
(``validity``). ``selection = "coverage"`` goes beyond both: it chooses each window's S2 samples
from a larger pool of valid draws to fill coverage bins the dataset has not reached yet.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from lfhcp_data.config.base import MAX_SEED, StrictModel
from lfhcp_data.kernels.trajectories.params import TrajectoryParams

DEFAULT = TrajectoryParams()


class SampleConfig(StrictModel):
    """S2 obstacle-trajectory samples per accepted window (docs/method.md section 6)."""

    seed: int = Field(
        0,
        ge=0,
        le=MAX_SEED,
        description="Run seed; each draw of a window comes from SeedSequence(seed, (window, draw)) (draw = sample id under selection = random); under validity = public_batches a window's critical trajectories come from SeedSequence(seed, (window,)).",
    )
    samples_per_window: int = Field(
        50,
        ge=1,
        le=100_000,
        description="S2: obstacle-trajectory samples per accepted window (samples; paper 50; the public renderer file's min_valid_samples_per_obs is 20, render_demo_2D_mpi.py:48).",
    )
    radius: float = Field(
        DEFAULT.radius, gt=0, le=10, description="Obstacle radius, critical and random (m)."
    )
    speed_min: float = Field(
        DEFAULT.speed_min, ge=0, le=20, description="Lowest obstacle speed, U[speed_min, speed_max] (m/s)."
    )
    speed_max: float = Field(DEFAULT.speed_max, gt=0, le=20, description="Highest obstacle speed (m/s).")
    plan_clearance: float = Field(
        DEFAULT.plan_clearance,
        ge=0,
        le=10,
        description="A critical trajectory closer than this to the plan (surface to robot centre) at a tested step is rejected (m; paper; public render_demo_2D_mpi.py:49, 738-759).",
    )
    fov_deg: float = Field(
        DEFAULT.fov_deg,
        gt=0,
        le=360,
        description="Field of view a critical obstacle must enter at some step (deg).",
    )
    fov_axis: Literal["heading", "velocity"] = Field(
        DEFAULT.fov_axis,
        description="Axis of the field of view: the robot's heading (docs/method.md section 6) or its recorded velocity, window/plan_vel (public render_demo_2D_mpi.py:740, 766).",
    )
    check_steps: Literal["plan", "reference"] = Field(
        DEFAULT.check_steps,
        description="Steps at which a critical trajectory's clearance and view are tested: every plan step (paper) or only the 32 reference steps 0, 8, 15, ..., 232 (public render_demo_2D_mpi.py:484-485, 502, 535-540).",
    )
    max_tries: int = Field(
        DEFAULT.max_tries,
        ge=1,
        le=100_000,
        description="per_sample: candidate trajectories drawn per obstacle and sample before the window is dropped; public_batches: candidates per obstacle in one batch (tries; public S_samples 100, render_demo_2D_mpi.py:58).",
    )
    validity: Literal["per_sample", "public_batches"] = Field(
        "per_sample",
        description=(
            "When a window is dropped. per_sample (paper): a sample keeps each obstacle's first valid candidate of max_tries, and a sample "
            "with an obstacle that has none drops the window. public_batches: the window draws batches of max_tries candidates per obstacle "
            "and needs S2 valid ones for every obstacle within one batch, sample k taking each obstacle's k-th valid one; max_batches batches "
            "short of that drop it (render_demo_2D_mpi.py:504-508, 549-559)."
        ),
    )
    max_batches: int = Field(
        DEFAULT.max_batches,
        ge=1,
        le=1000,
        description="public_batches: batches drawn before the window is dropped (batches; public 11: max_sample_trials 10 tested with `>`, render_demo_2D_mpi.py:59, 505).",
    )
    motion_order: Literal[1, 2, 3] = Field(
        DEFAULT.motion_order, description="1: S + V t; 2: + A t^2 / 2; 3: + J t^3 / 6."
    )
    accel_max: float = Field(
        DEFAULT.accel_max, ge=0, le=100, description="Largest acceleration of order-2/3 motion (m/s^2)."
    )
    jerk_max: float = Field(
        DEFAULT.jerk_max, ge=0, le=100, description="Largest jerk of order-3 motion (m/s^3)."
    )
    trajectories_per_point: int = Field(
        1,
        ge=1,
        le=16,
        description="Trajectories drawn through each critical point of a sample and rendered together, so a plan meets several "
        "obstacles at once (the paper's proposed extension; 1: one per point, as the paper's datasets). The extra draws come "
        "from the sample's generator after the first, each set valid against the plan on its own; a set that finds no valid "
        "trajectory is left out of the sample. render.obstacle_slots must hold trajectories_per_point x filter.max_obstacles "
        "plus random_count_max.",
    )
    random_obstacles: bool = Field(
        True, description="Add random non-critical dynamic obstacles to each sample."
    )
    random_count_min: int = Field(
        DEFAULT.random_count_min, ge=0, le=1000, description="Fewest random obstacles per sample (obstacles)."
    )
    random_count_max: int = Field(
        DEFAULT.random_count_max,
        ge=0,
        le=1000,
        description="Most random obstacles per sample (obstacles; paper: up to 20).",
    )
    spawn_radius: float = Field(
        DEFAULT.spawn_radius,
        gt=0,
        le=100,
        description="Random obstacles start within this distance at plan time 0 (m).",
    )
    spawn_span_deg: float = Field(
        DEFAULT.spawn_span_deg,
        gt=0,
        le=360,
        description="... and within this span around the robot's heading (deg).",
    )
    random_clearance: float = Field(
        DEFAULT.random_clearance,
        ge=0,
        le=10,
        description="Clearance of random obstacles from the plan, surface to robot centre (m).",
    )
    random_avoid_obstacles: bool = Field(
        DEFAULT.random_avoid_obstacles,
        description="Also keep random obstacles off each other and the critical ones (the public code does not).",
    )
    open_space: bool = Field(
        True, description="Add open-space sequences (no obstacles) from fast, goal-aligned windows."
    )
    open_space_min_speed: float = Field(
        DEFAULT.open_space_min_speed, ge=0, le=20, description="Open space: mean plan speed above this (m/s)."
    )
    open_space_min_cosine: float = Field(
        DEFAULT.open_space_min_cosine,
        ge=-1,
        le=1,
        description="Open space: a step is aligned where cos(command, goal) >= this.",
    )
    open_space_min_fraction: float = Field(
        DEFAULT.open_space_min_fraction,
        ge=0,
        le=1,
        description="Open space: share of aligned steps needed (fraction).",
    )
    selection: Literal["random", "coverage"] = Field(
        "random",
        description=(
            "Which valid draws become a window's S2 samples. random (paper): draws 0 ... S2-1. coverage: pool_factor x S2 draws are made per "
            "window, and the S2 whose critical obstacles add the most (r, theta, s, psi) bins of Table I's grid not yet covered by the windows "
            "before it (in window order) are kept, greedily; never fewer new bins than draws 0 ... S2-1. The same windows are kept or dropped "
            "as with random, and random obstacles never count."
        ),
    )
    pool_factor: int = Field(
        4,
        ge=1,
        le=64,
        description="selection = coverage: draws per window, as a multiple of S2 (1: the random selection's draws, reordered).",
    )
    windows_per_task: int = Field(
        64, ge=1, le=100_000, description="Windows per parallel task (windows); never changes the result."
    )

    def trajectory_params(self) -> TrajectoryParams:
        """The trajectory kernels' parameters of this configuration (the open-space turn horizon is the kernel's)."""
        return TrajectoryParams(
            radius=self.radius,
            speed_min=self.speed_min,
            speed_max=self.speed_max,
            plan_clearance=self.plan_clearance,
            fov_deg=self.fov_deg,
            fov_axis=self.fov_axis,
            check_steps=self.check_steps,
            max_tries=self.max_tries,
            max_batches=self.max_batches,
            motion_order=self.motion_order,
            accel_max=self.accel_max,
            jerk_max=self.jerk_max,
            spawn_radius=self.spawn_radius,
            spawn_span_deg=self.spawn_span_deg,
            random_clearance=self.random_clearance,
            random_count_min=self.random_count_min,
            random_count_max=self.random_count_max,
            random_avoid_obstacles=self.random_avoid_obstacles,
            open_space_min_speed=self.open_space_min_speed,
            open_space_min_cosine=self.open_space_min_cosine,
            open_space_min_fraction=self.open_space_min_fraction,
        )

    @model_validator(mode="after")
    def _ordered(self) -> SampleConfig:
        if self.speed_min > self.speed_max:
            raise ValueError(f"speed_min ({self.speed_min}) must not exceed speed_max ({self.speed_max})")
        if self.random_count_min > self.random_count_max:
            raise ValueError(
                f"random_count_min ({self.random_count_min}) must not exceed random_count_max ({self.random_count_max})"
            )
        if self.selection == "coverage" and self.validity != "per_sample":
            raise ValueError(
                "selection = 'coverage' chooses among per-sample draws: it needs validity = 'per_sample'"
            )
        if self.validity == "public_batches" and self.samples_per_window > self.max_tries:
            raise ValueError(
                f"validity = 'public_batches' needs S2 ({self.samples_per_window}) valid draws in a batch of max_tries ({self.max_tries})"
            )
        return self
