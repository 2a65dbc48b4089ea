"""A pipeline: a TOML file (one table per stage) plus ``--set stage.key=value`` overrides, validated strictly.

The named pipelines (``quick``, ``paper``, ...) ship inside the package (``lfhcp_data/pipelines/``,
read with :mod:`importlib.resources`), so a wheel install has them; any other TOML file is given by
path. Overrides apply on top of the file with every default filled in, so one nested key
(``--set coverage.r.resolution=0.05``) changes that key alone. Every error names the file or the
``--set`` it comes from and the key.
"""

from __future__ import annotations

import difflib
import math
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, get_args

from pydantic import BaseModel, Field, SerializeAsAny, ValidationError, field_validator
from pydantic.fields import FieldInfo

from lfhcp_data.config.base import StrictModel
from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.config.dyna_lflh import DYNA_LFLH, LFH_CP, METHODS, DynaLfLHConfig
from lfhcp_data.config.filter import FilterConfig
from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.config.render import RenderConfig
from lfhcp_data.config.report import ReportConfig
from lfhcp_data.config.sample import SampleConfig
from lfhcp_data.config.window import WindowConfig
from lfhcp_data.errors import InputError, RenamedKeyWarning

DEFAULT_PIPELINE = "quick"
#: Keys renamed since an earlier release, (table, old name) -> new name. The old name is still read
#: (pipeline files, ``--set``, a run's recorded pipeline) with a RenamedKeyWarning.
RENAMED_KEYS: dict[tuple[str, str], str] = {
    ("filter", "samples_per_window"): "draws_per_window",  # S1; sample.samples_per_window is S2
}


def shipped_pipelines() -> Any:
    """The folder of the pipelines shipped as package data (a Traversable: a folder, or inside a zip)."""
    return resources.files("lfhcp_data") / "pipelines"


class PipelineConfig(StrictModel):
    """Every stage's parameters; a stage's fingerprint covers only its own table."""

    ingest: IngestConfig = Field(default_factory=IngestConfig, description="Odometry ingest and resampling.")
    window: WindowConfig = Field(default_factory=WindowConfig, description="Windowing of plans.")
    hallucinate: SerializeAsAny[HallucinateConfig | DynaLfLHConfig] = Field(
        default_factory=HallucinateConfig,
        description="Training of the hallucination network h_psi; its method key picks lfh-cp (absent) or dyna-lflh.",
    )
    filter: FilterConfig = Field(
        default_factory=FilterConfig, description="Critical-point sampling, selection and filtering."
    )
    sample: SampleConfig = Field(
        default_factory=SampleConfig,
        description="Obstacle trajectories through the critical points, and augmentation.",
    )
    render: RenderConfig = Field(
        default_factory=RenderConfig, description="LiDAR rendering into dataset format v1."
    )
    coverage: CoverageConfig = Field(
        default_factory=CoverageConfig, description="Dataset Coverage Score: bins, curve and extra scores."
    )
    report: ReportConfig = Field(default_factory=ReportConfig, description="The self-contained HTML report.")
    planner: PlannerConfig = Field(
        default_factory=PlannerConfig,
        description="train-planner: the transformer planner trained on a dataset (not a stage of the run; no stage's fingerprint covers it).",
    )

    @field_validator("hallucinate", mode="before")
    @classmethod
    def _method(cls, value: Any) -> Any:
        """The table as the configuration of its ``method``: DynaLfLHConfig for dyna-lflh, else
        HallucinateConfig, whose dump has no ``method`` key, so an LfH-CP table's fingerprint is what
        it was before methods existed."""
        if not isinstance(value, Mapping):
            return value
        method = value.get("method", LFH_CP)
        if method == DYNA_LFLH:
            return DynaLfLHConfig.model_validate(value)
        if method == LFH_CP:
            return HallucinateConfig.model_validate({k: v for k, v in value.items() if k != "method"})
        raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")


