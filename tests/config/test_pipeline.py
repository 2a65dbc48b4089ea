"""Pipeline files and --set overrides: strict keys, typed values, errors naming file and key."""

from __future__ import annotations

import pytest

from lfhcp_data.config.pipeline import PipelineConfig, load_pipeline, parse_override
from lfhcp_data.errors import InputError


def test_both_shipped_pipelines_load():
    loaded = load_pipeline("quick")
    quick = loaded.config
    paper = load_pipeline("paper").config
    assert loaded.source == "quick" and loaded.overrides == ()
    assert paper.window.stride == 4
    assert isinstance(quick, PipelineConfig)


def test_override_types_and_nesting():
    cfg = load_pipeline("quick", ["window.stride=1", "window.zstd_level=3"]).config
    assert cfg.window.stride == 1 and cfg.window.zstd_level == 3
    assert parse_override("ingest.odom_topic=/odom") == (["ingest", "odom_topic"], "/odom")
    assert parse_override('a.b="x y"') == (["a", "b"], "x y")
    assert parse_override("a.b=1.5") == (["a", "b"], 1.5)


def test_none_unsets_an_optional_key_and_is_refused_where_a_value_is_needed():
    assert load_pipeline("quick").config.filter.absolute_loss_keep == 5.0
    assert load_pipeline("quick", ["filter.absolute_loss_keep=none"]).config.filter.absolute_loss_keep is None
    with pytest.raises(InputError, match="--set window.stride=none: window.stride"):
        load_pipeline("quick", ["window.stride=none"])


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


def test_one_nested_override_changes_that_key_alone():
    cfg = load_pipeline("quick", ["coverage.r.resolution=0.05"]).config
    assert cfg.coverage.r.resolution == 0.05 and (cfg.coverage.r.low, cfg.coverage.r.high) == (0.15, 2.0)
    assert cfg.coverage.theta == load_pipeline("quick").config.coverage.theta


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("window.stride=true", "window.stride"),
        ("window.stride=1.5", "window.stride"),
        ("sample.random_obstacles=1", "sample.random_obstacles"),
        ("sample.seed=9223372036854775808", "sample.seed"),
    ],
)
def test_values_of_the_wrong_type_or_beyond_64_bits_are_refused_naming_the_override(override, key):
    with pytest.raises(InputError) as err:
        load_pipeline("quick", [override])
    assert err.value.file == f"--set {override}" and err.value.field == key


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_non_finite_numbers_are_refused_in_an_override_and_in_a_file(value, tmp_path):
    with pytest.raises(InputError, match="not a finite number"):
        load_pipeline("quick", [f"sample.speed_max={value}"])
    file = tmp_path / "p.toml"
    file.write_text(f"[sample]\nspeed_max = {value}\n")
    with pytest.raises(InputError) as err:
        load_pipeline(file)
    assert (
        err.value.file == str(file)
        and err.value.field == "sample.speed_max"
        and "finite" in err.value.problem
    )


def test_a_pipeline_file_that_is_not_utf8_is_refused_naming_it(tmp_path):
    file = tmp_path / "latin1.toml"
    file.write_bytes("# caf\xe9\n[window]\nstride = 2\n".encode("latin-1"))
    with pytest.raises(InputError) as err:
        load_pipeline(file)
    assert err.value.file == str(file) and err.value.field == "encoding"


def test_shipped_pipelines_are_package_data():
    from lfhcp_data.config.pipeline import pipeline_names, pipeline_text

    assert {"quick", "paper"} <= set(pipeline_names())
    text, label = pipeline_text("paper")
    assert label == "paper.toml" and "[hallucinate]" in text


def test_an_unknown_key_suggests_the_nearest_one_not_every_key():
    with pytest.raises(InputError) as err:
        load_pipeline("quick", ["sample.sample_per_window=3"])
    assert "did you mean sample.samples_per_window?" in str(err.value)
    assert "spawn_radius" not in str(err.value)  # not the list of every key of the table
    with pytest.raises(InputError) as far:
        load_pipeline("quick", ["sample.zzzz=3"])
    assert "did you mean" not in str(far.value) and "pipelines paper" in str(far.value)


def test_a_bad_value_says_the_fields_meaning_and_range():
    with pytest.raises(InputError) as err:
        load_pipeline("quick", ["filter.max_obstacles=0"])
    message = str(err.value)
    assert (
        "filter.max_obstacles" in message and ">= 1" in message and "<= 64" in message and "Nmax" in message
    )


def test_the_old_name_of_s1_still_works_with_a_warning_and_both_names_are_refused(tmp_path):
    from lfhcp_data.errors import RenamedKeyWarning

    with pytest.warns(
        RenamedKeyWarning, match="filter.samples_per_window is now called filter.draws_per_window"
    ):
        assert load_pipeline("quick", ["filter.samples_per_window=3"]).config.filter.draws_per_window == 3
    old = tmp_path / "old.toml"
    old.write_text("[filter]\nsamples_per_window = 2\n")
    with pytest.warns(RenamedKeyWarning, match="old.toml"):
        assert load_pipeline(old).config.filter.draws_per_window == 2
    both = tmp_path / "both.toml"
    both.write_text("[filter]\nsamples_per_window = 2\ndraws_per_window = 2\n")
    with pytest.raises(
        InputError, match="both.toml: filter.samples_per_window: is the old name of filter.draws_per_window"
    ):
        load_pipeline(both)
    # sample.samples_per_window (S2) is not renamed
    assert load_pipeline("quick", ["sample.samples_per_window=3"]).config.sample.samples_per_window == 3


def test_shipped_pipelines_use_no_renamed_key():
    import warnings

    from lfhcp_data.config.pipeline import pipeline_names

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in pipeline_names():
            load_pipeline(name)
