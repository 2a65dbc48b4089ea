"""README.md, the dataset card: what a published version is, where it came from, how to load it."""

from __future__ import annotations

import json

from lfhcp_data.dataset.format import ARRAY_SPECS, FORMAT_VERSION
from lfhcp_data.dataset.info import DatasetInfo


def _table(header: list[str], rows: list[list[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def render_card(info: DatasetInfo, url: str) -> str:
    """The Markdown card of ``info``, published at ``url`` (the version folder)."""
    c = info.counts
    sections = [
        f"# LfH-CP training dataset {info.version}",
        "Sequences for learning motion planners among dynamic obstacles, made with LfH-CP (Learning from "
        "Hallucinating Critical Points): obstacles are hallucinated at the critical points of real robot "
        "plans, given trajectories that pass through them, and rendered as 2D LiDAR scans along the plan. "
        f"Each sequence is one plan (window) with one sampled set of obstacle trajectories: {info.k_slots} obstacle "
        "slots, 47 scans of 720 beams at 10 Hz with the robot's pose, commands and goal at each scan.",
        "## Contents\n\n"
        + _table(
            ["", "count"],
            [
                ["sequences", f"{c.sequences:,}"],
                ["windows", f"{c.windows:,}"],
                ["scans", f"{c.scans:,}"],
                ["critical sequences", f"{c.critical_sequences:,}"],
                ["open-space sequences", f"{c.open_space_sequences:,}"],
                ["critical obstacles", f"{c.critical_obstacles:,}"],
                ["random obstacles", f"{c.random_obstacles:,}"],
            ],
        ),
        "## Arrays (`dataset.zarr`, axis 0 = sequence)\n\n"
        + _table(
            ["array", "dtype", "shape", "unit", "meaning"],
            [
                [
                    f"`{name}`",
                    a.dtype,
                    "(" + ", ".join(str(d) for d in a.shape) + ")",
                    ARRAY_SPECS[name].unit if name in ARRAY_SPECS else "",
                    ARRAY_SPECS[name].description if name in ARRAY_SPECS else "",
                ]
                for name, a in info.arrays.items()
            ],
        )
        + f"\n\nChunks of {info.rows_per_chunk} sequences, shards (files) of {info.rows_per_shard}. "
        "`samples.parquet` has one row per sequence (window, sample, kind, obstacle counts, seed, recording, base step).",
        "## Source recordings\n\n"
        + (
            _table(
                ["source", "sha256", "rows", "duration (s)"],
                [
                    [f"`{s.source}`", f"`{s.sha256}`", f"{s.rows:,}", f"{s.duration_s:.1f}"]
                    for s in info.sources
                ],
            )
            if info.sources
            else "Not recorded by the run."
        ),
        "## Coverage (DCS, docs/method.md section 8)\n\n" + _coverage(info),
        "## How to load\n\n```python\nfrom lfhcp_data import LfHCPDataset\n\n"
        f'train = LfHCPDataset("{url}", split="train", history=5, horizon=5)\n'
        "loader = train.dataloader(batch_size=256, num_workers=2)  # chunk-aware shuffling\n"
        "batch = next(iter(loader))  # scans (256, 5, 720) m, past_actions (256, 5, 2), goal (256, 2), future_actions (256, 5, 2)\n```\n\n"
        f"Splits are by window with a gap of {info.splits.gap_steps} odometry steps (fractions "
        + ", ".join(f"{k} {v:g}" for k, v in info.splits.fractions.items())
        + f", seed {info.splits.seed}, blocks of {info.splits.block_steps} steps). Check the files with "
        f"`lfhcp-data verify {url}`.",
        f"## Licence\n\n{info.licence}",
        "## Lineage\n\n"
        + _table(
            ["stage", "code", "fingerprint"],
            [[name, f"`{s.code_version[:12]}`", f"`{s.fingerprint}`"] for name, s in info.lineage.items()],
        ),
        "## Configuration\n\n```json\n" + json.dumps(info.config, indent=2, sort_keys=True) + "\n```",
        "## Identity\n\n"
        + _table(
            ["", ""],
            [
                ["format", f"`{info.format}` (this card: {FORMAT_VERSION})"],
                ["content fingerprint", f"`{info.fingerprint}`"],
                ["published", info.created_at.isoformat()],
                ["by", f"lfhcp-data {info.package_version}"],
                ["command", f"`{info.command}`"],
            ],
        ),
    ]
    return "\n\n".join(sections) + "\n"


def _coverage(info: DatasetInfo) -> str:
    if info.dcs is None:
        return "The run has no coverage stage."
    text = (
        f"All four components (r, theta, s, psi): **{info.dcs.dcs:.2f} %** in the robot frame on Table I's grid. The paper's 62.21 % "
        "is not comparable: it was most likely computed in the world-aligned frame of the authors' code (the run's "
        "`coverage.json`, `authors_frame`, has that diagnostic).\n\n"
        if info.dcs.dcs is not None
        else ""
    )
    text += _table(
        ["components", "DCS (%)"], [[", ".join(s.components), f"{s.dcs:.2f}"] for s in info.dcs.subsets]
    )
    if info.dcs.curve:
        text += "\n\nAgainst samples per window:\n\n" + _table(
            ["samples", "DCS (%)"], [[p.samples, f"{p.dcs:.2f}"] for p in info.dcs.curve]
        )
    return text