@dataclass(frozen=True)
class Pipeline:
    """A resolved pipeline: where it came from (a name or a file, and the overrides) and the configuration."""

    source: str  # the name (``quick``) or the TOML file's path, as given
    overrides: tuple[str, ...]
    config: PipelineConfig


def pipeline_names() -> list[str]:
    """The names of the pipelines shipped with the package, sorted."""
    return sorted(
        entry.name.removesuffix(".toml")
        for entry in shipped_pipelines().iterdir()
        if entry.name.endswith(".toml")
    )


def pipeline_text(name_or_path: str | Path) -> tuple[str, str]:
    """The TOML text of a pipeline given by name or path, and the label its errors carry."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        if not candidate.is_file():
            raise InputError(
                str(candidate),
                "--pipeline",
                "no such pipeline file",
                f"give a path to a .toml file or a name: {', '.join(pipeline_names())}",
            )
        return _decode(candidate.read_bytes(), str(candidate)), str(candidate)
    shipped = shipped_pipelines() / f"{name_or_path}.toml"
    if not shipped.is_file():
        raise InputError(
            str(name_or_path),
            "--pipeline",
            "unknown pipeline name",
            f"use one of: {', '.join(pipeline_names())}, or a path to a .toml file",
        )
    return _decode(shipped.read_bytes(), f"{name_or_path}.toml"), f"{name_or_path}.toml"


def _decode(data: bytes, label: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            label, "encoding", f"not UTF-8 text (byte {exc.start})", "save the pipeline file as UTF-8"
        ) from None


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``stage.key=value`` into a key path and a TOML-typed value (bare words stay strings).

    TOML has no null, so the bare word ``none`` unsets an optional key (``filter.absolute_loss_keep=none``:
    a pipeline file that sets it cannot otherwise be undone); a key that needs a value refuses it."""
    key, sep, raw = text.partition("=")
    path = [part.strip() for part in key.split(".")]
    if not sep or len(path) < 2 or not all(path):
        raise InputError(
            "--set",
            text,
            "an override must look like stage.key=value",
            "write for example --set window.stride=1",
        )
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = None if raw.strip() == "none" else raw.strip()
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError("--set", text, f"{raw.strip()} is not a finite number", "give a finite value")
    return path, value


