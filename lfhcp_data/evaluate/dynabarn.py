"""A seeded generator of DynaBARN-like worlds with the paper's Table III tiers.

DynaBARN (Nair et al. 2022; ``aninair1905/DynaBARN``) makes each obstacle path as follows
(``polynomial_fit.py``, ``get_random_traj_points`` and ``calc_time``): fit a polynomial y = p(x)
of a random order through order + 1 random integer points of [-10, 10]^2; take its values at
x = linspace(-10, 10, 10), the fitted points themselves and its crossings of the square's border,
keep those inside the square (to 0.01 m, as its plugins print them), sort them by x, so that the path runs from one border point to
another, and reverse it with probability 1/2; give each segment a speed drawn from a grid of
0.1 m/s steps with weights of a normal density around a per-obstacle mean speed (mean
``round(U(min, max), 1)``, spread ``round(U(std_min, std_max), 2)``;
``create_plugin_polynomial.py``) and time the keyframes by distance over speed. The obstacle runs
the path once per loop (the animation's length is the last keyframe time) and restarts at its
first keyframe. The 0.5 m cylinders, the three 0.5 m walls (``base_boilerplate.world``: centres
(-10, 0), (0, +-10)) and the open x = +10 side are DynaBARN's.

Differences, on purpose: the polynomial interpolates its points exactly (order + 1 points with
distinct x, redrawn otherwise); keyframe times are rounded to 1 ms; the speed grid includes the tier's top speed and the obstacle
counts include their upper bound (Table III's ranges are closed; DynaBARN's ``np.arange`` and
``np.random.randint`` leave the top out); nothing from DynaBARN's fallbacks for paths without
border points is needed, since a polynomial's first and last points inside the square are always
on its border. No obstacle may come within ``start_clearance_m`` of the robot's footprint at t = 0
(a path is redrawn until it does not). The spread of segment speeds is not published for the
paper's 60 worlds; the default 0.05-0.20 m/s is the range of the DynaBARN II port's example
(``Akumar201/DynaBARN``, ``generate_polynomial.py``). The paper's Table III prints the first
medium row's speeds as "[1.0, 0.5]"; docs/method.md section 11 reads it as 1.0-2.0, as here.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from lfhcp_data.config.base import StrictModel
from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.worlds import Obstacle, Point, Pose, Wall, World, WorldsFile
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH, box_circle_gaps

ARENA_HALF = 10.0
WALL_THICKNESS = 0.5


class Tier(StrictModel):
    """One row of the paper's Table III: how many worlds, how many obstacles, how fast."""

    name: str = Field(min_length=1, description="Tier label written into each world (easy, medium, hard).")
    worlds: int = Field(ge=1, le=10_000, description="Worlds of this row (worlds).")
    obstacles_min: int = Field(
        ge=0, le=1000, description="Fewest obstacles in a world, inclusive (obstacles)."
    )
    obstacles_max: int = Field(ge=0, le=1000, description="Most obstacles in a world, inclusive (obstacles).")
    speed_min: float = Field(gt=0, le=20, description="Slowest segment and mean speed (m/s).")
    speed_max: float = Field(gt=0, le=20, description="Fastest segment and mean speed (m/s).")

    @model_validator(mode="after")
    def _ordered(self) -> Tier:
        if self.obstacles_min > self.obstacles_max or self.speed_min > self.speed_max:
            raise ValueError("obstacles_min <= obstacles_max and speed_min <= speed_max are required")
        return self


PAPER_TIERS = (
    Tier(name="easy", worlds=20, obstacles_min=5, obstacles_max=10, speed_min=0.5, speed_max=1.0),
    Tier(name="medium", worlds=10, obstacles_min=5, obstacles_max=10, speed_min=1.0, speed_max=2.0),
    Tier(name="medium", worlds=10, obstacles_min=10, obstacles_max=20, speed_min=0.5, speed_max=1.0),
    Tier(name="hard", worlds=20, obstacles_min=10, obstacles_max=20, speed_min=1.0, speed_max=2.0),
)
"""The paper's Table III (lfh-cp-paper.tex, tab::dynabarn_parameters), 60 worlds."""


