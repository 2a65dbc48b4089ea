"""Stage ``report`` on a run built by hand (no training): every section present, every text escaped,
no network, deterministic bytes, and every embedded image decodes in headless Chromium."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import zarr
from rich.console import Console

from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.config.report import ReportConfig
from lfhcp_data.layout import CRITICAL_POINTS, FILTER_DRAWS, HALLUCINATE_LOG, RECONSTRUCTIONS
from lfhcp_data.stages.base import Stage, StageContext
from lfhcp_data.stages.coverage.stage import CoverageStage
from lfhcp_data.stages.filter import CRITICAL_POINTS_SCHEMA, DRAWS_SCHEMA
from lfhcp_data.stages.hallucinate import RECONSTRUCTION_ARRAYS, TRAINING_LOG_SCHEMA
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.report import ReportStage
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir
from lfhcp_data.store.tables import write_parquet
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec, write_synthetic
from tests.factories import NO_CODE
from tests.view.browser import chromium

SPEC = SyntheticSpec(windows=10, samples_per_window=6, recordings=1)
HOSTILE = "<script>alert('x')</script> & \"quoted\""  # a config value the report must escape
QUIET = RunOptions(console=Console(quiet=True))


def _fingerprint(stage: str, config: dict) -> str:
    return hashlib.sha256(json.dumps([stage, config], sort_keys=True).encode()).hexdigest()


def _commit(
    run: RunDir, stage: str, config: dict, write, rows=None, counts=None, extra=None
) -> StageManifest:
    """Build one stage folder as the runner would: begin, write, commit."""
    fp = _fingerprint(stage, config)
    write(run.begin(stage, fp))
    manifest = StageManifest(
        stage=stage,
        code=NO_CODE,
        fingerprint=fp,
        config=config,
        inputs={"up": "0" * 64},
        outputs=run.list_outputs(stage),
        rows=rows or {},
        counts=counts or {},
        extra=extra or {},
        wall_time_s=1.5,
        package_version="test",
        created_at=datetime(2025, 1, 1, tzinfo=UTC),
    )
    run.commit(manifest)
    return manifest


def _run_stage(run: RunDir, stage: Stage, config, upstream: dict[str, StageManifest]) -> StageManifest:
    fp = _fingerprint(stage.name, config.model_dump(mode="json"))
    out = run.begin(stage.name, fp)
    result = stage.run(StageContext(run=run, out=out, config=config, upstream=upstream, options=QUIET))
    manifest = StageManifest(
        stage=stage.name,
        code=NO_CODE,
        fingerprint=fp,
        config=config.model_dump(mode="json"),
        inputs={k: m.fingerprint for k, m in upstream.items()},
        outputs=run.list_outputs(stage.name),
        rows=result.rows,
        counts=result.counts,
        extra=result.extra,
        wall_time_s=0.5,
        package_version="test",
        created_at=datetime(2025, 1, 1, tzinfo=UTC),
    )
    run.commit(manifest)
    return manifest


def _plans(n: int) -> np.ndarray:
    """(n, 233, 2) arcs at 1 m/s from the origin facing +x, turning at -0.3 ... 0.3 rad/s."""
    t = np.arange(233) / 50
    omega = np.linspace(-0.3, 0.3, n)[:, None]
    yaw = omega * t
    return np.stack([np.sin(yaw) / omega, (1 - np.cos(yaw)) / omega], axis=-1).astype(np.float32)


def build_run(root: Path) -> tuple[RunDir, dict[str, StageManifest]]:
    """Every upstream stage of report, the files written by hand, render synthetic, coverage for real."""
    run = RunDir(root)
    rng = np.random.default_rng(0)
    w = SPEC.windows
    plans = _plans(w)
    accepted = np.array([not SPEC.is_open_space(i) and i != 2 for i in range(w)])
    ups: dict[str, StageManifest] = {}
    ups["ingest"] = _commit(
        run,
        "ingest",
        {"rate_hz": 50},
        lambda out: None,
        rows={"odometry": 3000},
        extra={"sources": [{"source": "synthetic", "sha256": "synthetic", "rows": 3000, "duration_s": 60.0}]},
    )

    def window(out: Path) -> None:
        group = zarr.open_group(str(out / "windows.zarr"), mode="w", zarr_format=3)
        group.create_array("plan_pos", data=plans)
        half = (
            rng.uniform(-np.pi, np.pi, w) / 2
        )  # each window's world base yaw, for the authors'-frame diagnostic
        ori = np.zeros((w, 233, 4), np.float32)
        ori[..., 2], ori[..., 3] = np.sin(half)[:, None], np.cos(half)[:, None]
        group.create_array("odom_ori", data=ori)

    ups["window"] = _commit(run, "window", {"stride": 8, "note": HOSTILE}, window, rows={"windows": w})

    def hallucinate(out: Path) -> None:
        epochs, phase1 = 40, 20
        e = np.arange(epochs)
        tau = [None if i < phase1 else 2048 * (0.1 / 2048) ** ((i - phase1) / 19) for i in e]
        log = {
            "epoch": e,
            "phase": np.where(e < phase1, 1, 2),
            "tau": tau,
            "hard": e >= 35,
            "recon_loss": 2.0 * np.exp(-e / 10) + 0.01,
            "prior_loss": np.full(epochs, 0.5),
            "obstacle_overlap_loss": np.zeros(epochs),
            "plan_overlap_loss": np.where(e < phase1, 0.0, 0.2),
            "total_loss": 2.5 * np.exp(-e / 12),
            "val_recon_loss": 2.1 * np.exp(-e / 10) + 0.02,
            "prior_weight": np.full(epochs, 0.3),
            "obstacle_overlap_weight": np.zeros(epochs),
            "plan_overlap_weight": np.where(e < phase1, 0.0, 100.0),
            "lr": np.full(epochs, 3e-4),
            "steps": np.full(epochs, 10),
            "decoder_fallbacks": np.zeros(epochs, np.int64),
            "wall_time_s": np.full(epochs, 0.1),
        }
        write_parquet(pa.table(log, schema=TRAINING_LOG_SCHEMA), out / HALLUCINATE_LOG)
        n, heads = 3, 4
        centres = plans[:n, 100:101] + rng.normal(0, 1.0, (n, heads, 2))
        arrays = {
            "window_id": np.arange(n, dtype=np.int64),
            "plan_pos": plans[:n],
            "plan_vel": np.zeros((n, 233, 2), np.float32),
            "reference_pts": plans[:n, ::7][:, :34],
            "p1_positions": plans[:n] + 0.02,
            "p1_velocities": np.zeros((n, 233, 2), np.float32),
            "p1_centres": centres,
            "p1_loss": np.array([0.01, 0.02, 0.015]),
            "p2_positions": plans[:n] - 0.03,
            "p2_velocities": np.zeros((n, 233, 2), np.float32),
            "p2_centres": centres + 0.1,
            "p2_presence": np.zeros((n, heads, 34), np.float32),
            "p2_t_crit": np.full((n, heads), 10, np.int64),
            "p2_loss": np.array([0.012, 0.025, 0.02]),
        }
        assert set(arrays) == set(RECONSTRUCTION_ARRAYS)
        group = zarr.open_group(
            str(out / RECONSTRUCTIONS),
            mode="w",
            zarr_format=3,
            attributes={"obstacle_radius": 0.5, "n_obstacles": heads},
        )
        for name, data in arrays.items():
            group.create_array(name, data=data)

    ups["hallucinate"] = _commit(
        run, "hallucinate", {"obstacle_radius": 0.5, "phase1_epochs": 20}, hallucinate, rows={"epochs": 40}
    )

    def filter_(out: Path) -> None:
        points = []
        for i in np.flatnonzero(accepted):
            for rank in range(1 + i % 3):
                step = 40 + 60 * rank
                centre = plans[i, step] + rng.normal(0, 0.7, 2)
                points.append(
                    {
                        "window_id": i,
                        "sample": 0,
                        "rank": rank,
                        "obstacle": rank,
                        "x": centre[0],
                        "y": centre[1],
                        "t_crit_index": step // 8,
                        "t_crit_s": step / 50,
                        "loss_after": 0.1 / (rank + 1),
                    }
                )
        write_parquet(pa.Table.from_pylist(points, schema=CRITICAL_POINTS_SCHEMA), out / CRITICAL_POINTS)
        draws = [
            {
                "window_id": i,
                "sample": 0,
                "baseline_loss": 1.0,
                "final_loss": 0.05 if a else 0.5,
                "loss_ratio": 0.05 if a else 0.5,
                "n_selected": 2 if a else 0,
                "accepted": bool(a),
                "reason": "accepted" if a else ("loss_ratio" if i == 2 else "no_useful_obstacle"),
                "tries": 1,
                "p1_recon_loss": 0.1,
                "p2_recon_loss": 0.12,
            }
            for i, a in enumerate(accepted)
        ]
        draws.append(
            {**draws[0], "sample": 1, "accepted": False, "reason": "too_close_at_t_crit"}
        )  # a second, rejected draw of window 0
        write_parquet(pa.Table.from_pylist(draws, schema=DRAWS_SCHEMA), out / FILTER_DRAWS)

    ups["filter"] = _commit(
        run,
        "filter",
        {"max_obstacles": 7},
        filter_,
        rows={"windows": w},
        counts={"accepted": float(accepted.sum())},
    )

    def sample(out: Path) -> None:
        made = np.where(accepted, SPEC.samples_per_window, 0)
        made[3] = 0  # one accepted window dropped by sample
        reasons = [
            None if m else ("not_accepted_by_filter" if not a else "critical_collides")
            for m, a in zip(made, accepted)
        ]
        write_parquet(
            pa.table(
                {
                    "window_id": np.arange(w, dtype=np.int64),
                    "critical_sequences": made.astype(np.int32),
                    "open_space_sequences": np.array(
                        [1 if SPEC.is_open_space(i) else 0 for i in range(w)], np.int32
                    ),
                    "reason": pa.array(reasons, pa.string()),
                }
            ),
            out / "windows.parquet",
        )

    curves = {
        "random": [[1, 0.5], [2, 0.9], [5, 1.6], [6, 1.8]],
        "coverage": [[1, 0.7], [2, 1.2], [5, 2.1], [6, 2.3]],
    }
    ups["sample"] = _commit(
        run,
        "sample",
        {"samples_per_window": SPEC.samples_per_window},
        sample,
        rows={"sequences": SPEC.n_sequences},
        extra={"selection_curves": curves},
    )
    ups["render"] = _commit(
        run,
        "render",
        {"rows_per_chunk": 8},
        lambda out: write_synthetic(out, SPEC, rows_per_chunk=8, rows_per_shard=16),
        rows={"sequences": SPEC.n_sequences},
        counts={"dropped.all_max_range": 3.0},
    )
    ups["coverage"] = _run_stage(
        run, CoverageStage(), CoverageConfig(), {name: ups[name] for name in CoverageStage.upstream}
    )
    return run, ups


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The report.html of the hand-built run."""
    run, ups = build_run(tmp_path_factory.mktemp("run"))
    _run_stage(run, ReportStage(), ReportConfig(), ups)
    return run.stage_dir("report") / "report.html"


