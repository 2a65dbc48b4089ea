"""IngestConfig: documented defaults, units in every description, ranges and typos refused."""

from __future__ import annotations

import pytest
from pydantic import BaseModel, ValidationError

from lfhcp_data.config.ingest import IngestConfig, SyntheticConfig


def test_defaults():
    config = IngestConfig()
    assert (config.rate_hz, config.max_gap_s, config.quat_tolerance, config.min_steps) == (
        50.0,
        0.5,
        0.01,
        249,
    )
    assert config.odom_topic is None and config.cmd_topic is None and config.cmd_timeout_s == 0.5
    assert config.synthetic == SyntheticConfig()
    assert (config.synthetic.duration_s, config.synthetic.max_speed) == (120.0, 2.0)


@pytest.mark.parametrize("model", [IngestConfig, SyntheticConfig])
def test_every_field_is_described(model: type[BaseModel]):
    for name, field in model.model_fields.items():
        assert field.description and len(field.description) > 10, name


@pytest.mark.parametrize(
    "values",
    [
        {"rate_hz": 0},
        {"max_gap_s": -1},
        {"max_gap_s": 0.01},  # under one 50 Hz period
        {"quat_tolerance": 1.0},
        {"min_steps": 1},
        {"odom_topic": "odom"},  # topics start with /
        {"cmd_timeout_s": 0},
        {"rate_hz_typo": 50},
        {"synthetic": {"cruise_speed_min": 1.2, "cruise_speed_max": 1.0}},
        {"synthetic": {"cruise_speed_max": 2.5}},  # above max_speed
        {"synthetic": {"stop_probability": 1.5}},
        {"synthetic": {"goal_spacing_min": 5, "goal_spacing_max": 4}},
        {"synthetic": {"seed": -1}},
        {"synthetic": {"max_speeed": 1.0}},
    ],
)
def test_out_of_range_values_and_unknown_keys_are_refused(values):
    with pytest.raises(ValidationError):
        IngestConfig.model_validate(values)


def test_configs_are_frozen_and_nest_from_plain_data():
    config = IngestConfig.model_validate({"odom_topic": "/odometry/filtered", "synthetic": {"seed": 4}})
    assert config.synthetic.seed == 4 and config.odom_topic == "/odometry/filtered"
    with pytest.raises(ValidationError):
        config.rate_hz = 10.0
    assert IngestConfig.model_validate(config.model_dump()) == config
