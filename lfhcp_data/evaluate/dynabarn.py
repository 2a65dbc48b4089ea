"""A seeded generator of DynaBARN-like worlds: the public generator's procedure, the paper's Table III tiers.

The procedure is DynaBARN's (``aninair1905/DynaBARN``), step by step:

- **A path** (``polynomial_fit.py:16-141``, ``get_random_traj_points``): order + 1 random integer
  points of [-10, 10]^2 (:16-29; repeated x allowed), a least-squares polynomial y = p(x) of that
  order through them (``np.polyfit``, :35); candidate points are p at x = linspace(-10, 10, 10)
  (:38-39), the integer points themselves, as drawn (off the curve where x repeats), the crossings
  of y = +10 and of y = -10, each level only when all its roots are real (:41-65), and (+-10, p(+-10))
  (:67-80); the ones inside the square are kept, duplicates dropped and sorted by x (:86-94).
  Points on the square's border are set apart: the lowest-x one starts the path, the highest-x one
  ends it, the others are dropped; a path with fewer than two border points gets random points on
  the border (:96-129). The path is reversed with probability 1/2 (:131-133).
- **Its timing** (``polynomial_fit.py:143-161``, ``calc_time``; ``create_plugin_polynomial.py:153-162``):
  the order is ``random.randint(min_order, max_order)`` (both ends in); the obstacle's mean speed
  ``round(U(min, max), 1)`` and spread ``round(U(std_min, std_max), 2)``; each segment's speed is
  drawn from ``np.arange(min, max, 0.1)`` with the weights of a normal density around the mean, and
  keyframe times are distance over speed.
- **The plugin** (``create_plugin_polynomial.py:30, 54-59, 204``): keyframes printed ``%.2f`` (time
  and position), a looping PoseAnimation whose length is the last keyframe time less the first.
  Gazebo plays it as a Catmull-Rom spline in the keyframe index (``interpolation = "gazebo"``,
  ``lfhcp_data/kernels/sim/keyframes.py``).
- **The worlds** (``create_plugin_polynomial.py:198-241``): a library of 200 paths made with one
  tier's parameters, then each world takes ``np.random.randint(min_object, max_object)`` distinct
  paths of it (``random.sample``). The 0.5 m cylinders (:108), the three 0.5 m walls of
  ``base_boilerplate.world`` (centres (-10, 0), (0, +-10)) and the open x = +10 side are DynaBARN's.

Where the public code and the paper's Table III differ, both are options (``bounds``): DynaBARN's
``np.random.randint`` (``create_plugin_polynomial.py:234``) and ``np.arange``
(``polynomial_fit.py:144``) leave a range's top out (an easy world has 5-9 obstacles, speeds
0.5-0.9 m/s), Table III prints closed ranges ([5, 10], [0.5, 1.0]). The default, ``public``, is
what the released worlds were made with. The paper prints the first medium row's speeds as
"[1.0, 0.5]", read as 1.0-2.0 here (docs/method.md section 11).

Neither the paper nor the public code gives the polynomial orders or the speed spread. The orders
per row are those of the released worlds' obstacles (``Akumar201/DynaBARN``
``dyna_barn/ros2_pkg/ws/src/dynabarn2/data/dynabarn_classic_trajectories.json``, the keyframes of
the release's ``all_cylinder_plugins``: counting each path's integer points gives order + 1): the
``easylibobs`` paths (the easy worlds and the slow medium row) are of order 1-2, the
``mediumlibobs`` ones 2-4 and the ``hardlibobs`` ones 3-5, and a hard world mixes the last two
(``worlds/dynabarn/world_45.sdf``), so the hard row draws 2-5. The spread's default 0.05-0.20 m/s is
the range of the same port's example (``generate_polynomial.py``).

Departures, on purpose: one ``numpy`` generator per library and per world, seeded from ``seed``,
stands for DynaBARN's global ``random`` and ``np.random`` state; a keyframe whose time rounds to
its predecessor's is dropped (the worlds format needs strictly increasing times) and a path of
fewer than two keyframes is drawn again; no library path may start within ``start_clearance_m``
of the robot's footprint (drawn again; each trial's start time is drawn clear of the start too).
"""

from __future__ import annotations

import math
import warnings
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from lfhcp_data.config.base import StrictModel
from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.worlds import Keyframe, Obstacle, Point, Pose, Wall, World, WorldsFile
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH, box_circle_gaps

