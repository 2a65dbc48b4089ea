"""Parameters of the ``coverage`` stage: the Dataset Coverage Score's bins (docs/method.md section 8).

The defaults are the paper's Table I. The bin rule itself (docs/method.md section 8's ``ceil`` count, edges from
``low``, a value equal to ``high`` in the last bin) is fixed by the coverage kernel, so only the
bounds and resolutions are configurable.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, SerializerFunctionWrapHandler, field_validator, model_serializer, model_validator

from lfhcp_data.config.base import StrictModel
from lfhcp_data.kernels.coverage.bins import TABLE_I

AuthorsColumn = Literal["lfh-cp", "dyna-lflh"]
LFH_CP_COLUMN: AuthorsColumn = "lfh-cp"
DYNA_LFLH_COLUMN: AuthorsColumn = "dyna-lflh"
"""The columns of the paper's Table II the authors'-frame diagnostic can be scored as (``authors_column``)."""


class ComponentBins(StrictModel):
    """Bounds and resolution of one coverage component: values in [low, high], bins of ``resolution``."""

    low: float = Field(description="Lower bound (component's unit); a value below it does not count.")
    high: float = Field(description="Upper bound; a value equal to it falls in the last bin.")
    resolution: float = Field(gt=0, description="Bin width (component's unit).")

    @model_validator(mode="after")
    def _ordered(self) -> ComponentBins:
        if not self.high > self.low:
            raise ValueError(f"high ({self.high}) must exceed low ({self.low})")
        if (self.high - self.low) / self.resolution > 100_000:
            raise ValueError(
                f"{(self.high - self.low) / self.resolution:.0f} bins is more than 100,000 per component"
            )
        return self


def _table_one(name: str) -> ComponentBins:
    """Table I's bins of component ``name``."""
    low, high, resolution = TABLE_I[name]
    return ComponentBins(low=low, high=high, resolution=resolution)


def _table_one_text(name: str) -> str:
    """Table I's bins of component ``name`` as the descriptions write them: "Table I 0.15 .. 2, 0.1"."""
    low, high, resolution = TABLE_I[name]
    return f"Table I {low:g} .. {high:g}, {resolution:g}"


class CoverageConfig(StrictModel):
    """Which obstacle-steps are binned how, and which extra scores are computed beside the headline."""

    r: ComponentBins = Field(
        default_factory=lambda: _table_one("r"),
        description=f"r: centre distance minus radius (m); {_table_one_text('r')}.",
    )
    theta: ComponentBins = Field(
        default_factory=lambda: _table_one("theta"),
        description=f"theta: bearing of the obstacle in the robot frame (deg); {_table_one_text('theta')}.",
    )
    s: ComponentBins = Field(
        default_factory=lambda: _table_one("s"),
        description=f"s: obstacle speed (m/s); {_table_one_text('s')}.",
    )
    psi: ComponentBins = Field(
        default_factory=lambda: _table_one("psi"),
        description=f"psi: obstacle heading in the robot frame (deg); {_table_one_text('psi')}.",
    )
    curve_samples: list[int] = Field(
        default_factory=lambda: [1, 2, 5, 10, 20, 50],
        description="S of the samples-vs-coverage curve (sample ids below S); those below the dataset's S2 are kept and S2 is added.",
    )
    pairs: bool = Field(
        True,
        description="Also score the (r, theta) of the two nearest critical obstacles at each step (multi-obstacle coverage).",
    )
    random_obstacles: bool = Field(
        True, description="Also score the random (augmentation) obstacles, separately from the headline."
    )
    authors_grid: bool = Field(
        True,
        description="Also score on the authors' notebook grid (19 x 73 x 11 x 73 bins over r, theta, s, psi for Table I; visualization/coverage_metric.ipynb), in the robot frame.",
    )
    authors_frame: bool = Field(
        True,
        description=(
            "Also score the authors'-frame diagnostic, the likeliest way the paper's Table II was computed (the public DCS function is unpublished): theta and psi turned by each window's world "
            "base yaw, as the public renderer's coverage inputs were (sd_psi saved before the base yaw is removed, LfD_2D/render_demo_2D_mpi.py:317-321), "
            "on the authors' grid, over every 4th accepted window (render_demo_2D_mpi.py:32, 899) and sample ids below 50 (the paper's S2). Not a "
            "robot-frame DCS. Needs the run's window and filter stages: a published dataset reports it as null, with the reason."
        ),
    )
    authors_column: AuthorsColumn = Field(
        LFH_CP_COLUMN,
        description=(
            "Which column of the paper's Table II the authors'-frame diagnostic is scored as, with that column's settings, and shown "
            "beside: lfh-cp (the render's recipe above, beside both paper columns) or dyna-lflh (visualization/coverage_metric.ipynb "
            "cell 3: every accepted window, sample ids below 1, speed bounds [0, 1] m/s on the authors' grid, tracks every 5th "
            "step; beside the paper's Dyna-LfLH column). The robot-frame headline keeps the configured bins either way. "
            "Left out of the dump when lfh-cp, so an LfH-CP table's fingerprint is what it was before this key."
        ),
    )
    sequences_per_task: int | None = Field(
        None,
        ge=1,
        le=1_000_000,
        description="Sequences read per parallel task (sequences); None = one dataset shard. Never changes the result.",
    )

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> Any:
        """The dump without ``authors_column`` when it is lfh-cp (the fingerprint of every earlier table)."""
        data = handler(self)
        if self.authors_column == LFH_CP_COLUMN:
            data.pop("authors_column", None)
        return data

    @field_validator("curve_samples")
    @classmethod
    def _counts(cls, value: list[int]) -> list[int]:
        if not value or any(s < 1 for s in value) or sorted(set(value)) != value:
            raise ValueError(
                "curve_samples must be positive sample counts in increasing order, without repeats"
            )
        return value
