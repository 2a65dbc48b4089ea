"""Parameters of the ``ingest`` stage: how raw odometry is checked, resampled and simulated."""

from __future__ import annotations

from pydantic import Field, model_validator

from lfhcp_data.config.base import MAX_SEED, StrictModel

TOPIC_PATTERN = r"^/\S*$"


class SyntheticConfig(StrictModel):
    """The simulated differential-drive robot of the ``synthetic`` source (Clearpath Jackal limits).

    The robot drives from goal to goal at a cruise speed drawn per leg, turning towards each goal
    and sometimes stopping there, with its speed and yaw rate following the commands through a
    first-order lag under acceleration limits.
    """

    seed: int = Field(
        0, ge=0, le=MAX_SEED, description="Seed of the random goals, speeds and stops (integer)."
    )
    duration_s: float = Field(
        120.0, gt=0, le=86_400, description="Length of the recording, s (120 s = 6,000 steps at 50 Hz)."
    )
    max_speed: float = Field(2.0, gt=0, le=10, description="Top linear speed, m/s (Jackal: 2.0).")
    max_accel: float = Field(1.0, gt=0, le=20, description="Largest linear acceleration, m/s^2.")
    max_yaw_rate: float = Field(2.0, gt=0, le=10, description="Largest yaw rate, rad/s.")
    max_yaw_accel: float = Field(3.0, gt=0, le=50, description="Largest yaw acceleration, rad/s^2.")
    cruise_speed_min: float = Field(
        0.5, gt=0, le=10, description="Slowest cruise speed drawn for a leg between goals, m/s."
    )
    cruise_speed_max: float = Field(
        1.5, gt=0, le=10, description="Fastest cruise speed drawn for a leg between goals, m/s."
    )
    goal_spacing_min: float = Field(3.0, gt=0, le=1_000, description="Shortest leg between goals, m.")
    goal_spacing_max: float = Field(12.0, gt=0, le=1_000, description="Longest leg between goals, m.")
    max_turn: float = Field(
        2.0, ge=0, le=3.15, description="Largest change of direction from one leg to the next, rad."
    )
    arena_radius: float = Field(
        30.0, gt=0, le=10_000, description="Goals stay within this distance of the start, m."
    )
    goal_tolerance: float = Field(
        0.3, gt=0, le=10, description="Distance at which a goal counts as reached, m."
    )
    stop_probability: float = Field(
        0.2, ge=0, le=1, description="Chance that the robot stops at a goal it reaches (0 to 1)."
    )
    stop_min_s: float = Field(0.5, ge=0, le=600, description="Shortest stop at a goal, s.")
    stop_max_s: float = Field(3.0, ge=0, le=600, description="Longest stop at a goal, s.")
    heading_gain: float = Field(
        2.0, gt=0, le=50, description="Yaw-rate command per radian of heading error, 1/s."
    )
    response_time_s: float = Field(
        0.2, gt=0, le=10, description="Time constant of the speed and yaw rate following their commands, s."
    )

    @model_validator(mode="after")
    def _ordered_ranges(self) -> SyntheticConfig:
        """Each (min, max) pair must be ordered and cruise speeds must respect the top speed."""
        for low, high in (
            ("cruise_speed_min", "cruise_speed_max"),
            ("goal_spacing_min", "goal_spacing_max"),
            ("stop_min_s", "stop_max_s"),
        ):
            if getattr(self, low) > getattr(self, high):
                raise ValueError(
                    f"{low} ({getattr(self, low)}) must not exceed {high} ({getattr(self, high)})"
                )
        if self.cruise_speed_max > self.max_speed:
            raise ValueError(
                f"cruise_speed_max ({self.cruise_speed_max}) must not exceed max_speed ({self.max_speed})"
            )
        return self