class DynabarnConfig(StrictModel):
    """Parameters of the DynaBARN-like generator (see the module notes for each source)."""

    seed: int = Field(0, ge=0, description="Generator seed; world i draws from SeedSequence([seed, i]).")
    tiers: tuple[Tier, ...] = Field(
        PAPER_TIERS,
        min_length=1,
        strict=False,
        description="Rows of worlds to make, in order (paper Table III).",
    )
    order_min: int = Field(
        1, ge=1, le=6, description="Lowest polynomial order of a path (docs/method.md section 11: 1-2)."
    )
    order_max: int = Field(2, ge=1, le=6, description="Highest polynomial order of a path.")
    speed_std_min: float = Field(
        0.05,
        gt=0,
        le=10,
        description="Smallest per-obstacle spread of segment speeds (m/s; DynaBARN II port example).",
    )
    speed_std_max: float = Field(
        0.20, gt=0, le=10, description="Largest per-obstacle spread of segment speeds (m/s)."
    )
    speed_step: float = Field(
        0.1, gt=0, le=1, description="Grid of segment speeds (m/s; polynomial_fit.py calc_time: 0.1)."
    )
    radius: float = Field(0.5, gt=0, le=5, description="Obstacle radius (m; DynaBARN: 0.5).")
    start_clearance_m: float = Field(
        0.5, ge=0, le=5, description="No obstacle this close to the robot's footprint at t = 0 (m)."
    )
    max_tries: int = Field(
        1000, ge=1, le=1_000_000, description="Paths drawn per obstacle before giving up (tries)."
    )

    @model_validator(mode="after")
    def _ordered(self) -> DynabarnConfig:
        if self.order_min > self.order_max or self.speed_std_min > self.speed_std_max:
            raise ValueError("order_min <= order_max and speed_std_min <= speed_std_max are required")
        return self


def dynabarn_walls() -> list[Wall]:
    """DynaBARN's three walls: 0.5 m thick at x = -10 (20 m long) and at y = +-10 (20 m long)."""
    h, t = ARENA_HALF, WALL_THICKNESS / 2
    return [
        Wall(x_min=-h - t, y_min=-h, x_max=-h + t, y_max=h),
        Wall(x_min=-h, y_min=h - t, x_max=h, y_max=h + t),
        Wall(x_min=-h, y_min=-h - t, x_max=h, y_max=-h + t),
    ]


def generate_worlds(config: DynabarnConfig | None = None) -> WorldsFile:
    """The worlds of every tier row in order, named ``world_0`` ... (deterministic for the config;
    default: the paper's tiers, seed 0)."""
    config = config or DynabarnConfig()
    worlds, index = [], 0
    for tier in config.tiers:
        for _ in range(tier.worlds):
            rng = np.random.default_rng([config.seed, index])
            worlds.append(_world(f"world_{index}", tier, config, rng))
            index += 1
    source = f"dynabarn-like generator, seed {config.seed}: " + config.model_dump_json()
    return WorldsFile(source=source, worlds=worlds)


def _world(name: str, tier: Tier, config: DynabarnConfig, rng: np.random.Generator) -> World:
    """One world of ``tier``: its obstacle count, then one clear path per obstacle."""
    start = Pose(x=ARENA_HALF + 1.0, y=0.0, yaw=math.pi)
    count = int(rng.integers(tier.obstacles_min, tier.obstacles_max + 1))
    obstacles = [_obstacle(tier, config, rng, start) for _ in range(count)]
    return World(
        name=name,
        tier=tier.name,
        start=start,
        goal=Point(x=-ARENA_HALF + 1.0, y=0.0),
        walls=dynabarn_walls(),
        obstacles=obstacles,
    )