ARENA_HALF = 10.0
WALL_THICKNESS = 0.5
#: Paths a library holds (create_plugin_polynomial.py:198: ``for i in range(200)``).
LIBRARY_SIZE = 200
#: x of the polynomial's sample points (polynomial_fit.py:38).
SAMPLE_X = np.linspace(-ARENA_HALF, ARENA_HALF, 10)


class Tier(StrictModel):
    """One row of the paper's Table III (worlds, obstacles, speeds) with its path orders."""

    name: str = Field(min_length=1, description="Tier label written into each world (easy, medium, hard).")
    worlds: int = Field(ge=1, le=10_000, description="Worlds of this row (worlds).")
    obstacles_min: int = Field(ge=0, le=1000, description="Fewest obstacles in a world (obstacles).")
    obstacles_max: int = Field(
        ge=0,
        le=1000,
        description="Range top of the obstacle count (obstacles; left out under bounds=public).",
    )
    speed_min: float = Field(gt=0, le=20, description="Slowest segment and mean speed (m/s).")
    speed_max: float = Field(
        gt=0, le=20, description="Range top of the segment speeds (m/s; left out under bounds=public)."
    )
    order_min: int = Field(ge=1, le=8, description="Lowest polynomial order of a path (random.randint).")
    order_max: int = Field(ge=1, le=8, description="Highest polynomial order of a path (random.randint).")

    @model_validator(mode="after")
    def _ordered(self) -> Tier:
        if (
            self.obstacles_min > self.obstacles_max
            or self.speed_min > self.speed_max
            or self.order_min > self.order_max
        ):
            raise ValueError("each min must be at most its max (obstacles, speed, order)")
        return self


PAPER_TIERS = (
    Tier(
        name="easy",
        worlds=20,
        obstacles_min=5,
        obstacles_max=10,
        speed_min=0.5,
        speed_max=1.0,
        order_min=1,
        order_max=2,
    ),
    Tier(
        name="medium",
        worlds=10,
        obstacles_min=5,
        obstacles_max=10,
        speed_min=1.0,
        speed_max=2.0,
        order_min=2,
        order_max=4,
    ),
    Tier(
        name="medium",
        worlds=10,
        obstacles_min=10,
        obstacles_max=20,
        speed_min=0.5,
        speed_max=1.0,
        order_min=1,
        order_max=2,
    ),
    Tier(
        name="hard",
        worlds=20,
        obstacles_min=10,
        obstacles_max=20,
        speed_min=1.0,
        speed_max=2.0,
        order_min=2,
        order_max=5,
    ),
)
"""The paper's Table III (lfh-cp-paper.tex, tab::dynabarn_parameters), 60 worlds, with the orders
of the released worlds' path libraries (module notes)."""


class DynabarnConfig(StrictModel):
    """Parameters of the DynaBARN-like generator (see the module notes for each source)."""

    seed: int = Field(
        0, ge=0, description="Generator seed; library r draws from [seed, 0, r], world i from [seed, 1, i]."
    )
    tiers: tuple[Tier, ...] = Field(
        PAPER_TIERS,
        min_length=1,
        strict=False,
        description="Rows of worlds to make, in order (paper Table III).",
    )
    bounds: Literal["public", "paper"] = Field(
        "public",
        description="public: a range's top is left out of the obstacle counts and the speed grid, as DynaBARN's "
        "np.random.randint and np.arange do; paper: Table III's ranges, both ends in.",
    )
    interpolation: Literal["gazebo", "linear"] = Field(
        "gazebo",
        description="How the obstacles are played: gazebo (DynaBARN's PoseAnimation) or linear in time.",
    )
    library_size: int = Field(
        LIBRARY_SIZE,
        ge=1,
        le=100_000,
        description="Paths made per tier row, that its worlds sample from (paths; create_plugin_polynomial.py: 200).",
    )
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
        0.5, ge=0, le=5, description="No path starts this close to the robot's footprint (m)."
    )
    max_tries: int = Field(
        1000, ge=1, le=1_000_000, description="Paths drawn per library entry before giving up (tries)."
    )

    @model_validator(mode="after")
    def _consistent(self) -> DynabarnConfig:
        if self.speed_std_min > self.speed_std_max:
            raise ValueError("speed_std_min <= speed_std_max is required")
        for i, tier in enumerate(self.tiers):
            if self.bounds == "public" and (
                tier.obstacles_min >= tier.obstacles_max or tier.speed_min >= tier.speed_max
            ):
                raise ValueError(
                    f"tiers[{i}]: under bounds=public a range's top is left out, so each min must be below its max"
                )
            if obstacles_top(tier, self.bounds) > self.library_size:
                raise ValueError(f"tiers[{i}]: a world may take more obstacles than library_size holds")
        return self