class PhysicalLimits(StrictModel):
    """The largest values a recording of a ground robot may hold; anything beyond is refused as corrupt.

    The defaults are for the class of robot the method was made for (a Clearpath Jackal: top speed
    2.0 m/s, yaw rate about 4 rad/s) with room for faster ground robots, and for positions in any
    Earth-fixed frame (a UTM northing is below 1e7 m). A recording that breaks one names the field
    and the row; raise the limit for a robot that is really faster.
    """

    max_position: float = Field(1e7, gt=0, le=1e9, description="Largest |x|, |y| or |z| of a position (m).")
    max_speed: float = Field(
        10.0, gt=0, le=1e4, description="Largest norm of a linear velocity (m/s; Jackal 2.0)."
    )
    max_angular_rate: float = Field(
        20.0, gt=0, le=1e4, description="Largest norm of an angular velocity (rad/s; Jackal about 4)."
    )
    max_command_speed: float = Field(
        10.0, gt=0, le=1e4, description="Largest |commanded linear velocity| (m/s)."
    )
    max_command_angular_rate: float = Field(
        20.0, gt=0, le=1e4, description="Largest |commanded angular velocity| (rad/s)."
    )


class IngestConfig(StrictModel):
    """Everything the ``ingest`` stage needs to turn one odometry source into a uniform table."""

    source_format: str | None = Field(
        None,
        pattern=r"^[A-Za-z_][\w.-]*(:[A-Za-z_][\w.]*)?$",
        description="The format every source is read with: a registered name (pickle, parquet, csv, rosbag, or one a "
        "distribution registers in the entry-point group lfhcp_data.sources) or an import path package.module:FORMAT. "
        "None: the first registered format that matches each source (by suffix).",
    )
    rate_hz: float = Field(
        50.0,
        ge=50,
        le=50,
        description="Rate of the uniform output clock, Hz. Fixed at 50: the plan's B-spline reference "
        "offsets (docs/method.md section 2) are defined on the 50 Hz odometry clock.",
    )
    max_gap_s: float = Field(
        0.5,
        gt=0,
        le=60,
        description="Largest allowed gap between consecutive raw odometry stamps, s; a longer gap "
        "is refused rather than bridged by interpolation.",
    )
    quat_tolerance: float = Field(
        0.01,
        ge=0,
        lt=1,
        description="Quaternions whose norm is within this of 1 are renormalised; others are "
        "refused (dimensionless).",
    )
    min_steps: int = Field(
        249,
        ge=2,
        le=10_000_000,
        description="Fewest output steps a recording may have, steps at rate_hz (249 = one window).",
    )
    odom_topic: str | None = Field(
        None,
        pattern=TOPIC_PATTERN,
        description="nav_msgs/msg/Odometry topic of a bag; None takes /odometry/filtered, /odom or "
        "/jackal_velocity_controller/odom if present, else the only odometry topic.",
    )
    cmd_topic: str | None = Field(
        None,
        pattern=TOPIC_PATTERN,
        description="geometry_msgs/msg/Twist or TwistStamped command topic of a bag; None takes "
        "/cmd_vel or /jackal_velocity_controller/cmd_vel if present, else the only one, else "
        "commands are 0.",
    )
    cmd_timeout_s: float | None = Field(
        0.5,
        gt=0,
        le=3_600,
        description="A command is held for at most this long after its stamp, s, then reads 0 "
        "(diff_drive_controller's cmd_vel_timeout); None holds it until the next command.",
    )
    synthetic: SyntheticConfig = Field(
        default_factory=SyntheticConfig, description="The simulated robot of the synthetic source."
    )
    limits: PhysicalLimits = Field(
        default_factory=PhysicalLimits, description="Physical bounds every recording's values must keep."
    )

    @model_validator(mode="after")
    def _gap_covers_a_period(self) -> IngestConfig:
        """A gap bound under one output period would refuse every recording at rate_hz."""
        if self.max_gap_s < 1.0 / self.rate_hz:
            raise ValueError(
                f"max_gap_s ({self.max_gap_s} s) must be at least one period of rate_hz "
                f"({1.0 / self.rate_hz:g} s)"
            )
        return self
