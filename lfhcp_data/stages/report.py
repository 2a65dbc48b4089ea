"""Stage ``report``: one self-contained ``report.html`` a researcher can show a colleague.

Reads every upstream stage's outputs and manifest (never writing outside ``<run>/report/``) and
lays out, in order: the DCS table and curve (paper Table II and "DCS increases with more
samples"), the critical-point map, one window's generated obstacle trajectories with its plan,
phase-1 vs phase-2 reconstructions, the training losses, what each stage kept and dropped, example
LiDAR scans, stage timings and counts, and the lineage and configuration. Figures come from
:mod:`lfhcp_data.report` as PNG bytes and are embedded as data URIs; the page has no script and
loads nothing, so it opens anywhere, offline. The bytes depend only on the upstream outputs.
"""

from __future__ import annotations

import json
from collections import Counter
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from lfhcp_data.config.report import ReportConfig
from lfhcp_data.dataset.format import CRITICAL, MM_PER_M, RANDOM
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.bspline import ODOM_HZ
from lfhcp_data.kernels.frames import to_robot_frame
from lfhcp_data.kernels.selection_rules import ACCEPTED, REASONS
from lfhcp_data.kernels.sensor import FOV_DEG, MAX_RANGE
from lfhcp_data.layout import (
    COVERAGE,
    COVERAGE_DOCUMENT,
    CRITICAL_POINTS,
    DATASET_ZARR,
    FILTER,
    FILTER_DRAWS,
    HALLUCINATE,
    HALLUCINATE_LOG,
    INGEST,
    RECONSTRUCTIONS,
    RENDER,
    REPORT,
    REPORT_PAGE,
    SAMPLE,
    SAMPLE_OUTCOMES,
    SAMPLES_FILE,
    WINDOW,
    WINDOW_ARRAYS,
)
from lfhcp_data.report import html
from lfhcp_data.report.coverage import dcs_curve_png, dcs_subsets_png
from lfhcp_data.report.critical_points import critical_point_map_png, generated_trajectories_png
from lfhcp_data.report.outcomes import outcomes_png
from lfhcp_data.report.reconstructions import reconstructions_png
from lfhcp_data.report.scans import scans_png
from lfhcp_data.report.training import loss_curves_png
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.coverage.document import Coverage, load_coverage
from lfhcp_data.store import atomic
from lfhcp_data.store.arrays import array, open_group, read
from lfhcp_data.store.tables import read_parquet
from lfhcp_data.version import __version__

ACCEPTED_REASON = REASONS[ACCEPTED]  # the filter's reason of an accepted draw
TABLE_II_RULES = (1, 5, 11)  # rows after which the paper's Table II draws a rule


class ReportStage(Stage[ReportConfig]):
    """Every stage's outputs and manifests -> ``report.html`` (figures embedded, no network)."""

    name = REPORT
    upstream = (INGEST, WINDOW, HALLUCINATE, FILTER, SAMPLE, RENDER, COVERAGE)

    def run(self, ctx: StageContext[ReportConfig]) -> StageResult:
        config = ctx.config
        points = _sorted(read_parquet(ctx.upstream_dir(FILTER) / CRITICAL_POINTS))
        windows = read_parquet(ctx.upstream_dir(FILTER) / FILTER_DRAWS)
        samples = read_parquet(ctx.upstream_dir(RENDER) / SAMPLES_FILE, ["window_id", "kind"])
        coverage = load_coverage(ctx.upstream_dir(COVERAGE) / COVERAGE_DOCUMENT)
        sections = [
            coverage_section(coverage, config, ctx.upstream[SAMPLE].extra.get("selection_curves")),
            critical_map_section(points, config),
            trajectories_section(ctx, points, samples, config),
            reconstructions_section(ctx, config),
            training_section(ctx, config),
            outcomes_section(ctx, windows, config),
            scans_section(ctx, samples, config),
            stages_section(ctx),
            lineage_section(ctx),
        ]
        sources = ctx.upstream[INGEST].extra.get("sources", [])
        subtitle = (
            f"{samples.num_rows:,} sequences from {len(sources)} recording(s); "
            f"dataset fingerprint {ctx.upstream['render'].fingerprint[:12]}; lfhcp-data {__version__}"
        )
        document = html.page(config.title, subtitle, sections)
        atomic.write_text(ctx.out / REPORT_PAGE, document)
        figures = document.count("<img ")
        ctx.options.console.print(
            f"report: {ctx.out / REPORT_PAGE} ({len(document) / 1e6:.1f} MB, {figures} figures)"
        )
        return StageResult(
            rows={"sections": len(sections), "figures": figures},
            counts={"bytes": float(len(document.encode()))},
        )


