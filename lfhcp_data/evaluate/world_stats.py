"""Per-tier statistics of a set of worlds, to compare two worlds files side by side (``worlds stats``).

Pure numbers: worlds come in as arrays (:class:`WorldArrays`, made from a World by
:func:`world_arrays`), a table of per-tier rows (:class:`TierRow`) comes out. What each column
measures:

- **obstacles**: obstacles per world (min, mean, max).
- **segment speed**: each keyframe segment's length over its duration, one value per segment
  (p50, p95), whatever the interpolation.
- **spline speed**: the speed the obstacle actually moves at under its own interpolation
  (``linear`` or ``gazebo``, :mod:`lfhcp_data.kernels.sim.keyframes`), sampled every ``dt_s`` over
  its loop, so weighted by time (p50, p95, max); the jump back to the first keyframe is left out.
- **path order**: the lowest degree d >= 1 of a least-squares polynomial y = p(x), or x = p(y),
  whose curve passes within ``order_tolerance_m`` of every keyframe (distance |y - p(x)| /
  sqrt(1 + p'(x)^2), to first order the distance to the curve); ``max_order + 1`` when none up to
  ``max_order`` does, 0 for a static obstacle. Keyframes only are fitted, not the segments between
  them. A straight path has order 1; a DynaBARN path through integer points of repeated x (off its
  polynomial) measures above its generating order.
- **corridor**: the robot's corridor is the band of half-width ``corridor_half_width_m`` around
  the straight segment from start to goal (default half the Jackal's width, 0.215 m: what the
  robot sweeps driving straight to the goal); an obstacle is in it when its disc overlaps the band.
  *Entering*: obstacles per world whose path, as played (sampled every ``dt_s``, and its
  keyframes), is ever in it. *Occupancy*: obstacles per world in it at once, averaged over time
  (each obstacle's share of its loop in the corridor, summed over the world's obstacles).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from lfhcp_data.config.base import StrictModel
from lfhcp_data.evaluate.worlds import World
from lfhcp_data.kernels.sim.footprint import JACKAL_WIDTH
from lfhcp_data.kernels.sim.keyframes import Tracks


class StatsSettings(StrictModel):
    """How the statistics are measured (module notes)."""

    dt_s: float = Field(0.05, gt=0, le=10, description="Sampling step of the played paths (s).")
    order_tolerance_m: float = Field(
        0.05, gt=0, le=10, description="How close a path's polynomial must pass to every keyframe (m)."
    )
    max_order: int = Field(8, ge=1, le=20, description="Highest polynomial degree tried (degree).")
    corridor_half_width_m: float = Field(
        JACKAL_WIDTH / 2,
        ge=0,
        le=100,
        description="Half-width of the robot's corridor from start to goal (m; default half the Jackal's width).",
    )


@dataclass(frozen=True)
class WorldArrays:
    """One world as the statistics need it: tier label, start (2,) and goal (2,) m, the obstacles'
    tracks (K tracks) and radii (K,) m, and each obstacle's own keyframes (M_k, 3) [t, x, y]."""

    tier: str
    start: np.ndarray
    goal: np.ndarray
    tracks: Tracks
    radii: np.ndarray
    keyframes: tuple[np.ndarray, ...]


class TierRow(StrictModel):
    """One tier's statistics (module notes say what each measures)."""

    tier: str = Field(description="Tier label (all: every world).")
    worlds: int = Field(description="Worlds of the tier.")
    interpolation: str = Field(description="The obstacles' interpolation: linear, gazebo or mixed.")
    obstacles_min: int = Field(description="Fewest obstacles in a world.")
    obstacles_mean: float = Field(description="Mean obstacles per world.")
    obstacles_max: int = Field(description="Most obstacles in a world.")
    segment_speed_p50: float = Field(description="Median keyframe segment speed (m/s).")
    segment_speed_p95: float = Field(description="95th percentile keyframe segment speed (m/s).")
    spline_speed_p50: float = Field(description="Median speed as played, over time (m/s).")
    spline_speed_p95: float = Field(description="95th percentile speed as played, over time (m/s).")
    spline_speed_max: float = Field(description="Fastest speed as played (m/s).")
    order_mean: float = Field(description="Mean path order (degree).")
    order_p50: float = Field(description="Median path order (degree).")
    order_3_plus: float = Field(description="Share of obstacles whose path order is 3 or more (0-1).")
    corridor_entering: float = Field(description="Mean obstacles per world whose path enters the corridor.")
    corridor_occupancy: float = Field(
        description="Mean obstacles per world in the corridor at once, over time."
    )


