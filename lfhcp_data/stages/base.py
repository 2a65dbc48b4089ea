"""What a stage is: a name, its upstream stages, its configuration type and a ``run`` over a context.

A stage's code identity (:mod:`lfhcp_data.store.code_identity`) is derived from its module and
everything that module imports, so this module imports (outside type checking) only what every
stage needs: a change here re-runs every stage, and a stage's own imports decide what else it
depends on.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

from lfhcp_data.config.base import StrictModel
from lfhcp_data.layout import SCRATCH
from lfhcp_data.store.guard import BuildGuard

if TYPE_CHECKING:
    from lfhcp_data.config.pipeline import PipelineConfig
    from lfhcp_data.stages.options import RunOptions
    from lfhcp_data.store.hashing import Hashed
    from lfhcp_data.store.location import StorePath
    from lfhcp_data.store.manifest import StageManifest
    from lfhcp_data.store.run import RunDir

ConfigT = TypeVar("ConfigT", bound=StrictModel)


@dataclass
class StageContext(Generic[ConfigT]):
    """Everything a running stage may touch."""

    run: RunDir
    out: StorePath  # the stage's own folder (on disk or at a URL): the only place it writes
    config: ConfigT  # the stage's table of the pipeline
    upstream: dict[str, StageManifest]
    options: RunOptions
    inputs: dict[str, str] = field(default_factory=dict)  # the fingerprints of what it reads, as planned
    fingerprint: str = ""  # the fingerprint the folder is being built for
    previous: StageManifest | None = (
        None  # what the folder held when the run was planned (a stale stage's old manifest)
    )

    @property
    def guard(self) -> BuildGuard:
        """The guard a task writing into ``out`` checks before each commit (see BuildGuard)."""
        return BuildGuard(self.out, self.fingerprint)

    @property
    def scratch(self) -> StorePath:
        """A folder for resumable work in progress: kept while the stage is partial for this
        fingerprint, never listed as an output, removed when the stage completes."""
        return self.out / SCRATCH

    def upstream_dir(self, stage: str) -> StorePath:
        """The folder of an upstream stage (read-only for this stage)."""
        return self.run.stage_dir(stage)


@dataclass
class StageResult:
    """What a stage reports for its manifest besides its files."""

    rows: dict[str, int] = field(default_factory=dict)
    counts: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    #: output files the stage has hashed already (path relative to its folder -> row): not read again
    hashed: Mapping[str, Hashed] = field(default_factory=dict)


class Stage(ABC, Generic[ConfigT]):
    """One step of the pipeline, configured by its table of the pipeline (of type ``ConfigT``).

    Subclasses set ``name`` (also its folder and its pipeline table), ``upstream``, and implement
    :meth:`run`. The runner identifies the stage's code by its module and everything that imports
    (:func:`lfhcp_data.store.code_identity.code_identity`); ``code_salt`` is an optional extra, never
    needed to make a change re-run.
    """

    name: ClassVar[str]
    upstream: ClassVar[tuple[str, ...]] = ()
    code_salt: ClassVar[str] = ""
    #: What the stage's work uses of the run's options besides the run itself: "device" (a torch
    #: device), "workers" (parallel tasks on an executor). Its command offers only those options.
    uses: ClassVar[frozenset[str]] = frozenset()

    def config(self, pipeline: PipelineConfig) -> ConfigT:
        """This stage's table of the pipeline configuration."""
        table: ConfigT = getattr(pipeline, self.name)
        return table

    def input_fingerprints(
        self, run: RunDir, config: ConfigT, upstream_fingerprints: dict[str, str], options: RunOptions
    ) -> dict[str, str] | None:
        """Fingerprints of what the stage reads (under its ``config``); None when they cannot be known yet."""
        return dict(upstream_fingerprints)

    @abstractmethod
    def run(self, ctx: StageContext[ConfigT]) -> StageResult:
        """Compute the stage's outputs into ``ctx.out``, each file written atomically."""