# ---------------------------------------------------------------- coverage


def coverage_section(
    doc: Coverage, config: ReportConfig, selection_curves: dict[str, list[list[float]]] | None = None
) -> html.Section:
    """DCS of the 15 subsets like Table II, the samples curve, and the extra scores.

    The paper's numbers stand only beside the authors'-frame diagnostic computed the paper's way;
    selection_curves (the sample stage's, for ``selection = "coverage"``) add the pool's random and
    coverage-guided curves side by side."""
    grid, frame, four = doc.authors_grid, doc.authors_frame, doc.dcs()
    comparable = frame is not None and frame.comparable
    lines = [
        html.paragraph(
            f"DCS over r, theta, s, psi: {four:.2f} % of {doc.joint_bins:,} joint bins (robot frame, Table I grid, "
            f"S2 = {doc.samples_per_window}), from {doc.points['kept']:,} of {doc.points['seen']:,} critical obstacle-steps "
            f"inside the bounds. The paper's 62.21 % (Dyna-LfLH 11.05 %) was most likely computed in the authors' frame: "
            f"see the diagnostic below, not this number.",
            "headline",
        )
    ]
    if frame is not None:
        against = (
            f"the paper's {frame.paper_dcs:.2f} %"
            if comparable and frame.paper_dcs is not None
            else f"not comparable with the paper's {'11.05' if frame.column == 'dyna-lflh' else '62.21'} %: {frame.differs}"
        )
        lines.append(
            html.paragraph(
                f"Authors' frame ({frame.label}): {frame.subsets[0].dcs:.2f} % over {frame.windows:,} windows and "
                f"{frame.sequences:,} sequences, against {against}."
            )
        )
    elif doc.authors_frame_unavailable is not None:
        lines.append(
            html.paragraph(f"Authors' frame diagnostic: not computed ({doc.authors_frame_unavailable}).")
        )
    extra = doc.comparison_columns()
    header = (
        ["components", "DCS (%)"]
        + (["random obstacles alone (%)"] if doc.random is not None else [])
        + [f"{t} (%)" for t, _ in extra]
    )
    # the figure's bars: this dataset and each column but, beside an lfh-cp diagnostic, the Dyna-LfLH
    # one (another speed range); beside a dyna-lflh diagnostic that column is the comparable one
    other_speeds = frame is None or frame.column != "dyna-lflh"
    columns: dict[str, list[float | None]] = {"this dataset": [s.dcs for s in doc.subsets]}
    columns |= {
        title: values for title, values in extra if not (other_speeds and title.startswith("paper Dyna-LfLH"))
    }
    rows = []
    for i, subset in enumerate(doc.subsets):
        row: list[object] = [", ".join(subset.components), f"{subset.dcs:.2f}"]
        if doc.random is not None:
            row.append(f"{doc.random.subsets[i].dcs:.2f}")
        row += ["" if values[i] is None else f"{values[i]:.2f}" for _, values in extra]
        rows.append(row)
    lines.append(html.table(header, rows, numeric=range(1, len(header)), rules=TABLE_II_RULES))
    if comparable and frame is not None:
        lines.append(html.paragraph(f"Paper columns: Table II; {frame.paper_note}."))
    curves = {"this dataset (robot frame)": [(p.samples, p.dcs) for p in doc.curve]}
    if grid is not None:
        curves["authors' grid, robot frame"] = [(p.samples, p.dcs) for p in grid.curve]
    if frame is not None:
        curves["authors' frame (diagnostic)"] = [(p.samples, p.dcs) for p in frame.curve]
        if frame.paper_curve:
            curves["paper (authors' curve, each point its own render)"] = [
                (p.samples, p.dcs) for p in frame.paper_curve
            ]
    caption = "DCS over all four components using only sample ids below S: no regeneration, the same pass."
    if selection_curves:
        curves["pool, random draws (before render)"] = [(int(s), d) for s, d in selection_curves["random"]]
        curves["pool, coverage-guided picks (before render)"] = [
            (int(s), d) for s, d in selection_curves["coverage"]
        ]
        caption += (
            " The two pool curves are the sample stage's, robot frame, Table I grid, over the same windows: draws below S "
            "(what random selection keeps) against the first S coverage-guided picks, before render drops all-max-range sequences."
        )
    lines.append(html.figure(dcs_curve_png(curves, config.dpi), caption, "DCS against samples per window"))
    lines.append(
        html.figure(
            dcs_subsets_png([", ".join(s.components) for s in doc.subsets], columns, config.dpi),
            "DCS of every component subset, in Table II order.",
            "DCS per component subset",
        )
    )
    if doc.pairs is not None:
        lines.append(
            html.paragraph(
                f"Two-obstacle coverage (beyond the paper): the (r, theta) of the two nearest critical obstacles at the same step fill "
                f"{doc.pairs.dcs:.2f} % of the {doc.pairs.reachable_bins:,} reachable joint bins, from {doc.pairs.points['kept']:,} steps "
                f"with two or more critical obstacles in bounds."
            )
        )
    if doc.approach is not None:
        lines.append(
            html.paragraph(
                f"Approach coverage (beyond the paper): the (r, theta, closing speed) of critical obstacles while they close in on "
                f"the robot fill {doc.approach.dcs:.2f} % of the {doc.approach.joint_bins:,} joint bins, from "
                f"{doc.approach.points['kept']:,} of {doc.approach.points['seen']:,} critical obstacle-steps."
            )
        )
    by = doc.points.get("out_of_bounds_by_component", {})
    lines.append(
        html.table(
            ["obstacle-steps", "critical"] + (["random"] if doc.random else []),
            [
                [k, f"{doc.points[k]:,}"] + ([f"{doc.random.points[k]:,}"] if doc.random else [])
                for k in ("seen", "kept", "out_of_bounds", "missing")
            ]
            + [
                [f"out of bounds in {c}", f"{n:,}"]
                + ([f"{doc.random.points['out_of_bounds_by_component'][c]:,}"] if doc.random else [])
                for c, n in by.items()
            ],
            numeric=(1, 2),
        )
    )
    return html.Section("coverage", "Dataset coverage", "".join(lines))