def world_arrays(world: World) -> WorldArrays:
    """The arrays of ``world`` the statistics read."""
    return WorldArrays(
        tier=world.tier,
        start=np.array([world.start.x, world.start.y]),
        goal=np.array([world.goal.x, world.goal.y]),
        tracks=world.tracks(),
        radii=world.radii(),
        keyframes=tuple(np.array(o.keyframes, dtype=np.float64).reshape(-1, 3) for o in world.obstacles),
    )


@dataclass(frozen=True)
class _Measures:
    """One world's per-obstacle numbers: segment speeds (S,) and speeds as played (T,) m/s, path
    orders (K,), interpolations, and the obstacles entering the corridor and in it at once."""

    segment: np.ndarray
    played: np.ndarray
    orders: np.ndarray
    kinds: frozenset[str]
    entering: int
    occupancy: float


def tier_table(worlds: Sequence[WorldArrays], settings: StatsSettings | None = None) -> list[TierRow]:
    """One row per tier, in the order tiers first appear, then ``all`` (when there are several)."""
    settings = settings or StatsSettings()
    measured = [(w.tier, len(w.radii), measure(w, settings)) for w in worlds]
    tiers = list(dict.fromkeys(t for t, _, _ in measured))
    rows = [tier_row(t, [(n, m) for tier, n, m in measured if tier == t]) for t in tiers]
    return [*rows, tier_row("all", [(n, m) for _, n, m in measured])] if len(tiers) > 1 else rows


def measure(w: WorldArrays, settings: StatsSettings) -> _Measures:
    """The numbers of every obstacle of ``w`` (module notes)."""
    segment, played, orders, kinds = [], [], [], set()
    entering, occupancy = 0, 0.0
    for k, frames in enumerate(w.keyframes):
        kinds.add("gazebo" if w.tracks.gazebo[k] else "linear")
        segment.append(segment_speeds(frames))
        points, speeds = played_path(w.tracks, k, settings.dt_s)
        played.append(speeds)
        orders.append(path_order(frames[:, 1:], settings.order_tolerance_m, settings.max_order))
        reach = settings.corridor_half_width_m + w.radii[k]
        covered = segment_distances(points, w.start, w.goal) < reach
        occupancy += float(covered.mean()) if len(covered) else 0.0
        entering += bool(covered.any() or (segment_distances(frames[:, 1:], w.start, w.goal) < reach).any())
    return _Measures(
        _joined(segment),
        _joined(played),
        np.array(orders, dtype=np.float64),
        frozenset(kinds),
        entering,
        occupancy,
    )


def tier_row(name: str, worlds: Sequence[tuple[int, _Measures]]) -> TierRow:
    """The row ``name`` of worlds (at least one), each its obstacle count and measures."""
    counts = np.array([n for n, _ in worlds])
    seg = _joined([m.segment for _, m in worlds])
    spl = _joined([m.played for _, m in worlds])
    order = _joined([m.orders for _, m in worlds])
    kinds = set().union(*(m.kinds for _, m in worlds))
    return TierRow(
        tier=name,
        worlds=len(worlds),
        interpolation="mixed" if len(kinds) > 1 else (kinds.pop() if kinds else "none"),
        obstacles_min=int(counts.min()),
        obstacles_mean=float(counts.mean()),
        obstacles_max=int(counts.max()),
        segment_speed_p50=_percentile(seg, 50),
        segment_speed_p95=_percentile(seg, 95),
        spline_speed_p50=_percentile(spl, 50),
        spline_speed_p95=_percentile(spl, 95),
        spline_speed_max=float(spl.max()) if len(spl) else 0.0,
        order_mean=float(order.mean()) if len(order) else 0.0,
        order_p50=_percentile(order, 50),
        order_3_plus=float((order >= 3).mean()) if len(order) else 0.0,
        corridor_entering=float(np.mean([m.entering for _, m in worlds])),
        corridor_occupancy=float(np.mean([m.occupancy for _, m in worlds])),
    )