def test_report_has_every_section_and_figure(report: Path):
    page = report.read_text()
    for anchor in (
        "coverage",
        "critical-points",
        "trajectories",
        "reconstructions",
        "training",
        "outcomes",
        "scans",
        "stages",
        "lineage",
    ):
        assert f'<section id="{anchor}">' in page, anchor
    assert page.count('<img src="data:image/png;base64,') == 8
    assert "62.21" in page and "Dyna-LfLH" in page  # the paper's numbers are named ...
    assert (
        "paper LfH-CP (%)" not in page
    )  # ... but not beside scores computed otherwise (S2 = 6, not the paper's 50)
    assert "not comparable with the paper&#x27;s 62.21 %: S2 = 6 (the paper&#x27;s 50)" in page
    assert "Authors&#x27; frame (diagnostic, not a robot-frame DCS" in page
    assert (
        "the first S coverage-guided picks" in page
    )  # the sample stage's random vs coverage-guided curves, in the figure's caption
    for reason in (
        "loss_ratio",
        "no_useful_obstacle",
        "too_close_at_t_crit",
        "critical_collides",
        "all_max_range",
    ):
        assert reason in page, reason  # the drop reasons of filter, sample and render
    assert "not_accepted_by_filter" not in page  # sample's panel counts only the windows filter accepted