def obstacles_top(tier: Tier, bounds: str) -> int:
    """The most obstacles a world of ``tier`` can have under ``bounds``."""
    return tier.obstacles_max - 1 if bounds == "public" else tier.obstacles_max


def speed_grid(tier: Tier, config: DynabarnConfig) -> np.ndarray:
    """The segment speeds (S,) m/s a segment may take: ``np.arange(min, max, step)`` as
    polynomial_fit.py:144 (public; its floating-point length keeps the top now and then, as
    DynaBARN's: np.arange(1.0, 1.1, 0.1) is [1.0, 1.1]), or the grid with both ends (paper)."""
    if config.bounds == "public":
        return np.arange(tier.speed_min, tier.speed_max, config.speed_step)
    steps = round((tier.speed_max - tier.speed_min) / config.speed_step)
    return tier.speed_min + np.arange(steps + 1) * config.speed_step


def dynabarn_walls() -> list[Wall]:
    """DynaBARN's three walls: 0.5 m thick at x = -10 (20 m long) and at y = +-10 (20 m long)."""
    h, t = ARENA_HALF, WALL_THICKNESS / 2
    return [
        Wall(x_min=-h - t, y_min=-h, x_max=-h + t, y_max=h),
        Wall(x_min=-h, y_min=h - t, x_max=h, y_max=h + t),
        Wall(x_min=-h, y_min=-h - t, x_max=h, y_max=-h + t),
    ]


def dynabarn_start() -> Pose:
    """The robot's start: (11, 0) facing -x (docs/method.md section 11)."""
    return Pose(x=ARENA_HALF + 1.0, y=0.0, yaw=math.pi)


def generate_worlds(config: DynabarnConfig | None = None) -> WorldsFile:
    """The worlds of every tier row in order, named ``world_0`` ... (deterministic for the config;
    default: the paper's tiers, seed 0)."""
    config = config or DynabarnConfig()
    worlds, index = [], 0
    for row, tier in enumerate(config.tiers):
        library = path_library(tier, config, np.random.default_rng([config.seed, 0, row]))
        for _ in range(tier.worlds):
            rng = np.random.default_rng([config.seed, 1, index])
            worlds.append(_world(f"world_{index}", tier, config, library, rng))
            index += 1
    source = (
        f"dynabarn-like generator, seed {config.seed}, bounds {config.bounds}, "
        f"interpolation {config.interpolation}, library {config.library_size}, tiers "
        + "; ".join(
            f"{t.name} {t.worlds}x obstacles {t.obstacles_min}-{t.obstacles_max} speed {t.speed_min}-"
            f"{t.speed_max} order {t.order_min}-{t.order_max}"
            for t in config.tiers
        )
    )
    return WorldsFile(source=source[:1000], worlds=worlds)


def _world(
    name: str, tier: Tier, config: DynabarnConfig, library: list[Obstacle], rng: np.random.Generator
) -> World:
    """One world of ``tier``: its obstacle count (create_plugin_polynomial.py:234), then that many
    distinct paths of the row's library (:235, ``random.sample``)."""
    count = int(rng.integers(tier.obstacles_min, obstacles_top(tier, config.bounds) + 1))
    chosen = rng.choice(len(library), size=count, replace=False)
    return World(
        name=name,
        tier=tier.name,
        start=dynabarn_start(),
        goal=Point(x=-ARENA_HALF + 1.0, y=0.0),
        walls=dynabarn_walls(),
        obstacles=[library[int(i)] for i in chosen],
    )


def path_library(tier: Tier, config: DynabarnConfig, rng: np.random.Generator) -> list[Obstacle]:
    """``library_size`` timed paths made with ``tier``'s parameters (create_plugin_polynomial.py:198-209)."""
    start = dynabarn_start()
    pose = np.array([[start.x, start.y, start.yaw]])
    speeds = speed_grid(tier, config)
    library = []
    for _ in range(config.library_size):
        for _ in range(config.max_tries):
            order = int(rng.integers(tier.order_min, tier.order_max + 1))
            try:
                points = polynomial_path(rng, order)
            except np.linalg.LinAlgError:  # every x the same: redrawn, as create_plugin_polynomial.py:151-158
                continue
            gap = box_circle_gaps(
                pose, JACKAL_LENGTH / 2, JACKAL_WIDTH / 2, points[None, :1], np.array([config.radius])
            )
            if gap[0, 0] < config.start_clearance_m:
                continue
            frames = plugin_keyframes(points, segment_times(points, rng, speeds, tier, config))
            if len(frames) >= 2:
                library.append(
                    Obstacle(
                        radius=config.radius,
                        loop_s=frames[-1][0],
                        interpolation=config.interpolation,
                        keyframes=frames,
                    )
                )
                break
        else:
            raise InputError(
                "dynabarn-like",
                "start_clearance_m",
                f"no path of {config.max_tries} tries starts {config.start_clearance_m} m clear of the robot",
                "lower start_clearance_m or raise max_tries",
            )
    return library