# ---------------------------------------------------------------- critical points


def _sorted(points: pa.Table) -> pa.Table:
    """The filter's critical points (of every accepted draw), by window and rank."""
    return points.sort_by([("window_id", "ascending"), ("rank", "ascending")])


def critical_map_section(points: pa.Table, config: ReportConfig) -> html.Section:
    """Every accepted critical point in the window frame, coloured by t_crit (thinned evenly when many)."""
    n = points.num_rows
    take = (
        np.unique(np.linspace(0, n - 1, min(n, config.max_points)).round().astype(np.int64))
        if n
        else np.zeros(0, np.int64)
    )
    xy = np.stack([points.column("x").to_numpy()[take], points.column("y").to_numpy()[take]], axis=-1)
    n_windows = len(np.unique(points.column("window_id").to_numpy()))
    caption = (
        f"{n:,} critical points of {n_windows:,} accepted windows ({n / max(n_windows, 1):.2f} per window), each the obstacle "
        f"centre at its critical time, in the frame of its window's plan start"
        + (f"; {len(take):,} drawn" if len(take) < n else "")
        + "."
    )
    body = html.figure(
        critical_point_map_png(xy, points.column("t_crit_s").to_numpy()[take], config.dpi),
        caption,
        "critical point map",
    )
    return html.Section("critical-points", "Critical-point map", body)


