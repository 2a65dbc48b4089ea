"""``coverage.json`` and ``coverage.parquet``: the documents the coverage stage writes, and the paper's
numbers they are shown beside."""

from __future__ import annotations

import math
from typing import Any

import pyarrow as pa
from pydantic import BaseModel, ConfigDict, ValidationError

from lfhcp_data.errors import InputError
from lfhcp_data.kernels.coverage import COMPONENTS, PAPER_SUBSETS
from lfhcp_data.store.location import StorePath

COVERAGE_FORMAT = "lfhcp-coverage/1"

#: The paper's Table II, (LfH-CP, Dyna-LfLH) percent per subset, in PAPER_SUBSETS order. Both were most likely
#: computed in the authors' frame (``authors.py``); the Dyna-LfLH column with speed bounds [0, 1] m/s.
PAPER_TABLE_II: dict[tuple[str, ...], tuple[float, float]] = dict(
    zip(
        PAPER_SUBSETS,
        [
            (62.21, 11.05),
            (100.0, 74.61),
            (99.18, 49.30),
            (100.0, 69.6),
            (93.20, 40.49),
            (100.0, 99.13),
            (100.0, 89.47),
            (100.0, 89.40),
            (100.0, 86.52),
            (100.0, 89.06),
            (100.0, 91.41),
            (100.0, 89.47),
            (100.0, 100.0),
            (100.0, 100.0),
            (100.0, 100.0),
        ],
    )
)
#: The authors' samples-vs-coverage curve: the polyline of ``visualization/media/dcs.pdf`` mapped through its
#: axis ticks (docs/method.md section 8 rounds it to 24, 39, 62, 70). Each point is a render of its own S2.
PAPER_CURVE: tuple[tuple[int, float], ...] = ((10, 23.81), (20, 39.34), (50, 62.21), (100, 70.23))