def load_pipeline(name_or_path: str | Path = DEFAULT_PIPELINE, overrides: Sequence[str] = ()) -> Pipeline:
    """Read a pipeline by name or path, fill in the defaults, apply ``overrides`` and validate."""
    text, label = pipeline_text(name_or_path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(
            label, "toml", f"not valid TOML ({exc})", "fix the syntax at the line shown"
        ) from None
    base = validate_pipeline(raw, label)
    return Pipeline(str(name_or_path), tuple(overrides), apply_overrides(base, overrides))


def apply_overrides(base: PipelineConfig, overrides: Sequence[str], label: str = "--set") -> PipelineConfig:
    """``base`` with each ``stage.key=value`` of ``overrides`` applied in order (a later one wins)."""
    if not overrides:
        return base
    table = base.model_dump(mode="json")
    origins: dict[tuple[str, ...], str] = {}
    for text in overrides:
        key_path, value = parse_override(text)
        key_path = _current_path(key_path, f"--set {text}")
        _set_nested(table, key_path, value, text)
        origins[tuple(key_path)] = f"--set {text}"
    return validate_pipeline(table, label, origins)


def _set_nested(table: dict[str, Any], path: list[str], value: Any, origin: str) -> None:
    for part in path[:-1]:
        node = table.setdefault(part, {})
        if not isinstance(node, dict):
            raise InputError(
                "--set", origin, f"{part} is a value, not a table", "override a key inside a table"
            )
        table = node
    table[path[-1]] = value


def _current_path(path: list[str], origin: str) -> list[str]:
    """``path`` with a renamed key (RENAMED_KEYS) replaced by its new name, warning that it was used."""
    new = RENAMED_KEYS.get((path[0], path[1])) if len(path) >= 2 else None
    if new is None:
        return path
    _warn_renamed(origin, path[0], path[1], new)
    return [path[0], new, *path[2:]]


def _warn_renamed(origin: str, table: str, old: str, new: str) -> None:
    warnings.warn(
        RenamedKeyWarning(
            f"{origin}: {table}.{old} is now called {table}.{new}; the old name still works but will be "
            f"removed in a later release. Fix: write {table}.{new}"
        ),
        stacklevel=3,
    )


def _renamed(raw: Mapping[str, Any], label: str) -> Mapping[str, Any]:
    """``raw`` with every renamed key under its new name; giving both names is an error."""
    for (table, old), new in RENAMED_KEYS.items():
        section = raw.get(table)
        if not isinstance(section, Mapping) or old not in section:
            continue
        if new in section:
            raise InputError(
                label,
                f"{table}.{old}",
                f"is the old name of {table}.{new}, and both are given",
                f"keep {table}.{new} only",
            )
        _warn_renamed(label, table, old, new)
        raw = {**raw, table: {(new if key == old else key): value for key, value in section.items()}}
    return raw


def validate_pipeline(
    raw: Mapping[str, Any], label: str, origins: Mapping[tuple[str, ...], str] | None = None
) -> PipelineConfig:
    """The configuration of ``raw`` (nested dicts), or an InputError naming the file ``label`` (or,
    for a key set by an override, that ``--set``: ``origins`` maps key paths to them) and the key:
    an unknown key with the nearest valid one, a bad value with the field's meaning and range."""
    origins = origins or {}
    raw = _renamed(raw, label)
    try:
        return PipelineConfig.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = [str(p) for p in err["loc"]]
        origin = next(
            (
                o
                for key, o in origins.items()
                if tuple(loc[: len(key)]) == key or tuple(key[: len(loc)]) == tuple(loc)
            ),
            label,
        )
        parent = _model_at(PipelineConfig, loc[:-1])
        if err["type"] == "extra_forbidden":
            raise InputError(
                origin,
                ".".join(loc),
                "unknown key",
                _spelling_fix(loc, sorted(parent.model_fields) if parent else []),
            ) from None
        field = parent.model_fields.get(loc[-1]) if parent else None
        meaning = f"; {loc[-1]}: {_describe(field)}" if field is not None else ""
        raise InputError(
            origin,
            ".".join(loc),
            f"{err['msg']} (got {err.get('input')!r}){meaning}",
            "give a value in that range",
        ) from None


def _spelling_fix(loc: Sequence[str], allowed: list[str]) -> str:
    """The fix for an unknown key: the nearest valid key(s), else where the list of keys is."""
    near = difflib.get_close_matches(loc[-1], allowed, n=3, cutoff=0.6)
    if near:
        prefix = ".".join(loc[:-1])
        return "did you mean " + " or ".join(f"{prefix}.{name}" for name in near) + "?"
    table = ".".join(loc[:-1]) or "the top level"
    return (
        f"check the spelling; {table} has {len(allowed)} keys (lfhcp-data pipelines paper prints them all)"
        if allowed
        else "remove it"
    )


def _describe(field: FieldInfo) -> str:
    """A field's meaning and range, for an error: 'the seed of ... (an integer, >= 0, <= 10)'."""
    bounds = [
        f"{symbol} {getattr(m, attr)}"
        for m in field.metadata
        for attr, symbol in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<"))
        if getattr(m, attr, None) is not None
    ]
    kind = getattr(field.annotation, "__name__", None) or str(field.annotation).replace("typing.", "")
    detail = ", ".join([kind, *bounds])
    return f"{(field.description or 'a value').rstrip('.')} ({detail})"


def _model_at(model: type[BaseModel], path: Sequence[str | int]) -> type[BaseModel] | None:
    """The configuration model of the table at ``path`` (None where it is no table)."""
    current: type[BaseModel] | None = model
    for part in path:
        field = current.model_fields.get(str(part)) if current else None
        annotation = field.annotation if field else None
        if annotation is not None and not isinstance(annotation, type):  # a union of tables: the first
            annotation = next((a for a in get_args(annotation) if isinstance(a, type)), None)
        current = annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
    return current