def trajectories_section(
    ctx: StageContext[ReportConfig], points: pa.Table, samples: pa.Table, config: ReportConfig
) -> html.Section:
    """One window's plan, critical points and the obstacle trajectories generated through them."""
    title = "Generated obstacle trajectories"
    seq_window = samples.column("window_id").to_numpy()
    critical_seq = samples.column("kind").to_numpy(zero_copy_only=False) == "critical"
    rendered = set(np.unique(seq_window[critical_seq]).tolist())
    counts = Counter(w for w in points.column("window_id").to_pylist() if w in rendered)
    w = (
        config.trajectory_window
        if config.trajectory_window is not None
        else (min(counts, key=lambda k: (-counts[k], k)) if counts else None)
    )
    if w is None or w not in counts:
        what = f"window {w}" if w is not None else "no accepted window"
        return html.Section(
            "trajectories",
            title,
            html.missing(f"{what} has no rendered critical sequences to draw (report.trajectory_window)."),
        )
    mine = points.filter(pc.equal(points.column("window_id"), w))
    centres = np.stack([mine.column("x").to_numpy(), mine.column("y").to_numpy()], axis=-1)
    plan = read(open_group(ctx.upstream_dir(WINDOW) / WINDOW_ARRAYS), "plan_pos", w).astype(np.float64)
    steps = np.clip(np.round(mine.column("t_crit_s").to_numpy() * ODOM_HZ).astype(np.int64), 0, len(plan) - 1)
    rows = np.flatnonzero((seq_window == w) & critical_seq)
    group = open_group(ctx.upstream_dir(RENDER) / DATASET_ZARR)
    kind = np.asarray(array(group, "obstacle_kind").get_orthogonal_selection((rows,)))
    seq, slot = np.nonzero(kind == CRITICAL)
    if not len(seq):
        return html.Section(
            "trajectories",
            title,
            html.missing(f"the rendered sequences of window {w} hold no critical obstacle."),
        )
    tracks_all = np.asarray(array(group, "obstacles").get_orthogonal_selection((rows,)))  # (m, K, 47, 2)
    radius = np.asarray(array(group, "obstacle_radius").get_orthogonal_selection((rows,)))
    point = np.concatenate([np.arange(c) for c in np.bincount(seq, minlength=len(rows))]).astype(np.int64)
    limit = min(len(seq), config.max_trajectories)
    png = generated_trajectories_png(
        plan,
        centres,
        plan[steps],
        tracks_all[seq, slot][:limit],
        point[:limit],
        float(radius[seq[0], slot[0]]),
        config.dpi,
    )
    caption = (
        f"Window {w}: the robot plan (green), its {len(centres)} critical points (circles, at the obstacle's critical time) and "
        f"{limit:,} of the {len(seq):,} obstacle trajectories sampled through them over {len(rows):,} rendered samples, at the scan steps."
    )
    return html.Section(
        "trajectories", title, html.figure(png, caption, f"generated obstacle trajectories of window {w}")
    )


# ---------------------------------------------------------------- hallucinate


def reconstructions_section(ctx: StageContext[ReportConfig], config: ReportConfig) -> html.Section:
    """Plans decoded with the phase-1 obstacles and with the phase-2 obstacles at their critical points."""
    title = "Phase 1 vs phase 2 reconstructions"
    group = open_group(ctx.upstream_dir(HALLUCINATE) / RECONSTRUCTIONS)
    n = min(array(group, "window_id").shape[0], config.reconstruction_panels)
    if n == 0:
        return html.Section(
            "reconstructions",
            title,
            html.missing(
                "the hallucinate stage saved no reconstructions (hallucinate.reconstruction_windows = 0)."
            ),
        )
    radius = group.attrs.get("obstacle_radius")
    if not isinstance(radius, int | float):
        raise InputError(
            f"{ctx.upstream_dir(HALLUCINATE) / RECONSTRUCTIONS}",
            "obstacle_radius",
            f"attribute is {radius!r}, not a number",
            "re-run the hallucinate stage",
        )
    a = {
        name: read(group, name, slice(0, n))
        for name in (
            "window_id",
            "plan_pos",
            "p1_positions",
            "p2_positions",
            "p1_loss",
            "p2_loss",
            "p1_centres",
            "p2_centres",
        )
    }
    png = reconstructions_png(
        a["window_id"].tolist(),
        a["plan_pos"],
        a["p1_positions"],
        a["p2_positions"],
        a["p1_loss"],
        a["p2_loss"],
        a["p1_centres"],
        a["p2_centres"],
        radius,
        config.dpi,
    )
    caption = (
        "The plan p (green) and its reconstructions by the decoder: with the phase-1 obstacles, always present (blue; blue "
        "outlines), and with the final network's obstacles present only at their critical times (orange, dashed; red discs)."
    )
    rows = [[int(w), f"{x:.4g}", f"{y:.4g}"] for w, x, y in zip(a["window_id"], a["p1_loss"], a["p2_loss"])]
    table = html.table(["window", "P1 loss", "P2 loss"], rows, numeric=(1, 2))
    return html.Section(
        "reconstructions", title, html.figure(png, caption, "phase 1 vs phase 2 reconstructions") + table
    )