def polynomial_path(rng: np.random.Generator, order: int) -> np.ndarray:
    """Waypoints (P, 2) m of one random path across the square, as ``get_random_traj_points``
    makes them (polynomial_fit.py:30-141; the module notes list the steps). Raises LinAlgError when
    every integer point has x = 0 (the least-squares fit fails there, as DynaBARN's does)."""
    h = ARENA_HALF
    fit_x = rng.integers(-10, 11, order + 1).astype(np.float64)
    fit_y = rng.integers(-10, 11, order + 1).astype(np.float64)
    if not fit_x.any():  # np.polyfit scales its columns by their norms: all x = 0 fails in its lstsq
        raise np.linalg.LinAlgError("every integer point has x = 0")
    with warnings.catch_warnings():  # repeated x: np.polyfit warns that the fit is poorly conditioned
        warnings.simplefilter("ignore", np.exceptions.RankWarning)
        p = np.poly1d(np.polyfit(fit_x, fit_y, order))
    xs, ys = [SAMPLE_X, fit_x], [p(SAMPLE_X), fit_y]
    for level in (h, -h):  # the crossings of y = level, only when every root is real (:50-65)
        roots = (p - level).roots
        if not roots.imag.any():
            xs.append(roots.real)
            ys.append(np.full(len(roots), level))
    xs.append(np.array([h, -h]))
    ys.append(np.array([p(h), p(-h)]))
    x, y = np.concatenate(xs), np.concatenate(ys)
    inside = (-h <= x) & (x <= h) & (-h <= y) & (y <= h)
    seen: set[tuple[float, float]] = set()
    unique = []
    for point in zip(x[inside].tolist(), y[inside].tolist()):
        if point not in seen:
            seen.add(point)
            unique.append(point)
    unique.sort(key=lambda q: q[0])  # stable: points of equal x keep the order above (:94)
    border = [q for q in unique if abs(q[0]) == h or abs(q[1]) == h]
    normal = [q for q in unique if not (abs(q[0]) == h or abs(q[1]) == h)]
    while len(border) < 2:  # (:107-119)
        r = float(rng.uniform(-h, h))
        side = float(rng.choice([-h, h]))
        border.append((side, r) if rng.random() < 0.5 else (r, side))
    border.sort(key=lambda q: q[0])
    path = [border[0], *normal, border[-1]]  # the border points between the ends are dropped (:120-129)
    if rng.random() < 0.5:  # (:131-133)
        path.reverse()
    return np.array(path, dtype=np.float64)


def segment_times(
    points: np.ndarray, rng: np.random.Generator, speeds: np.ndarray, tier: Tier, config: DynabarnConfig
) -> np.ndarray:
    """Keyframe times (P,) s from 0: each segment's length over a speed drawn from ``speeds`` (S,)
    m/s with normal weights around this obstacle's mean speed (``calc_time``,
    polynomial_fit.py:143-161; mean and spread as create_plugin_polynomial.py:160-161)."""
    mean = round(float(rng.uniform(tier.speed_min, tier.speed_max)), 1)
    std = round(float(rng.uniform(config.speed_std_min, config.speed_std_max)), 2)
    z2 = ((speeds - mean) / std) ** 2
    weights = np.exp(-0.5 * (z2 - z2.min()))  # the normal density's shape, scaled against underflow
    drawn = rng.choice(speeds, size=len(points) - 1, p=weights / weights.sum())
    lengths = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(lengths / drawn)])


def plugin_keyframes(points: np.ndarray, times: np.ndarray) -> list[Keyframe]:
    """Keyframes [t, x, y] as the plugin prints them, each number to 0.01 (``%.2f``,
    create_plugin_polynomial.py:54-59), less any whose time does not exceed the previous one's."""
    frames: list[Keyframe] = []
    for time, (x, y) in zip(times.tolist(), points.tolist()):
        t = round(time - times[0], 2)
        if frames and t <= frames[-1][0]:
            continue
        frames.append((t, round(x, 2) + 0.0, round(y, 2) + 0.0))  # + 0.0: no negative zero
    return frames
