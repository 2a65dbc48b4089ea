"""The base of every configuration model: strict (no unknown keys, no coercion), immutable, finite."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

#: The largest seed any stage accepts: it must fit the int64 and uint64 columns and generators it feeds.
MAX_SEED = 2**63 - 1


class StrictModel(BaseModel):
    """A frozen pydantic model that rejects unknown keys (a typo in a TOML file is an error), values of
    the wrong type (``true`` for a count, ``1.5`` for an integer) and non-finite numbers (``inf``, ``nan``).

    Tuple-valued fields declare ``strict=False`` so that TOML and JSON arrays (lists) fill them.
    """

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, strict=True, allow_inf_nan=False
    )