def training_section(ctx: StageContext[ReportConfig], config: ReportConfig) -> html.Section:
    """Every loss term the training log holds, per epoch, and the last epoch of each phase."""
    log = read_parquet(ctx.upstream_dir(HALLUCINATE) / HALLUCINATE_LOG)
    names = [c for c in log.column_names if c.endswith("_loss")]
    epoch = log.column("epoch").to_numpy()
    phase = log.column("phase").to_numpy()
    tau = (
        log.column("tau").to_numpy().astype(np.float64)
        if "tau" in log.column_names
        else np.full(len(epoch), np.nan)
    )
    losses = {name: log.column(name).to_numpy().astype(np.float64) for name in names}
    body = html.figure(
        loss_curves_png(epoch, losses, phase, tau, config.dpi),
        f"Per-epoch means of every logged term over {len(epoch):,} epochs; phase 2 shaded; tau dotted (right axis).",
        "training losses",
    )
    last = [int(np.flatnonzero(phase == p)[-1]) for p in (1, 2) if (phase == p).any()]
    body += html.table(
        ["epoch", "phase"] + names,
        [[int(epoch[i]), int(phase[i])] + [f"{losses[n][i]:.4g}" for n in names] for i in last],
        numeric=range(2, 2 + len(names)),
    )
    return html.Section("training", "Training losses", body)


# ---------------------------------------------------------------- stage outcomes


def outcomes_section(
    ctx: StageContext[ReportConfig], filter_windows: pa.Table, config: ReportConfig
) -> html.Section:
    """What filter, sample and render kept, and every reason they dropped the rest."""
    reasons = Counter(filter_windows.column("reason").to_pylist())
    stages: dict[str, dict[str, int]] = {
        "filter (draws)": {ACCEPTED_REASON: reasons.pop(ACCEPTED_REASON, 0), **reasons}
    }
    accepted = np.unique(
        filter_windows.filter(filter_windows.column("accepted")).column("window_id").to_numpy()
    )
    sampled = read_parquet(ctx.upstream_dir(SAMPLE) / SAMPLE_OUTCOMES)
    mine = sampled.filter(pa.array(np.isin(sampled.column("window_id").to_numpy(), accepted)))
    made = mine.column("critical_sequences").to_numpy() > 0
    dropped = Counter(r or "no sequences" for r, m in zip(mine.column("reason").to_pylist(), made) if not m)
    stages["sample (accepted windows)"] = {"sampled": int(made.sum()), **dropped}
    render = ctx.upstream[RENDER]
    drops = {k.removeprefix("dropped."): int(v) for k, v in render.counts.items() if k.startswith("dropped.")}
    stages["render (sequences)"] = {"kept": int(render.rows.get("sequences", 0)), **drops}
    kept = {
        "filter (draws)": ACCEPTED_REASON,
        "sample (accepted windows)": "sampled",
        "render (sequences)": "kept",
    }
    rows = [
        [stage, outcome, f"{n:,}", f"{100 * n / max(sum(c.values()), 1):.1f}"]
        for stage, c in stages.items()
        for outcome, n in c.items()
    ]
    open_space = int(sampled.column("open_space_sequences").to_numpy().sum())
    body = (
        html.figure(
            outcomes_png(stages, kept, config.dpi),
            "Kept (green) and dropped (red, by reason) at each stage.",
            "stage outcomes",
        )
        + html.table(["stage", "outcome", "count", "share (%)"], rows, numeric=(2, 3))
        + html.paragraph(
            f"{len(accepted):,} windows accepted by filter; open-space sequences added by sample (obstacle-free, fast, "
            f"goal-aligned windows): {open_space:,}."
        )
    )
    return html.Section("outcomes", "Acceptance and drop reasons", body)


# ---------------------------------------------------------------- scans


