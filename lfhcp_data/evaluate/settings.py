"""The simulator's and the deployment's numbers, with their sources (one strict model)."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, ValidationError

from lfhcp_data.config.base import StrictModel
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH
from lfhcp_data.kernels.sim.kinematics import JACKAL, DriveLimits


class EvaluationSettings(StrictModel):
    """How episodes are simulated and how a learned planner is deployed (defaults: the protocol)."""

    control_hz: float = Field(
        20.0,
        gt=0,
        le=1000,
        description="Planner calls per second, commands held in between (Hz; run_policy.py line 26: update_dt 0.05 s).",
    )
    scan_every: int = Field(
        2,
        ge=1,
        le=100,
        description="Control steps per LiDAR scan (steps; 2 at 20 Hz: the dataset's 10 Hz scans, docs/method.md section 7).",
    )
    substeps: int = Field(
        5,
        ge=1,
        le=100,
        description="Fewest physics and contact checks per control step (steps; 5: every 0.01 s, under 4.5 cm of relative motion at 2 m/s each way); more where contact_step_m asks for them.",
    )
    contact_step_m: float = Field(
        0.045,
        gt=0,
        le=1,
        description="Most relative motion of the robot (at max_speed) and the evaluated worlds' fastest obstacle (its peak speed, a Gazebo spline's overshoot included) between two contact checks (m); sets the physics steps per control step, at least substeps.",
    )
    footprint_length: float = Field(
        JACKAL_LENGTH,
        gt=0,
        le=10,
        description="Robot box along its heading (m; Jackal 0.508, Clearpath specification).",
    )
    footprint_width: float = Field(
        JACKAL_WIDTH, gt=0, le=10, description="Robot box across its heading (m; Jackal 0.430)."
    )
    max_speed: float = Field(
        JACKAL.max_speed, gt=0, le=20, description="|v| limit (m/s; jackal_control/config/control.yaml: 2.0)."
    )
    max_yaw_rate: float = Field(
        JACKAL.max_yaw_rate, gt=0, le=50, description="|omega| limit (rad/s; control.yaml: 4.0)."
    )
    max_accel: float = Field(
        JACKAL.max_accel,
        gt=0,
        le=1000,
        description="Linear acceleration limit of the drive, |dv/dt| (m/s^2; control.yaml: 20.0, 0 to 2 m/s in 0.1 s; lower it, e.g. to 2, to test a slower drive: docs/method.md section 11).",
    )
    max_yaw_accel: float = Field(
        JACKAL.max_yaw_accel,
        gt=0,
        le=1000,
        description="Angular acceleration limit of the drive, |domega/dt| (rad/s^2; control.yaml: 25.0; e.g. 4 for a slower drive).",
    )
    latency_steps: int = Field(
        0,
        ge=0,
        le=100,
        description="Control steps from an observation to the command computed from it acting (steps; 0: at once, the protocol; 1: from the next step, the first step acting (0, 0); run_policy.py lines 485-502 publish a command computed from the latest scan, up to 0.1 s old, after the policy's inference).",
    )
    start_wait_s: float = Field(
        10.0,
        gt=0,
        le=10_000,
        description="The clock starts after this long even if the robot has not moved (s; ours: BARN's run.py waits forever).",
    )
    trial_offset_max_s: float = Field(
        10.0,
        ge=0,
        le=10_000,
        description="Each trial starts the obstacles at a seeded time in [0, this) (s; ours: stands for the navigation stack's variable start-up in Gazebo).",
    )
    start_clearance_m: float = Field(
        0.5,
        ge=0,
        le=20,
        description="A trial's start time is redrawn while an obstacle is this close to the robot's footprint (m).",
    )
    episodes_per_task: int = Field(
        30,
        ge=1,
        le=10_000,
        description="Episodes simulated in lockstep per parallel task, one batched policy call per step (episodes); fixes the batches, so never the result.",
    )
    safety_metric: Literal["euclidean", "l1"] = Field(
        "euclidean",
        description="Safety check: distance of the box points, Euclidean or the public code's |x| + |y| (run_policy.py line 241).",
    )
    backup_speed: float = Field(
        -0.2,
        ge=-2,
        le=0,
        description="Safety check: speed of the back-up when even stopping fails the check (m/s; run_policy.py line 379).",
    )

    def physics_substeps(self, obstacle_speed: float) -> int:
        """Physics and contact steps per control step when the fastest obstacle peaks at ``obstacle_speed``
        m/s: enough that the robot and it close at most ``contact_step_m`` between two checks, at
        least ``substeps``."""
        closing = (self.max_speed + obstacle_speed) / self.control_hz
        return max(self.substeps, math.ceil(closing / self.contact_step_m - 1e-9))

    def limits(self) -> DriveLimits:
        """The drive limits as the kinematics kernel takes them."""
        return DriveLimits(self.max_speed, self.max_yaw_rate, self.max_accel, self.max_yaw_accel)


def settings_from(values: Mapping[str, Any], origin: str = "--sim") -> EvaluationSettings:
    """The settings with ``values`` (field -> value, e.g. from ``--sim key=value``) in place of the
    defaults; an unknown key (with the nearest known one) or a bad value is an InputError naming it."""
    for key in values:
        if key not in EvaluationSettings.model_fields:
            near = difflib.get_close_matches(key, list(EvaluationSettings.model_fields), n=1)
            hint = (
                f"did you mean {near[0]}?"
                if near
                else f"use one of {', '.join(EvaluationSettings.model_fields)}"
            )
            raise InputError(f"{origin} {key}", key, "not a setting of the simulator or the deployment", hint)
    try:
        return EvaluationSettings.model_validate(dict(values))
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(part) for part in err["loc"]) or "settings"
        field = EvaluationSettings.model_fields.get(key)
        meaning = (
            f"; {key}: {field.description.rstrip('.')}" if field is not None and field.description else ""
        )
        raise InputError(
            f"{origin} {key}",
            key,
            f"{err['msg']} (got {err.get('input')!r}){meaning}",
            "give a value in that range",
        ) from None
