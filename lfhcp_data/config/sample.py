"""Parameters of the ``sample`` stage: g(K) through the critical points, and the augmentations."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from .base import StrictModel


class SampleConfig(StrictModel):
    """S2 obstacle-trajectory samples per accepted window (METHOD.md section 6)."""

    seed: int = Field(0, ge=0, description="Run seed; each (window, sample) draws from SeedSequence(seed, (window, sample)).")
    samples_per_window: int = Field(50, ge=1, le=100_000, description="S2: obstacle-trajectory samples per accepted window (samples).")
    radius: float = Field(0.5, gt=0, le=10, description="Obstacle radius, critical and random (m).")
    speed_min: float = Field(1.0, ge=0, le=20, description="Lowest obstacle speed, U[speed_min, speed_max] (m/s).")
    speed_max: float = Field(2.0, gt=0, le=20, description="Highest obstacle speed (m/s).")
    plan_clearance: float = Field(0.15, ge=0, le=10, description="A critical trajectory closer than this to the plan (surface to robot centre) at any 50 Hz step is rejected (m).")
    fov_deg: float = Field(270.0, gt=0, le=360, description="Field of view a critical obstacle must enter at some step (deg).")
    fov_axis: Literal["heading", "velocity"] = Field("heading", description="Axis of the field of view: the robot's heading (METHOD.md) or its velocity (public code).")
    max_tries: int = Field(100, ge=1, le=100_000, description="Candidate trajectories drawn per obstacle before the window is dropped (tries).")
    motion_order: Literal[1, 2, 3] = Field(1, description="1: S + V t; 2: + A t^2 / 2; 3: + J t^3 / 6.")
    accel_max: float = Field(1.0, ge=0, le=100, description="Largest acceleration of order-2/3 motion (m/s^2).")
    jerk_max: float = Field(0.2, ge=0, le=100, description="Largest jerk of order-3 motion (m/s^3).")
    random_obstacles: bool = Field(True, description="Add random non-critical dynamic obstacles to each sample.")
    random_count_min: int = Field(10, ge=0, le=1000, description="Fewest random obstacles per sample (obstacles).")
    random_count_max: int = Field(20, ge=0, le=1000, description="Most random obstacles per sample (obstacles; paper: up to 20).")
    spawn_radius: float = Field(3.0, gt=0, le=100, description="Random obstacles start within this distance at plan time 0 (m).")
    spawn_span_deg: float = Field(270.0, gt=0, le=360, description="... and within this span around the robot's heading (deg).")
    random_clearance: float = Field(0.3, ge=0, le=10, description="Clearance of random obstacles from the plan, surface to robot centre (m).")
    random_avoid_obstacles: bool = Field(False, description="Also keep random obstacles off each other and the critical ones (the public code does not).")
    open_space: bool = Field(True, description="Add open-space sequences (no obstacles) from fast, goal-aligned windows.")
    open_space_min_speed: float = Field(0.9, ge=0, le=20, description="Open space: mean plan speed above this (m/s).")
    open_space_min_cosine: float = Field(0.9, ge=-1, le=1, description="Open space: a step is aligned where cos(command, goal) >= this.")
    open_space_min_fraction: float = Field(0.9, ge=0, le=1, description="Open space: share of aligned steps needed (fraction).")
    windows_per_task: int = Field(64, ge=1, le=100_000, description="Windows per parallel task (windows); never changes the result.")

    @model_validator(mode="after")
    def _ordered(self) -> SampleConfig:
        if self.speed_min > self.speed_max:
            raise ValueError(f"speed_min ({self.speed_min}) must not exceed speed_max ({self.speed_max})")
        if self.random_count_min > self.random_count_max:
            raise ValueError(f"random_count_min ({self.random_count_min}) must not exceed random_count_max ({self.random_count_max})")
        return self