class _Doc(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SubsetDcs(_Doc):
    """DCS of one component subset, percent."""

    components: list[str]
    dcs: float


class CurvePoint(_Doc):
    """DCS (percent) using only the samples with id below ``samples``."""

    samples: int
    dcs: float


class PaperRow(_Doc):
    """One subset next to the paper's Table II: ``paper`` (LfH-CP) and ``paper_dyna_lflh`` are given only
    beside a score computed that column's way (the authors' frame and grid: for LfH-CP on Table I's
    bounds at S2 >= 50, with Dyna-LfLH's beside it; for Dyna-LfLH with its speed bounds, ``paper`` then
    None), else None."""

    components: list[str]
    dcs: float
    paper: float | None
    paper_dyna_lflh: float | None


class BinsInfo(_Doc):
    """One component's grid."""

    low: float
    high: float
    resolution: float
    n_bins: int
    rule: str


class Scores(_Doc):
    """All 15 subsets of some obstacles and the kernel's point counts."""

    subsets: list[SubsetDcs]
    points: dict[str, Any]


class PairScores(_Doc):
    """Two-obstacle coverage: (r, theta) of the two nearest critical obstacles at a step."""

    dcs: float
    reachable_bins: int
    curve: list[CurvePoint]
    points: dict[str, Any]


class ApproachScores(_Doc):
    """Approach coverage: (r, theta, closing speed) of critical obstacles while they close in
    (docs/method.md section 8), over every joint bin of ``bins``."""

    dcs: float
    joint_bins: int
    bins: dict[str, BinsInfo]
    curve: list[CurvePoint]
    points: dict[str, Any]


class AuthorsGrid(_Doc):
    """The headline's obstacle-steps (robot frame) on the authors' notebook grid; the paper's numbers are
    not beside it (``PaperRow``: its frame is not theirs), so ``paper`` and ``paper_curve`` are None."""

    bins: dict[str, BinsInfo]
    subsets: list[PaperRow]
    curve: list[CurvePoint]
    paper_curve: list[CurvePoint] | None


class AuthorsFrame(_Doc):
    """The authors'-frame diagnostic (``label`` says what it is): the DCS the way the paper's ``column``
    of Table II was most likely computed (lfh-cp or dyna-lflh, ``coverage.authors_column``), beside
    that column (and, for lfh-cp, the authors' curve) when ``differs`` is None; else ``differs`` says
    what is not the paper's and the paper's numbers are left out."""

    label: str
    windows: int
    sequences: int
    samples_below: int
    bins: dict[str, BinsInfo]
    subsets: list[PaperRow]
    curve: list[CurvePoint]
    paper_curve: list[CurvePoint] | None
    differs: str | None
    paper_note: str
    column: str = "lfh-cp"

    @property
    def paper_dcs(self) -> float | None:
        """The paper's four-way number of this diagnostic's column, None when not comparable."""
        row = self.subsets[0]
        return row.paper_dyna_lflh if self.column == "dyna-lflh" else row.paper

    @property
    def settings(self) -> str:
        """What titles add for a diagnostic scored other than LfH-CP's way ("" for lfh-cp)."""
        return ", Dyna-LfLH's settings" if self.column == "dyna-lflh" else ""

    @property
    def comparable(self) -> bool:
        """Whether this was computed the paper's way, so the paper's numbers may stand beside it."""
        return self.differs is None and self.paper_dcs is not None


class Coverage(_Doc):
    """``coverage.json``: the headline (critical obstacles only) first, then what else was scored.

    ``points``: obstacle-steps seen, kept (all four components in bounds), out_of_bounds, missing
    (NaN) and out_of_bounds_by_component. ``samples_per_window`` is the dataset's S2 (largest sample
    id + 1); the curve stops there. ``obstacles``: critical and random obstacle slots in the dataset.
    ``authors_frame``: the diagnostic, or None with ``authors_frame_unavailable`` saying why (None
    too when it was not asked for). ``curve_sequences``: the sequences each ``curve`` point scores
    (sample ids below its S), in the same order, so datasets of other S2 compare per sequence (None
    in a document written before it). ``approach``: the approach coverage (None in a document
    written before it).
    """

    subsets: list[SubsetDcs]
    curve: list[CurvePoint]
    points: dict[str, Any]
    format: str = COVERAGE_FORMAT
    bins: dict[str, BinsInfo]
    joint_bins: int
    sequences: int
    samples_per_window: int
    obstacles: dict[str, int]
    random: Scores | None
    pairs: PairScores | None
    authors_grid: AuthorsGrid | None
    authors_frame: AuthorsFrame | None = None
    authors_frame_unavailable: str | None = None
    curve_sequences: list[int] | None = None
    approach: ApproachScores | None = None

    def sequence_curve(self) -> list[tuple[int, float]]:
        """The headline curve as (sequences scored, DCS %) points; [] without ``curve_sequences``."""
        if self.curve_sequences is None:
            return []
        return [(n, p.dcs) for n, p in zip(self.curve_sequences, self.curve)]

    def dcs(self, components: tuple[str, ...] = COMPONENTS) -> float:
        """The headline DCS of one subset (all four components by default), percent."""
        wanted = sorted(components)
        return next(s.dcs for s in self.subsets if sorted(s.components) == wanted)

    def comparison_columns(self) -> list[tuple[str, list[float | None]]]:
        """Table II's columns beside the headline, (title, one value per subset) each: the authors' grid
        in the robot frame, the authors'-frame diagnostic and, only when that diagnostic is computed the
        paper's way, the paper's columns it stands beside: LfH-CP's and Dyna-LfLH's for an lfh-cp
        diagnostic, Dyna-LfLH's alone for a dyna-lflh one (both labelled with the speed bounds of theirs)."""
        columns: list[tuple[str, list[float | None]]] = []
        if self.authors_grid is not None:
            columns.append(("authors' grid, robot frame", [r.dcs for r in self.authors_grid.subsets]))
        frame = self.authors_frame
        if frame is not None:
            columns.append((f"authors' frame, diagnostic{frame.settings}", [r.dcs for r in frame.subsets]))
            if frame.comparable:
                if frame.subsets[0].paper is not None:
                    columns.append(("paper LfH-CP", [r.paper for r in frame.subsets]))
                columns.append(
                    ("paper Dyna-LfLH, speed [0, 1] m/s", [r.paper_dyna_lflh for r in frame.subsets])
                )
        return columns


def load_coverage(path: StorePath) -> Coverage:
    """A ``coverage.json`` written by this stage, or an InputError naming the file."""
    try:
        return Coverage.model_validate_json(path.read_bytes())
    except FileNotFoundError:
        raise InputError(
            str(path), "file", "missing", "run the coverage stage (lfhcp-data coverage --run RUN)"
        ) from None
    except ValidationError as exc:
        err = exc.errors()[0]
        raise InputError(
            str(path), ".".join(str(p) for p in err["loc"]) or "json", err["msg"], "re-run the coverage stage"
        ) from None


COVERAGE_SCHEMA = pa.schema(
    [
        pa.field(
            "components",
            pa.string(),
            nullable=False,
            metadata={"description": "comma-separated subset, Table II order"},
        ),
        pa.field("n_components", pa.int8(), nullable=False),
        pa.field(
            "joint_bins",
            pa.int64(),
            nullable=False,
            metadata={"description": "bins of the subset's joint grid"},
        ),
        pa.field(
            "occupied_bins",
            pa.int64(),
            nullable=False,
            metadata={"description": "bins holding a critical obstacle-step"},
        ),
        pa.field(
            "dcs",
            pa.float64(),
            nullable=False,
            metadata={"unit": "%", "description": "critical obstacles (the headline)"},
        ),
        pa.field(
            "random_dcs",
            pa.float64(),
            nullable=True,
            metadata={"unit": "%", "description": "random obstacles alone"},
        ),
        pa.field(
            "authors_grid_dcs",
            pa.float64(),
            nullable=True,
            metadata={"unit": "%", "description": "critical obstacles on the authors' grid, robot frame"},
        ),
        pa.field(
            "authors_frame_dcs",
            pa.float64(),
            nullable=True,
            metadata={
                "unit": "%",
                "description": "the authors'-frame diagnostic (coverage.json authors_frame.label)",
            },
        ),
        pa.field(
            "paper_dcs",
            pa.float64(),
            nullable=True,
            metadata={
                "unit": "%",
                "description": "paper Table II, LfH-CP, beside authors_frame_dcs when computed the paper's way",
            },
        ),
        pa.field(
            "paper_dyna_lflh_dcs",
            pa.float64(),
            nullable=True,
            metadata={
                "unit": "%",
                "description": "paper Table II, Dyna-LfLH (speed bounds [0, 1] m/s, not Table I's)",
            },
        ),
    ]
)


def coverage_table(doc: Coverage) -> pa.Table:
    """``coverage.parquet``: one row per subset of ``doc``, in Table II order."""
    n_bins = {name: b.n_bins for name, b in doc.bins.items()}
    joint = [math.prod(n_bins[c] for c in s.components) for s in doc.subsets]
    frame = doc.authors_frame
    column = {
        "components": [",".join(s.components) for s in doc.subsets],
        "n_components": [len(s.components) for s in doc.subsets],
        "joint_bins": joint,
        "occupied_bins": [round(s.dcs * j / 100) for s, j in zip(doc.subsets, joint)],
        "dcs": [s.dcs for s in doc.subsets],
        "random_dcs": [s.dcs for s in doc.random.subsets] if doc.random else [None] * len(joint),
        "authors_grid_dcs": [r.dcs for r in doc.authors_grid.subsets]
        if doc.authors_grid
        else [None] * len(joint),
        "authors_frame_dcs": [r.dcs for r in frame.subsets] if frame else [None] * len(joint),
        "paper_dcs": [r.paper for r in frame.subsets] if frame else [None] * len(joint),
        "paper_dyna_lflh_dcs": [r.paper_dyna_lflh for r in frame.subsets] if frame else [None] * len(joint),
    }
    return pa.Table.from_pydict(column, schema=COVERAGE_SCHEMA)


def headline(doc: Coverage) -> str:
    """One line of the DCS for a console: the robot-frame headline, what it is not, and the diagnostic
    beside the paper's number of its column (62.21 % LfH-CP, 11.05 % Dyna-LfLH) only where it is
    computed that column's way."""
    frame = doc.authors_frame
    lfh_cp, dyna = PAPER_TABLE_II[tuple(doc.subsets[0].components)]
    where = (
        f"the paper's Dyna-LfLH {dyna:.2f} % is in the authors' frame with speed bounds [0, 1] m/s"
        if frame is not None and frame.column == "dyna-lflh"
        else f"the paper's {lfh_cp:.2f} % is in the authors' frame at S2 = 50"
    )
    line = (
        f"DCS {doc.dcs():.2f} % over r, theta, s, psi (robot frame, Table I grid, S2 = {doc.samples_per_window}; "
        f"{where})"
    )
    if frame is not None:
        line += f"; authors' frame (diagnostic{frame.settings}) {frame.subsets[0].dcs:.2f} %"
        line += (
            f" (paper {frame.paper_dcs:.2f} %)"
            if frame.comparable and frame.paper_dcs is not None
            else f" ({frame.differs}: not comparable with the paper)"
        )
    return line