def _obstacle(tier: Tier, config: DynabarnConfig, rng: np.random.Generator, start: Pose) -> Obstacle:
    """A timed path whose first keyframe is at least ``start_clearance_m`` from the robot's footprint."""
    pose = np.array([[start.x, start.y, start.yaw]])
    for _ in range(config.max_tries):
        points = polynomial_path(rng, int(rng.integers(config.order_min, config.order_max + 1)))
        if points is None:
            continue
        gap = box_circle_gaps(
            pose, JACKAL_LENGTH / 2, JACKAL_WIDTH / 2, points[None, :1], np.array([config.radius])
        )
        if gap[0, 0] < config.start_clearance_m:
            continue
        times = segment_times(points, rng, tier, config)
        frames = [(round(float(t), 3), float(x), float(y)) for t, (x, y) in zip(times, points)]
        return Obstacle(radius=config.radius, loop_s=frames[-1][0], keyframes=frames)
    raise InputError(
        "dynabarn-like",
        "start_clearance_m",
        f"no obstacle path of {config.max_tries} tries starts {config.start_clearance_m} m clear of the robot",
        "lower start_clearance_m or raise max_tries",
    )


def polynomial_path(rng: np.random.Generator, order: int) -> np.ndarray | None:
    """Waypoints (P, 2) m of a random polynomial across the square, border to border, in a random
    direction; None when the draw is degenerate (repeated x, or fewer than two points inside)."""
    fit_x = rng.integers(-10, 11, order + 1).astype(np.float64)
    fit_y = rng.integers(-10, 11, order + 1).astype(np.float64)
    if len(np.unique(fit_x)) < order + 1:
        return None
    coefficients = np.linalg.solve(np.vander(fit_x, order + 1), fit_y)  # highest power first, exact fit
    # Collinear points leave leading coefficients of rounding noise, whose huge roots would drown
    # the real crossings: drop them.
    scale = np.abs(coefficients).max()
    while len(coefficients) > 1 and abs(coefficients[0]) <= 1e-9 * scale:
        coefficients = coefficients[1:]
    h = ARENA_HALF
    xs: list[np.ndarray] = [np.linspace(-h, h, 10), fit_x, np.array([-h, h])]
    for level in (-h, h):
        shifted = coefficients.copy()
        shifted[-1] -= level
        roots = np.roots(shifted) if len(shifted) > 1 else np.zeros(0)
        xs.append(roots.real[np.abs(roots.imag) < 1e-9])
    x = np.concatenate(xs)
    y = np.polyval(coefficients, x)
    inside = (np.abs(x) <= h + 1e-9) & (np.abs(y) <= h + 1e-9)
    points = np.unique(np.round(np.column_stack([x[inside], np.clip(y[inside], -h, h)]), 2), axis=0)
    if len(points) < 2:
        return None
    points = points[np.argsort(points[:, 0], kind="stable")]
    return points[::-1].copy() if rng.random() < 0.5 else points


def segment_times(
    points: np.ndarray, rng: np.random.Generator, tier: Tier, config: DynabarnConfig
) -> np.ndarray:
    """Keyframe times (P,) s from 0: each segment's length over a speed drawn from the tier's grid
    with normal weights around this obstacle's mean speed (DynaBARN's ``calc_time``)."""
    speeds = (
        np.arange(round((tier.speed_max - tier.speed_min) / config.speed_step) + 1) * config.speed_step
        + tier.speed_min
    )
    mean = round(rng.uniform(tier.speed_min, tier.speed_max), 1)
    std = round(rng.uniform(config.speed_std_min, config.speed_std_max), 2)
    weights = np.exp(-0.5 * ((speeds - mean) / std) ** 2)
    drawn = rng.choice(speeds, size=len(points) - 1, p=weights / weights.sum())
    lengths = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(lengths / drawn)])
