"""Pipeline files and --set overrides: strict keys, typed values, errors naming file and key."""

from __future__ import annotations

import pytest

from lfhcp_data.config.pipeline import PIPELINES_DIR, PipelineConfig, load_pipeline, parse_override
from lfhcp_data.errors import InputError


def test_both_shipped_pipelines_load():
    quick, path = load_pipeline("quick")
    paper, _ = load_pipeline("paper")
    assert path == PIPELINES_DIR / "quick.toml"
    assert paper.window.stride == 4
    assert isinstance(quick, PipelineConfig)


def test_override_types_and_nesting():
    cfg, _ = load_pipeline("quick", ["window.stride=1", "window.zstd_level=3"])
    assert cfg.window.stride == 1 and cfg.window.zstd_level == 3
    assert parse_override("ingest.odom_topic=/odom") == (["ingest", "odom_topic"], "/odom")
    assert parse_override('a.b="x y"') == (["a", "b"], "x y")
    assert parse_override("a.b=1.5") == (["a", "b"], 1.5)


def test_unknown_key_in_file_names_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[window]\nstrid = 2\n")
    with pytest.raises(InputError) as err:
        load_pipeline(bad)
    msg = str(err.value)
    assert str(bad) in msg and "window.strid" in msg and "unknown key" in msg and "stride" in msg


def test_unknown_key_in_override_names_the_override():
    with pytest.raises(InputError, match=r"--set window.strid=1: window.strid: unknown key"):
        load_pipeline("quick", ["window.strid=1"])


def test_out_of_range_value_is_refused():
    with pytest.raises(InputError, match=r"window.stride"):
        load_pipeline("quick", ["window.stride=0"])
    with pytest.raises(InputError, match=r"window.stride"):
        load_pipeline("quick", ["window.stride=fast"])


def test_malformed_override_and_unknown_pipeline(tmp_path):
    with pytest.raises(InputError, match="stage.key=value"):
        load_pipeline("quick", ["stride=1"])
    with pytest.raises(InputError, match="unknown pipeline name"):
        load_pipeline("nonesuch")
    broken = tmp_path / "broken.toml"
    broken.write_text("[window\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_pipeline(broken)