def _robot_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Window-frame points (k, 2) seen from a robot at pose (3,) x, y, yaw: (k, 2) x ahead, y left."""
    d = points - pose[:2]
    return np.stack(to_robot_frame(d[:, 0], d[:, 1], pose[2]), axis=-1)


def scans_section(ctx: StageContext[ReportConfig], samples: pa.Table, config: ReportConfig) -> html.Section:
    """A few critical sequences' scans at one step, evenly spread over the dataset."""
    critical = np.flatnonzero(samples.column("kind").to_numpy(zero_copy_only=False) == "critical")
    if not len(critical):
        return html.Section(
            "scans", "Example LiDAR scans", html.missing("the dataset has no critical sequences.")
        )
    rows = np.unique(
        critical[
            np.linspace(0, len(critical) - 1, min(config.example_scans, len(critical)))
            .round()
            .astype(np.int64)
        ]
    )
    group = open_group(ctx.upstream_dir(RENDER) / DATASET_ZARR)
    step = config.scan_step
    ranges = (
        np.asarray(array(group, "scans").get_orthogonal_selection((rows, step))).astype(np.float64) / MM_PER_M
    )  # (n, 720)
    pose = np.asarray(array(group, "pose").get_orthogonal_selection((rows, step))).astype(
        np.float64
    )  # (n, 3)
    centres = np.asarray(
        array(group, "obstacles").get_orthogonal_selection((rows, slice(None), step))
    ).astype(np.float64)  # (n, K, 2)
    kind = np.asarray(array(group, "obstacle_kind").get_orthogonal_selection((rows,)))
    local = [_robot_frame(centres[i], pose[i]) for i in range(len(rows))]
    png = scans_png(
        ranges,
        FOV_DEG,
        MAX_RANGE,
        [p[k == CRITICAL] for p, k in zip(local, kind)],
        [p[k == RANDOM] for p, k in zip(local, kind)],
        [f"sequence {r}, t = {step / 10:.1f} s" for r in rows],
        config.dpi,
    )
    caption = (
        f"Scan {step} of {len(rows)} critical sequences: {FOV_DEG:.0f} degree field of view, forward up, {MAX_RANGE:.0f} m range "
        "(grey: no return); obstacle centres critical x, random o."
    )
    return html.Section("scans", "Example LiDAR scans", html.figure(png, caption, "example LiDAR scans"))


# ---------------------------------------------------------------- manifests


def _pairs(values: dict[str, Any], limit: int = 12) -> str:
    items = [
        f"{k} {v:,.6g}" if isinstance(v, float) else f"{k} {v:,}" if isinstance(v, int) else f"{k} {v}"
        for k, v in values.items()
    ]
    return ", ".join(items[:limit]) + (f", ... ({len(items) - limit} more)" if len(items) > limit else "")


def stages_section(ctx: StageContext[ReportConfig]) -> html.Section:
    """Wall time, rows and counts of every upstream stage, from its manifest."""
    manifests = [ctx.upstream[name] for name in ReportStage.upstream]
    rows = [
        [
            m.stage,
            f"{m.wall_time_s:,.1f}",
            _pairs(m.rows),
            _pairs(m.counts),
            m.code.sha256[:12],
            m.created_at.isoformat(timespec="seconds"),
        ]
        for m in manifests
    ]
    total = sum(m.wall_time_s for m in manifests)
    body = html.table(
        ["stage", "wall time (s)", "rows", "counts", "code", "finished"], rows, numeric=(1,)
    ) + html.paragraph(f"Total: {total:,.1f} s.")
    return html.Section("stages", "Stage timings and counts", body)


def lineage_section(ctx: StageContext[ReportConfig]) -> html.Section:
    """Every stage's fingerprint and inputs, the source recordings, and each stage's configuration."""
    manifests = [ctx.upstream[name] for name in ReportStage.upstream]
    rows = [
        [m.stage, m.fingerprint, ", ".join(f"{k} {v[:12]}" for k, v in m.inputs.items()), m.package_version]
        for m in manifests
    ]
    sources = ctx.upstream[INGEST].extra.get("sources", [])
    body = html.table(["stage", "fingerprint", "inputs", "package"], rows)
    if sources:
        keys = list(sources[0])
        body += html.table(keys, [[s.get(k, "") for k in keys] for s in sources])
    body += "".join(
        html.details(
            f"{m.stage} configuration", html.preformatted(json.dumps(m.config, indent=2, sort_keys=True))
        )
        for m in manifests
    )
    return html.Section("lineage", "Lineage and configuration", body)
