"""The ``synthetic`` source: a simulated differential-drive robot, so the pipeline runs with no data.

A Jackal-like unicycle drives from goal to goal on the plane. Each leg has its own cruise speed;
the robot steers at the goal with a proportional yaw-rate command, slows down when the goal is
far off its heading (turning in place when it is behind), brakes to a stop at some goals and
waits there. Speed and yaw rate follow their commands through a first-order lag, under the
acceleration limits, so the commands lead the motion as on a real robot. Position and heading
are integrated with the trapezoid rule, so the world-frame velocity matches central finite
differences of the position. The same seed gives the same recording, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lfhcp_data.config.ingest import IngestConfig, SyntheticConfig
from lfhcp_data.sources.odometry import Odometry
from lfhcp_data.sources.validate import Label, RawOdometry, validate

SYNTHETIC_SOURCE = "synthetic"


@dataclass
class _Leg:
    """The current goal: where, how fast, and whether (and how long) to stop there."""

    goal_x: float
    goal_y: float
    cruise: float
    stop_s: float  # 0: drive on through the goal


def simulate(config: SyntheticConfig, rate_hz: float) -> dict[str, np.ndarray]:
    """Drive the robot for ``config.duration_s`` at ``rate_hz``.

    Returns t (T,) s from 0, pos (T, 3) m with z = 0, ori (T, 4) planar quaternions x y z w,
    vel (T, 3) m/s world frame, ang_vel (T, 3) rad/s (z only), cmd_v (T,) m/s, cmd_w (T,) rad/s.
    """
    rng = np.random.default_rng(config.seed)
    dt = 1.0 / rate_hz
    steps = round(config.duration_s * rate_hz)
    out = np.zeros((steps, 7))  # x, y, yaw, v, w, cmd_v, cmd_w
    x = y = yaw = v = w = 0.0
    leg = _next_leg(rng, config, x, y, yaw)
    waited = 0.0
    for k in range(steps):
        dx, dy = leg.goal_x - x, leg.goal_y - y
        distance = math.hypot(dx, dy)
        error = _wrap(math.atan2(dy, dx) - yaw)
        turning_radius = abs(v) / config.max_yaw_rate
        reached = distance < config.goal_tolerance or (distance < turning_radius and abs(error) > math.pi / 2)
        if reached and waited >= leg.stop_s:
            leg, waited = _next_leg(rng, config, x, y, yaw), 0.0
            dx, dy = leg.goal_x - x, leg.goal_y - y
            distance, error = math.hypot(dx, dy), _wrap(math.atan2(dy, dx) - yaw)
            reached = False
        if reached:  # waiting at a stop
            cmd_v = cmd_w = 0.0
            waited += dt
        else:
            cmd_w = _clip(config.heading_gain * error, config.max_yaw_rate)
            cmd_v = leg.cruise * max(math.cos(error), 0.0)
            if leg.stop_s > 0:  # brake to arrive at rest, with half the acceleration as margin
                cmd_v = min(
                    cmd_v, math.sqrt(config.max_accel * max(distance - config.goal_tolerance / 2, 0.0))
                )
        out[k] = (x, y, yaw, v, w, cmd_v, cmd_w)
        v_next = v + _clip((cmd_v - v) / config.response_time_s, config.max_accel) * dt
        w_next = w + _clip((cmd_w - w) / config.response_time_s, config.max_yaw_accel) * dt
        yaw_next = yaw + 0.5 * dt * (w + w_next)
        x += 0.5 * dt * (v * math.cos(yaw) + v_next * math.cos(yaw_next))
        y += 0.5 * dt * (v * math.sin(yaw) + v_next * math.sin(yaw_next))
        yaw, v, w = _wrap(yaw_next), v_next, w_next
    px, py, heading, speed, yaw_rate, cmd_v_all, cmd_w_all = out.T
    zeros = np.zeros(steps)
    return {
        "t": np.arange(steps, dtype=np.float64) / rate_hz,
        "pos": np.column_stack([px, py, zeros]),
        "ori": np.column_stack([zeros, zeros, np.sin(heading / 2), np.cos(heading / 2)]),
        "vel": np.column_stack([speed * np.cos(heading), speed * np.sin(heading), zeros]),
        "ang_vel": np.column_stack([zeros, zeros, yaw_rate]),
        "cmd_v": cmd_v_all.copy(),
        "cmd_w": cmd_w_all.copy(),
    }


def read_synthetic(config: IngestConfig) -> Odometry:
    """The synthetic robot of ``config.synthetic`` on the ``config.rate_hz`` clock, validated."""
    arrays = simulate(config.synthetic, config.rate_hz)
    names = {
        "t": "t",
        "pos": "x, y, z",
        "ori": "qx, qy, qz, qw",
        "vel": "vx, vy, vz",
        "ang_vel": "wx, wy, wz",
    }
    labels = {name: Label(text, tuple(text.split(", "))) for name, text in names.items()}
    labels.update(cmd_t=Label.single("t"), cmd_v=Label.single("cmd_v"), cmd_w=Label.single("cmd_w"))
    raw = RawOdometry(
        t=arrays["t"],
        pos=arrays["pos"],
        ori=arrays["ori"],
        vel=arrays["vel"],
        ang_vel=arrays["ang_vel"],
        cmd_t=arrays["t"],
        cmd_v=arrays["cmd_v"],
        cmd_w=arrays["cmd_w"],
        labels=labels,
    )
    return validate(raw, SYNTHETIC_SOURCE, config)


def _next_leg(rng: np.random.Generator, config: SyntheticConfig, x: float, y: float, yaw: float) -> _Leg:
    """A new goal within max_turn of the heading (towards the start when it would leave the arena)."""
    distance = rng.uniform(config.goal_spacing_min, config.goal_spacing_max)
    turn = rng.uniform(-config.max_turn, config.max_turn)
    goal_x, goal_y = x + distance * math.cos(yaw + turn), y + distance * math.sin(yaw + turn)
    if math.hypot(goal_x, goal_y) > config.arena_radius:
        home = math.atan2(-y, -x) + 0.5 * turn
        goal_x, goal_y = x + distance * math.cos(home), y + distance * math.sin(home)
    cruise = rng.uniform(config.cruise_speed_min, config.cruise_speed_max)
    stops = rng.random() < config.stop_probability
    stop_s = rng.uniform(config.stop_min_s, config.stop_max_s) if stops else 0.0
    return _Leg(goal_x, goal_y, cruise, stop_s)


def _clip(value: float, limit: float) -> float:
    """value clipped to [-limit, limit]."""
    return max(-limit, min(limit, value))


def _wrap(angle: float) -> float:
    """angle wrapped to [-pi, pi), rad."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
