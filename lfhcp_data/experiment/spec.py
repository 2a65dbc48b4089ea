"""An experiment spec: a TOML file naming the base pipeline, the variants, the planner schedule and the worlds.

Example (``experiments/diversity.toml``)::

    description = "Does diversity buy closed-loop success?"
    [dataset]
    pipeline = "paper"            # every variant starts from it
    set = []                      # overrides every variant shares
    [planner]
    pipeline = "planner-cpu"      # the planner table comes from this pipeline
    seeds = [0, 1, 2]             # one planner per (variant, seed)
    [evaluation]
    worlds = "dynabarn-like"
    trials = 2
    baselines = ["straight", "dwa"]
    [[variants]]
    name = "paper"
    [[variants]]
    name = "s2-one"
    set = ["sample.samples_per_window=1"]

Every override is checked against the pipeline before anything runs: a bad key names the spec file,
the variant and the key.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pydantic import Field, ValidationError, field_validator

from lfhcp_data.config.base import MAX_SEED, StrictModel
from lfhcp_data.config.pipeline import Pipeline, load_pipeline
from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.run import DYNABARN_LIKE, MAX_TRIALS

#: A variant's name is a folder name under the experiment's runs/ and planners/.
NAME = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")
MAX_VARIANTS = 64
#: The folder name of the baselines' evaluation, so no variant may take it.
BASELINES = "baselines"
MAX_SEEDS = 16


class DatasetSpec(StrictModel):
    """The base every variant's dataset starts from."""

    pipeline: str = Field("paper", min_length=1, description="Shipped pipeline name or TOML path.")
    set: tuple[str, ...] = Field(
        (), strict=False, description="stage.key=value overrides every variant shares."
    )


class VariantSpec(StrictModel):
    """One dataset variant: the base with its overrides."""

    name: str = Field(description="Folder-safe name: lower-case letters, digits, '-' and '_'.")
    set: tuple[str, ...] = Field((), strict=False, description="stage.key=value overrides of this variant.")
    description: str = Field("", description="What the variant tests, for the table.")

    @field_validator("name")
    @classmethod
    def _folder_safe(cls, name: str) -> str:
        if not NAME.match(name):
            raise ValueError(f"{name!r} is not lower-case letters, digits, '-' and '_' (at most 64)")
        if name == BASELINES:
            raise ValueError(f"{name!r} is the baselines' evaluation folder: give the variant another name")
        return name


class PlannerSpec(StrictModel):
    """The planner schedule every variant is trained with, and the training seeds."""

    pipeline: str = Field("planner-cpu", min_length=1, description="Pipeline whose [planner] table is used.")
    set: tuple[str, ...] = Field((), strict=False, description="planner.key=value overrides.")
    seeds: tuple[int, ...] = Field(
        (0, 1, 2),
        strict=False,
        min_length=1,
        max_length=MAX_SEEDS,
        description="Training seeds (planner.seed).",
    )

    @field_validator("seeds")
    @classmethod
    def _distinct(cls, seeds: tuple[int, ...]) -> tuple[int, ...]:
        if len(set(seeds)) != len(seeds) or any(not 0 <= s <= MAX_SEED for s in seeds):
            raise ValueError("give distinct seeds from 0 to 2**63 - 1")
        return seeds


class EvaluationSpec(StrictModel):
    """The closed loop: the same worlds, trials and settings for every planner."""

    worlds: str = Field(DYNABARN_LIKE, description=f"{DYNABARN_LIKE} or a worlds JSON file.")
    trials: int = Field(2, ge=1, le=MAX_TRIALS, description="Trials per world and planner.")
    seed: int = Field(0, ge=0, le=MAX_SEED, description="Seed of generated worlds and trial start times.")
    safety: bool = Field(True, description="The deployment's safety check for learned planners.")
    baselines: tuple[str, ...] = Field(
        ("straight",), strict=False, description="Planners evaluated beside the variants (by name)."
    )


class ExperimentSpec(StrictModel):
    """A whole experiment (see the module notes)."""

    description: str = Field("", description="The question the experiment asks.")
    recording: str | None = Field(
        None,
        description="Odometry the datasets are built from (relative to the spec); --recording overrides.",
    )
    dataset: DatasetSpec = Field(default_factory=DatasetSpec)
    planner: PlannerSpec = Field(default_factory=PlannerSpec)
    evaluation: EvaluationSpec = Field(default_factory=EvaluationSpec)
    variants: tuple[VariantSpec, ...] = Field(strict=False, min_length=1, max_length=MAX_VARIANTS)

    @field_validator("variants")
    @classmethod
    def _unique(cls, variants: tuple[VariantSpec, ...]) -> tuple[VariantSpec, ...]:
        names = [v.name for v in variants]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"variant names {twice} appear twice: give each variant its own name")
        return variants


@dataclass(frozen=True)
class ResolvedVariant:
    """A variant with its validated dataset pipeline."""

    spec: VariantSpec
    pipeline: Pipeline


def load_spec(path: str | Path) -> ExperimentSpec:
    """Read and validate the spec at ``path`` (InputError naming the file, the field and the fix)."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(
            str(path), "file", "does not exist", "give the path of an experiment spec (TOML)"
        ) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(
            str(path), "toml", f"not valid TOML ({exc})", "fix the syntax at the line shown"
        ) from None
    try:
        return ExperimentSpec.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "spec"
        fix = (
            "remove it, or spell it as the spec's fields are (lfhcp_data/experiment/spec.py)"
            if err["type"] == "extra_forbidden"
            else "correct the value"
        )
        raise InputError(str(path), where, err["msg"], fix) from None


def resolve_variants(spec: ExperimentSpec, label: str, extra: tuple[str, ...] = ()) -> list[ResolvedVariant]:
    """Every variant's pipeline: the base, the shared overrides, ``extra`` (the command line's), then
    the variant's. A bad override is refused here, before anything runs, naming ``label`` and the variant."""
    resolved = []
    for variant in spec.variants:
        try:
            pipeline = load_pipeline(spec.dataset.pipeline, (*spec.dataset.set, *extra, *variant.set))
        except InputError as exc:
            raise InputError(
                label, f"variants.{variant.name}.set ({exc.file})", f"{exc.field}: {exc.problem}", exc.fix
            ) from None
        resolved.append(ResolvedVariant(variant, pipeline))
    return resolved


def select_variants(spec: ExperimentSpec, names: Sequence[str], label: str) -> ExperimentSpec:
    """``spec`` with only the variants ``names`` (in the spec's order; all when empty): the others
    are neither built nor tabulated, and a later run with them reuses what these built."""
    if not names:
        return spec
    known = [v.name for v in spec.variants]
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError(label, "variants", f"{unknown} not in the spec", f"name some of {known}")
    return spec.model_copy(update={"variants": tuple(v for v in spec.variants if v.name in names)})


def recording_path(spec: ExperimentSpec, spec_path: str | Path, given: str | None) -> str:
    """The recording the datasets are built from: ``given`` (the command line's), else the spec's,
    relative to the spec's folder."""
    if given is not None:
        return given
    if spec.recording is None:
        raise InputError(
            str(spec_path),
            "recording",
            "not given",
            'pass --recording FILE, or set recording = "FILE" in the spec',
        )
    if spec.recording == "synthetic":
        return spec.recording
    return str((Path(spec_path).parent / spec.recording).resolve())