def test_report_escapes_text_and_loads_nothing(report: Path):
    page = report.read_text()
    assert HOSTILE not in page and "<script>" not in page
    assert (
        "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; \\&quot;quoted\\&quot;" in page
    )  # inside the JSON of the config
    assert not re.search(
        r"""(src|href)=["'](?!data:|#)""", page
    )  # no external resource, only data URIs and anchors
    assert "default-src 'none'" in page


def test_report_bytes_depend_only_on_the_run(report: Path, tmp_path: Path):
    run = RunDir(report.parent.parent)
    ups = {name: run.manifest(name) for name in ReportStage.upstream}
    again = RunDir(tmp_path)
    for name in ReportStage.upstream:  # the same upstream folders, elsewhere
        shutil.copytree(run.stage_dir(name), again.stage_dir(name))
    _run_stage(again, ReportStage(), ReportConfig(), ups)
    assert (tmp_path / "report" / "report.html").read_bytes() == report.read_bytes()


PROBE = """<script>
window.addEventListener("load", () => {
  const images = Array.from(document.images);
  document.body.setAttribute("data-images", String(images.length));
  document.body.setAttribute("data-decoded", String(images.filter(i => i.complete && i.naturalWidth > 0).length));
});
</script>"""


def test_every_image_decodes_in_headless_chromium(report: Path, tmp_path: Path):
    binary = chromium()
    probe = tmp_path / "probe.html"
    probe.write_text(
        report.read_text()
        .replace("</body>", PROBE + "</body>")
        .replace("default-src 'none';", "default-src 'none'; script-src 'unsafe-inline';")
    )
    result = subprocess.run(
        [
            binary,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--virtual-time-budget=10000",
            "--dump-dom",
            probe.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,  # a failure shows its output below
    )
    found = re.search(r'data-images="(\d+)" data-decoded="(\d+)"', result.stdout)
    assert found, result.stdout[-2000:] + result.stderr[-2000:]
    assert found.group(1) == found.group(2) == "8"
