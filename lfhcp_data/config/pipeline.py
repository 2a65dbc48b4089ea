"""A pipeline file (TOML, one table per stage) plus ``--set stage.key=value`` overrides, validated strictly."""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, ValidationError

from ..errors import InputError
from .base import StrictModel
from .coverage import CoverageConfig
from .filter import FilterConfig
from .hallucinate import HallucinateConfig
from .ingest import IngestConfig
from .render import RenderConfig
from .report import ReportConfig
from .sample import SampleConfig
from .window import WindowConfig

PIPELINES_DIR = Path(__file__).resolve().parents[2] / "pipelines"
DEFAULT_PIPELINE = "quick"


class PipelineConfig(StrictModel):
    """Every stage's parameters; a stage's fingerprint covers only its own table."""

    ingest: IngestConfig = Field(default_factory=IngestConfig, description="Odometry ingest and resampling.")
    window: WindowConfig = Field(default_factory=WindowConfig, description="Windowing of plans.")
    hallucinate: HallucinateConfig = Field(default_factory=HallucinateConfig, description="Training of the hallucination network h_psi.")
    filter: FilterConfig = Field(default_factory=FilterConfig, description="Critical-point sampling, selection and filtering.")
    sample: SampleConfig = Field(default_factory=SampleConfig, description="Obstacle trajectories through the critical points, and augmentation.")
    render: RenderConfig = Field(default_factory=RenderConfig, description="LiDAR rendering into dataset format v1.")
    coverage: CoverageConfig = Field(default_factory=CoverageConfig, description="Dataset Coverage Score: bins, curve and extra scores.")
    report: ReportConfig = Field(default_factory=ReportConfig, description="The self-contained HTML report.")


def resolve_pipeline_path(name_or_path: str | Path) -> Path:
    """A pipeline given by name (``quick``, ``paper``: files in the project's ``pipelines/``) or by path."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        if not candidate.is_file():
            raise InputError(str(candidate), "--pipeline", "no such pipeline file", "give a path to a .toml file or a name: quick, paper")
        return candidate
    named = PIPELINES_DIR / f"{name_or_path}.toml"
    if not named.is_file():
        known = ", ".join(sorted(p.stem for p in PIPELINES_DIR.glob("*.toml"))) or "none found"
        raise InputError(str(name_or_path), "--pipeline", "unknown pipeline name", f"use one of: {known}, or a path to a .toml file")
    return named


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``stage.key=value`` into a key path and a TOML-typed value (bare words stay strings)."""
    key, sep, raw = text.partition("=")
    path = [part.strip() for part in key.split(".")]
    if not sep or len(path) < 2 or not all(path):
        raise InputError("--set", text, "an override must look like stage.key=value", "write for example --set window.stride=1")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def _set_nested(table: dict[str, Any], path: list[str], value: Any, origin: str) -> None:
    for part in path[:-1]:
        node = table.setdefault(part, {})
        if not isinstance(node, dict):
            raise InputError("--set", origin, f"{part} is a value, not a table", "override a key inside a table")
        table = node
    table[path[-1]] = value


def _allowed_keys(model: type[BaseModel], loc: Sequence[str | int]) -> list[str]:
    """The field names valid at the parent of ``loc`` (for 'did you mean' style messages)."""
    current: type[BaseModel] | None = model
    for part in loc[:-1]:
        field = current.model_fields.get(str(part)) if current else None
        annotation = field.annotation if field else None
        current = annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
    return sorted(current.model_fields) if current else []


def load_pipeline(name_or_path: str | Path = DEFAULT_PIPELINE, overrides: Sequence[str] = ()) -> tuple[PipelineConfig, Path]:
    """Read, override and validate a pipeline; errors name the file (or the --set) and the key."""
    path = resolve_pipeline_path(name_or_path)
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(path), "toml", f"not valid TOML ({exc})", "fix the syntax at the line shown") from None
    origins: dict[tuple[str, ...], str] = {}
    for text in overrides:
        key_path, value = parse_override(text)
        _set_nested(raw, key_path, value, text)
        origins[tuple(key_path)] = f"--set {text}"
    try:
        return PipelineConfig.model_validate(raw), path
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = [str(p) for p in err["loc"]]
        origin = origins.get(tuple(loc), str(path))
        if err["type"] == "extra_forbidden":
            allowed = ", ".join(_allowed_keys(PipelineConfig, loc)) or "(none)"
            raise InputError(origin, ".".join(loc), "unknown key", f"check the spelling; valid keys here: {allowed}") from None
        raise InputError(origin, ".".join(loc), err["msg"], f"give a valid value (got {err.get('input')!r})") from None
