"""The shipped pipelines that reproduce and go past the paper: public.toml sets every public-code rule
the options name, diverse.toml is paper.toml plus the coverage-guided selection and nothing else."""

from __future__ import annotations

from lfhcp_data.config.pipeline import load_pipeline, pipeline_names

PUBLIC_RULES = {
    "window": {"stride": 1},
    "hallucinate": {"prior": "critical_distance", "validation_fraction": 0.0},
    "filter": {
        "window_stride": 4,
        "loss_ratio": "public",
        "keep_first_obstacle": True,
        "absolute_loss_keep": 5.0,
        "max_tries": 10,
    },
    "sample": {"check_steps": "reference", "fov_axis": "velocity", "validity": "public_batches"},
}


def differences(a, b) -> dict[str, dict[str, tuple]]:
    """Per stage table, the keys whose values differ between two configurations: (a's, b's)."""
    out = {}
    for stage in type(a).model_fields:
        x, y = getattr(a, stage).model_dump(), getattr(b, stage).model_dump()
        changed = {key: (x[key], y[key]) for key in x if x[key] != y[key]}
        if changed:
            out[stage] = changed
    return out


def test_the_pipelines_ship_with_the_package():
    assert {"paper", "public", "diverse", "quick"} <= set(pipeline_names())


def test_public_is_paper_with_every_public_code_rule_and_nothing_else():
    public, paper = load_pipeline("public").config, load_pipeline("paper").config
    changed = differences(public, paper)
    assert {
        stage: {key: new for key, (new, _) in keys.items()}
        for stage, keys in changed.items()
        if stage != "coverage"
    } == PUBLIC_RULES
    assert set(changed.get("coverage", {})) <= {"authors_frame"}
    # batches of 100 draws, 11 of them, S2 = 50: the paper's values of the same keys (render_demo_2D_mpi.py:58-59, the paper's S2)
    assert (public.sample.max_tries, public.sample.max_batches, public.sample.samples_per_window) == (
        100,
        11,
        50,
    )


def test_diverse_is_paper_with_the_coverage_guided_selection_alone():
    diverse, paper = load_pipeline("diverse").config, load_pipeline("paper").config
    assert differences(diverse, paper) == {"sample": {"selection": ("coverage", "random")}}
    assert diverse.sample.pool_factor == 4 and diverse.sample.validity == "per_sample"


def test_the_paper_keeps_the_papers_reading_of_every_rule():
    paper = load_pipeline("paper").config
    assert (
        paper.filter.loss_ratio,
        paper.filter.keep_first_obstacle,
        paper.filter.absolute_loss_keep,
        paper.filter.max_tries,
        paper.filter.window_stride,
    ) == ("paper", False, None, 1, 1)
    assert (
        paper.sample.check_steps,
        paper.sample.validity,
        paper.sample.fov_axis,
        paper.sample.selection,
    ) == ("plan", "per_sample", "heading", "random")
