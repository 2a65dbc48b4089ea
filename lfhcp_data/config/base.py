"""The base of every configuration model: strict (no unknown keys), immutable, JSON-serialisable."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    """A frozen pydantic model that rejects unknown keys, so a typo in a TOML file is an error."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)
