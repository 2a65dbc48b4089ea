"""2D LiDAR rendering of circles and ellipses (docs/method.md section 7), vectorised and culled.

A scan is ``n_beams`` rays from the sensor at angles ``linspace(-fov/2, fov/2, n_beams)`` relative
to its yaw, both ends included (720 beams over 270 degrees by default, so no beam points exactly
straight ahead). A beam's range is the smallest non-negative ``t`` with the point ``o + t u`` on an
obstacle's boundary, or ``max_range`` where it hits nothing within ``max_range``. A sensor on or
inside an obstacle is enclosed by solid matter and reads 0 on every beam (the public code returned
the exit distance instead).

Culling: an obstacle at distance ``d`` and bearing ``beta`` in the sensor frame whose bounding
circle has radius ``R`` can only touch the beams within ``beta +- asin(R / d)``: a contiguous run
of beam indices, plus a second run where that interval wraps past +-180 degrees into the far end
of the field of view. Obstacles beyond ``max_range + R`` are dropped. Only the touched
(scan, obstacle, beam) pairs are intersected, as flat arrays built with ``np.repeat`` and reduced
per beam with ``np.fmin.at`` (misses are NaN, which ``fmin`` skips), in blocks of scans whose
arrays stay in the CPU cache. ``benchmarks/render.py`` times this kernel against the public code's
per-beam loop (``lfhcp_data.testing.peers.loop_renderer``) on 27 circles per scan, one core; docs/benchmarks.md
lists its result (about 39,000 against about 22 scans/s per core, some 1,700 times faster).
Ellipses cost more per intersected pair than circles. A torch version of the same algorithm and
the unculled dense form in numpy were both slower in development; no benchmark of them is kept.

Scans are returned as float32 metres (:func:`render_scans`) or, as dataset v1 stores them, as
uint16 millimetres (:func:`render_scans_mm`, which quantises block by block, so a shard never
exists as float ranges in memory).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from functools import lru_cache

import numpy as np

from lfhcp_data.kernels.frames import to_robot_frame
from lfhcp_data.kernels.sensor import FOV_DEG, MAX_RANGE, N_BEAMS

# Widen each beam-index window by this fraction of a beam so that rounding in asin / atan2 never
# culls a beam that the exact intersection test hits (a tangent beam at the window's edge).
_CULL_SLACK = 1e-6
# Scans rendered together: small enough that, with 27 obstacles each, a block's per-pair arrays
# (tens of thousands of elements) stay in the L2 cache, large enough to amortise numpy's per-call
# overhead. Also the unit of quantisation in ``render_scans_mm``, so it bounds that function's memory.
_SCANS_PER_BLOCK = 64


def beam_angles(n_beams: int = N_BEAMS, fov_deg: float = FOV_DEG) -> np.ndarray:
    """Beam angles (rad) relative to the sensor yaw, evenly from -fov/2 to +fov/2: shape (n_beams,)."""
    _check_beams(n_beams, fov_deg)
    half = np.deg2rad(fov_deg) / 2
    return np.linspace(-half, half, n_beams)


def quantise_mm(ranges: np.ndarray, max_range: float = MAX_RANGE) -> np.ndarray:
    """Ranges (any shape, m) as uint16 millimetres of the same shape, as dataset v1 stores scans.

    Rounds to the nearest millimetre (half to even) and clips to [0, max_range * 1000], so
    ``max_range`` (5000 for 5 m) means no return.
    """
    return _quantise(ranges, _mm_top(max_range))


def _mm_top(max_range: float) -> int:
    """``max_range`` in whole millimetres, or ValueError if that does not fit a uint16."""
    top = round(max_range * 1000)
    if not 0 < top <= np.iinfo(np.uint16).max:
        raise ValueError(f"max_range must be in (0, 65.535] m for uint16 millimetres, got {max_range}")
    return top


def _quantise(ranges: np.ndarray, top: int) -> np.ndarray:
    """``quantise_mm`` with the millimetre ceiling ``top`` already checked."""
    ranges = np.asarray(ranges, dtype=np.float64)
    if np.isnan(ranges).any():
        raise ValueError("ranges contain NaN; a range is a distance in metres")
    return np.clip(np.rint(ranges * 1000), 0, top).astype(np.uint16)


def render_scans(
    poses: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray | None = None,
    *,
    n_beams: int = N_BEAMS,
    fov_deg: float = FOV_DEG,
    max_range: float = MAX_RANGE,
    semi_axes: np.ndarray | None = None,
    ellipse_yaw: np.ndarray | None = None,
) -> np.ndarray:
    """Render one LiDAR scan per sensor pose: ranges (S, n_beams) float32, metres.

    poses: (S, 3) sensor x, y, yaw (rad) in the window frame.
    centres: (S, K, 2) obstacle centres in the same frame at each scan's time; a row holding NaN
        is an empty slot and is ignored.
    radii: (K,) or (S, K) circle radii (m), for circles.
    semi_axes: (K, 2) or (S, K, 2) ellipse semi-axes (m) along the ellipse's own x and y, for
        ellipses, in place of ``radii``.
    ellipse_yaw: (K,) or (S, K) orientation (rad) of each ellipse's x axis in the window frame;
        0 when omitted.
    Radii, semi-axes and yaws of empty slots are never read, so they may be NaN.
    """
    n_scans, blocks = _render_blocks(
        poses, centres, radii, n_beams, fov_deg, max_range, semi_axes, ellipse_yaw
    )
    scans = np.empty((n_scans, n_beams), dtype=np.float32)
    for block, ranges in blocks:
        scans[block] = ranges
    return scans


def render_scans_mm(
    poses: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray | None = None,
    *,
    n_beams: int = N_BEAMS,
    fov_deg: float = FOV_DEG,
    max_range: float = MAX_RANGE,
    semi_axes: np.ndarray | None = None,
    ellipse_yaw: np.ndarray | None = None,
) -> np.ndarray:
    """``quantise_mm(render_scans(...), max_range)`` bit for bit, (S, n_beams) uint16 mm, in less memory.

    Arguments as :func:`render_scans`. Each block of scans is rounded to float32 and quantised as
    soon as it is rendered, so besides the uint16 output only one block's arrays are ever held (not
    the float32 ranges of every scan and their float64 temporaries).
    """
    n_scans, blocks = _render_blocks(
        poses, centres, radii, n_beams, fov_deg, max_range, semi_axes, ellipse_yaw
    )
    top = _mm_top(max_range)
    scans = np.empty((n_scans, n_beams), dtype=np.uint16)
    for block, ranges in blocks:
        scans[block] = _quantise(ranges.astype(np.float32), top)
    return scans


def _render_blocks(
    poses: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray | None,
    n_beams: int,
    fov_deg: float,
    max_range: float,
    semi_axes: np.ndarray | None,
    ellipse_yaw: np.ndarray | None,
) -> tuple[int, Iterator[tuple[slice, np.ndarray]]]:
    """Check a scene (see :func:`render_scans`) now; return its number of scans S and an iterator
    over its blocks, each (rows, ranges): a slice of the S scans and their ranges float64."""
    _check_beams(n_beams, fov_deg)
    if not (np.isfinite(max_range) and max_range > 0):
        raise ValueError(f"max_range must be a positive number of metres, got {max_range}")
    poses, centres = _check_scene(poses, centres)
    occupied = ~np.isnan(centres).any(axis=2)
    sk = centres.shape[:2]
    sizes: tuple[np.ndarray, ...]
    if radii is not None and semi_axes is None:
        if ellipse_yaw is not None:
            raise ValueError("ellipse_yaw applies to ellipses: give semi_axes instead of radii")
        sizes = (_per_scan(radii, "radii", sk, (), occupied),)
    elif semi_axes is not None and radii is None:
        yaw = np.zeros(sk)
        if ellipse_yaw is not None:
            yaw = _per_scan(ellipse_yaw, "ellipse_yaw", sk, (), occupied, positive=False)
        sizes = (_per_scan(semi_axes, "semi_axes", sk, (2,), occupied), yaw)
    else:
        raise ValueError("give exactly one of radii (circles) and semi_axes (ellipses)")
    return len(poses), _blocks_of(poses, centres, occupied, sizes, n_beams, fov_deg, max_range)


def _blocks_of(
    poses: np.ndarray,
    centres: np.ndarray,
    occupied: np.ndarray,
    sizes: tuple[np.ndarray, ...],
    n_beams: int,
    fov_deg: float,
    max_range: float,
) -> Iterator[tuple[slice, np.ndarray]]:
    """The blocks of :func:`_render_blocks`, rendered one at a time as they are asked for."""
    for a in range(0, len(poses), _SCANS_PER_BLOCK):
        block = slice(a, a + _SCANS_PER_BLOCK)
        sizes_block = [v[block] for v in sizes]
        yield (
            block,
            _render_block(
                poses[block], centres[block], occupied[block], sizes_block, n_beams, fov_deg, max_range
            ),
        )


def _render_block(
    poses: np.ndarray,
    centres: np.ndarray,
    occupied: np.ndarray,
    sizes: list[np.ndarray],
    n_beams: int,
    fov_deg: float,
    max_range: float,
) -> np.ndarray:
    """Ranges (B, n_beams) float64 of a block of B checked scans.

    poses (B, 3), centres (B, K, 2), occupied (B, K); sizes is [radii (B, K)] for circles or
    [semi-axes (B, K, 2), ellipse yaw in the window frame (B, K)] for ellipses.
    """
    # Obstacle centres in the sensor frame (x ahead, y to the left): (B, K) each.
    dx = centres[..., 0] - poses[:, None, 0]
    dy = centres[..., 1] - poses[:, None, 1]
    ahead, left = to_robot_frame(dx, dy, poses[:, 2:3])
    x = np.where(occupied, ahead, 0.0)
    y = np.where(occupied, left, 0.0)
    dist = np.hypot(x, y)
    hit: Callable[..., np.ndarray]
    if len(sizes) == 1:
        (bound,) = sizes
        fields, inside = _circle_fields(x, y, dist, bound)
        hit = _circle_hits
    else:
        axes, yaw = sizes
        bound = axes.max(axis=2)
        fields, inside = _ellipse_fields(x, y, axes, yaw - poses[:, 2:3])
        hit = _ellipse_hits

    lo, count = _beam_windows(x, y, dist, bound, occupied & ~inside, n_beams, fov_deg, max_range)
    scan, slot, part = np.nonzero(count)
    lo, n = lo[scan, slot, part], count[scan, slot, part]
    beam = np.repeat(lo - (np.cumsum(n) - n), n)
    beam += np.arange(beam.size)
    cos_beam, sin_beam = _beam_table(n_beams, fov_deg)
    # The gathers are fresh arrays, so the hit functions may overwrite them.
    t = hit(cos_beam[beam], sin_beam[beam], *np.repeat(fields[:, scan, slot], n, axis=1))
    beam += np.repeat(scan * n_beams, n)
    flat = np.full(len(poses) * n_beams, max_range)
    np.fmin.at(flat, beam, t)
    ranges = flat.reshape(len(poses), n_beams)
    ranges[(occupied & inside).any(axis=1)] = 0.0
    return ranges


def _check_scene(poses: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses (S, 3) and centres (S, K, 2) as float64, or ValueError naming what is wrong."""
    poses = np.asarray(poses, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise ValueError(f"poses must have shape (S, 3) (x, y, yaw), got {poses.shape}")
    if not np.isfinite(poses).all():
        raise ValueError("poses must be finite")
    if centres.ndim != 3 or centres.shape[0] != len(poses) or centres.shape[2] != 2:
        raise ValueError(f"centres must have shape (S={len(poses)}, K, 2), got {centres.shape}")
    if np.isinf(centres).any():
        raise ValueError("centres must be finite or NaN (NaN marks an empty slot), not infinite")
    return poses, centres


def _check_beams(n_beams: int, fov_deg: float) -> None:
    """ValueError unless there are at least 2 beams over a field of view in (0, 360] degrees."""
    if not isinstance(n_beams, (int, np.integer)) or n_beams < 2:
        raise ValueError(f"n_beams must be an integer of at least 2, got {n_beams}")
    if not 0 < fov_deg <= 360:
        raise ValueError(f"fov_deg must be in (0, 360], got {fov_deg}")


@lru_cache(maxsize=8)
def _beam_table(n_beams: int, fov_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Cosines and sines of the beam angles, each (n_beams,)."""
    angles = beam_angles(n_beams, fov_deg)
    return np.cos(angles), np.sin(angles)


def _per_scan(
    value: np.ndarray,
    name: str,
    sk: tuple[int, int],
    tail: tuple[int, ...],
    occupied: np.ndarray,
    *,
    positive: bool = True,
) -> np.ndarray:
    """Broadcast a per-obstacle (K, *tail) or per-scan (S, K, *tail) parameter to (S, K, *tail).

    Its values must be finite (and, if ``positive``, above 0) in every occupied slot (S, K).
    """
    value = np.asarray(value, dtype=np.float64)
    if value.shape not in ((sk[1], *tail), (*sk, *tail)):
        raise ValueError(f"{name} must have shape {(sk[1], *tail)} or {(*sk, *tail)}, got {value.shape}")
    value = np.broadcast_to(value, (*sk, *tail))
    used = value[occupied]
    if not np.isfinite(used).all() or (positive and (used <= 0).any()):
        kind = "positive and finite" if positive else "finite"
        raise ValueError(f"{name} must be {kind} for every occupied slot")
    # Empty slots get a harmless 1 so that no NaN reaches the culling arithmetic.
    return np.where(occupied.reshape(*sk, *(1,) * len(tail)), value, 1.0)


def _circle_fields(
    x: np.ndarray, y: np.ndarray, dist: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-obstacle inputs of ``_circle_hits`` (3, S, K) and whether the sensor is enclosed (S, K).

    Enclosed means ``dist <= r`` with the same ``dist`` the culling uses, so a circle that is not
    enclosed has a beam window narrower than 180 degrees (see ``_circle_hits``).
    """
    return np.stack([x, y, (r - dist) * (r + dist)]), dist <= r


def _circle_hits(c: np.ndarray, s: np.ndarray, x: np.ndarray, y: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Ranges (N,) of beams (cos c, sin s) to circles at sensor-frame (x, y), q = r^2 - d^2 < 0; NaN = miss.

    Each culled beam is within 90 degrees of its circle's bearing, so b = u . centre > 0 and the
    near root b - sqrt(b^2 + q) of t^2 - 2 b t - q = 0 is the hit, never negative since q < 0.
    Works in place in ``c`` and ``s``, the caller's scratch gathers (saving two allocations of the
    pair arrays), and returns ``c``.
    """
    b = c
    b *= x
    s *= y
    b += s
    disc = np.multiply(b, b, out=s)
    disc += q
    with np.errstate(invalid="ignore"):
        b -= np.sqrt(disc, out=disc)
    return b


def _ellipse_fields(
    x: np.ndarray, y: np.ndarray, axes: np.ndarray, yaw: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-obstacle inputs of ``_ellipse_hits`` (7, S, K) and whether the sensor is enclosed (S, K).

    In the frame of the ellipse scaled by its semi-axes the ellipse is the unit circle; the sensor
    sits at (ox, oy) there, and a beam of sensor-frame direction (c, s) has direction
    (c p1 + s p2, s p3 - c p4). ``yaw`` (S, K) is the ellipse's orientation in the sensor frame.
    """
    a, b = axes[..., 0], axes[..., 1]
    cos_e, sin_e = np.cos(yaw), np.sin(yaw)
    ox = -(cos_e * x + sin_e * y) / a
    oy = (sin_e * x - cos_e * y) / b
    cc = ox * ox + oy * oy - 1
    return np.stack([ox, oy, cos_e / a, sin_e / a, cos_e / b, sin_e / b, cc]), cc <= 0


def _ellipse_hits(
    c: np.ndarray,
    s: np.ndarray,
    ox: np.ndarray,
    oy: np.ndarray,
    p1: np.ndarray,
    p2: np.ndarray,
    p3: np.ndarray,
    p4: np.ndarray,
    cc: np.ndarray,
) -> np.ndarray:
    """Ranges (N,) of beams to ellipses (fields of ``_ellipse_fields``), cc > 0; NaN = miss.

    The near root of A t^2 + 2 B t + cc = 0 as cc / (sqrt(B^2 - A cc) - B), free of cancellation;
    it is a hit only when the beam approaches the ellipse (B < 0).
    """
    ux = c * p1 + s * p2
    uy = s * p3 - c * p4
    bb = ox * ux + oy * uy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = cc / (np.sqrt(bb * bb - (ux * ux + uy * uy) * cc) - bb)
    return np.where(bb < 0, t, np.nan)


def _beam_windows(
    x: np.ndarray,
    y: np.ndarray,
    dist: np.ndarray,
    bound: np.ndarray,
    usable: np.ndarray,
    n_beams: int,
    fov_deg: float,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray]:
    """First beam index and number of beams each obstacle can touch: (S, K, 2) int64 each.

    ``x``, ``y``, ``dist`` (S, K) place the obstacles in the sensor frame, ``bound`` (S, K) is the
    radius of a circle enclosing each, and ``usable`` (S, K) excludes empty slots and obstacles
    enclosing the sensor. Part 0 is the bearing window itself, part 1 the same window shifted by a
    full turn, which is where a window crossing +-180 degrees re-enters the field of view. An
    obstacle whose bounding circle holds the sensor (an ellipse seen from inside that circle but
    outside itself) gets every beam.
    """
    usable = usable & (dist - bound < max_range)
    around = dist <= bound
    half = np.deg2rad(fov_deg) / 2
    step = 2 * half / (n_beams - 1)
    bearing = np.arctan2(y, x)
    spread = np.arcsin(np.minimum(bound / np.where(around, 1.0, dist), 1.0))  # unused where around
    turn = np.where(bearing > 0, -2 * np.pi, 2 * np.pi)
    centre = np.stack([bearing, bearing + turn], axis=-1)[..., None] + half
    edges = (centre + np.stack([-spread, spread], axis=-1)[..., None, :]) / step
    lo = np.maximum(np.ceil(edges[..., 0] - _CULL_SLACK), 0)
    hi = np.minimum(np.floor(edges[..., 1] + _CULL_SLACK), n_beams - 1)
    lo[around] = [0, 0]
    hi[around] = [n_beams - 1, -1]
    count = np.where(usable[..., None], np.maximum(hi - lo + 1, 0), 0)
    return lo.astype(np.int64), count.astype(np.int64)
