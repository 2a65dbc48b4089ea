"""Differential-drive kinematics with the Clearpath Jackal's velocity and acceleration limits.

A pose is (x, y, yaw) in the world frame (m, m, rad); a velocity or command is (v, omega) (m/s,
rad/s), v along the robot's heading. Over a step of constant (v, omega) the robot follows an exact
circular arc (a straight segment when omega = 0); nothing is integrated with Euler steps.

The limits are the Jackal's velocity controller's (``jackal/jackal``,
``jackal_control/config/control.yaml``: linear 2.0 m/s and 20 m/s^2, angular 4.0 rad/s and
25 rad/s^2), which the controller applies on every update as a speed limiter: the velocity moves
towards the command by at most the acceleration limit times the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DriveLimits:
    """Speed, yaw-rate and acceleration limits of a differential-drive robot.

    max_speed m/s and max_yaw_rate rad/s bound |v| and |omega|; max_accel m/s^2 and max_yaw_accel
    rad/s^2 bound how fast they change (``inf`` for an instant response).
    """

    max_speed: float = 2.0
    max_yaw_rate: float = 4.0
    max_accel: float = 20.0
    max_yaw_accel: float = 25.0


JACKAL = DriveLimits()
"""The Jackal's controller limits (jackal_control/config/control.yaml)."""


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles (any shape, rad) wrapped into [-pi, pi)."""
    return (np.asarray(angle, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi


def advance_pose(pose: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
    """Poses (..., 3) after ``dt`` s at constant velocities (..., 2) (v, omega): (..., 3), yaw wrapped.

    The exact arc: the robot moves the chord ``v dt sinc(omega dt / 2)`` along the mean heading
    ``yaw + omega dt / 2``, which is the arc's endpoint for every omega, 0 included.
    """
    pose = np.asarray(pose, dtype=np.float64)
    velocity = np.asarray(velocity, dtype=np.float64)
    turn = velocity[..., 1] * dt
    chord = velocity[..., 0] * dt * np.sinc(turn / (2 * np.pi))  # np.sinc(x) = sin(pi x) / (pi x)
    heading = pose[..., 2] + turn / 2
    return np.stack(
        [
            pose[..., 0] + chord * np.cos(heading),
            pose[..., 1] + chord * np.sin(heading),
            wrap_angle(pose[..., 2] + turn),
        ],
        axis=-1,
    )


def clip_command(command: np.ndarray, limits: DriveLimits = JACKAL) -> np.ndarray:
    """Commands (..., 2) (v, omega) clipped to the speed and yaw-rate limits: (..., 2) float64.

    A non-finite command (a planner's NaN) becomes 0, a stop.
    """
    command = np.nan_to_num(np.asarray(command, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    bound = np.array([limits.max_speed, limits.max_yaw_rate])
    return np.clip(command, -bound, bound)


def ramp_velocity(
    velocity: np.ndarray, command: np.ndarray, dt: float, limits: DriveLimits = JACKAL
) -> np.ndarray:
    """Velocities (..., 2) one controller update of ``dt`` s later: each component moves towards the
    (already clipped) command (..., 2) by at most its acceleration limit times ``dt``."""
    step = np.array([limits.max_accel, limits.max_yaw_accel]) * dt
    velocity = np.asarray(velocity, dtype=np.float64)
    return velocity + np.clip(np.asarray(command, dtype=np.float64) - velocity, -step, step)