def _joined(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def _percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else 0.0


def segment_speeds(keyframes: np.ndarray) -> np.ndarray:
    """Each segment's length over its duration (M - 1,) m/s of keyframes (M, 3) [t, x, y]."""
    step = np.diff(keyframes, axis=0)
    return np.hypot(step[:, 1], step[:, 2]) / step[:, 0]


def played_path(tracks: Tracks, k: int, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Track ``k`` as played over one loop, at the phases (j + 1/2) dt_s: positions (T, 2) m and
    speeds (T,) m/s, the same curve as :meth:`Tracks.positions` (held after a Gazebo track's last
    keyframe: speed 0)."""
    a, b = int(tracks.start[k]), int(tracks.start[k + 1])
    times, points, tangents = tracks.times[a:b], tracks.points[a:b], tracks.tangents[a:b]
    loop = float(tracks.loop[k])
    phase = (np.arange(int(np.ceil(loop / dt_s))) + 0.5) * dt_s
    phase = phase[phase < loop]
    if b - a < 2:
        return np.repeat(points[:1], len(phase), axis=0), np.zeros(len(phase))
    i = np.clip(np.searchsorted(times, phase, side="right") - 1, 0, len(times) - 2)
    held = phase >= times[-1]  # only a Gazebo track ends before its loop (a linear one is closed)
    span = times[i + 1] - times[i]
    u = np.clip((phase - times[i]) / span, 0.0, 1.0)[:, None]
    p0, p1 = points[i], points[i + 1]
    if tracks.gazebo[k]:
        m0, m1 = tangents[i], tangents[i + 1]
        position = (
            (2 * u**3 - 3 * u**2 + 1) * p0
            + (u**3 - 2 * u**2 + u) * m0
            + (-2 * u**3 + 3 * u**2) * p1
            + (u**3 - u**2) * m1
        )
        velocity = (
            (6 * u**2 - 6 * u) * p0
            + (3 * u**2 - 4 * u + 1) * m0
            + (-6 * u**2 + 6 * u) * p1
            + (3 * u**2 - 2 * u) * m1
        ) / span[:, None]
    else:
        position = p0 + u * (p1 - p0)
        velocity = (p1 - p0) / span[:, None]
    position[held] = points[-1]
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    speed[held] = 0.0
    return position, speed


def path_order(points: np.ndarray, tolerance_m: float, max_order: int) -> int:
    """The path order of keyframe points (M, 2) m (module notes): the lowest degree d >= 1 whose
    least-squares polynomial y(x) or x(y) passes within ``tolerance_m`` of every point; 0 for a
    single place, ``max_order + 1`` when no degree up to ``max_order`` fits."""
    if len(np.unique(points, axis=0)) < 2:
        return 0
    for degree in range(1, max_order + 1):
        for a, b in ((points[:, 0], points[:, 1]), (points[:, 1], points[:, 0])):
            half = np.ptp(a) / 2
            if half == 0:  # every point at one abscissa: no function of it
                continue
            u = (a - a.min()) / half - 1  # on [-1, 1], for a well-conditioned fit
            vander = np.vander(u, degree + 1)
            coefficients = np.linalg.lstsq(vander, b, rcond=None)[0]
            slope = np.polyval(np.polyder(coefficients), u) / half
            if (np.abs(b - vander @ coefficients) / np.sqrt(1 + slope**2)).max() <= tolerance_m:
                return degree
    return max_order + 1


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (P,) m of points (P, 2) to the segment from a (2,) to b (2,)."""
    ab = b - a
    length2 = float(ab @ ab)
    s = np.clip((points - a) @ ab / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(points))
    nearest = a + s[:, None] * ab
    return np.hypot(*(points - nearest).T)
