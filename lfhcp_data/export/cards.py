"""README.md of an export: a Hugging Face dataset card (YAML front matter) with our lineage and licence.

The front matter follows the Hub's dataset-card metadata (``license``, ``tags``, ``task_categories``,
``configs`` with ``data_files``), as LeRobot's own card does (``create_lerobot_dataset_card``,
huggingface/lerobot ``src/lerobot/datasets/utils.py``). Nothing in a card depends on when or where
it was written, so a resumed export writes the same bytes.
"""

from __future__ import annotations

import json

from lfhcp_data.dataset.info import DatasetInfo


def front_matter(info: DatasetInfo, tags: list[str], data_files: list[tuple[str | None, str]]) -> str:
    """The YAML header: licence, tags, robotics, and the default config's data files ((split or None, glob) pairs)."""
    lines = [
        "---",
        f"license: {info.licence.lower()}",
        "tags:",
        *(f"- {t}" for t in tags),
        "task_categories:",
        "- robotics",
        "configs:",
        "- config_name: default",
    ]
    if len(data_files) == 1 and data_files[0][0] is None:
        lines.append(f"  data_files: {data_files[0][1]}")
    else:
        lines.append("  data_files:")
        for split, glob in data_files:
            lines += [f"  - split: {split}", f"    path: {glob}"]
    return "\n".join(lines + ["---"])


def table(header: list[str], rows: list[list[object]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])


def provenance(info: DatasetInfo, splits: dict[str, tuple[int, int]], unit: str) -> str:
    """Sections shared by both cards: the source dataset, the splits, lineage and licence."""
    c = info.counts
    return "\n\n".join(
        [
            "## Source\n\n"
            + table(
                ["", ""],
                [
                    ["lfhcp dataset version", info.version],
                    ["format", f"`{info.format}`"],
                    ["content fingerprint", f"`{info.fingerprint}`"],
                    ["published", info.created_at.isoformat()],
                    ["by", f"lfhcp-data {info.package_version}"],
                    [
                        "sequences",
                        f"{c.sequences:,} ({c.critical_sequences:,} critical, {c.open_space_sequences:,} open space)",
                    ],
                    ["windows", f"{c.windows:,}"],
                ],
            ),
            "## Splits\n\nBy window with a gap (lfhcp-data's `LfHCPDataset` splits): fractions "
            + ", ".join(f"{k} {v:g}" for k, v in info.splits.fractions.items())
            + f", seed {info.splits.seed}, blocks of {info.splits.block_steps} odometry steps, gap {info.splits.gap_steps} steps. "
            "`gap` holds the windows the rule drops so that no two splits share odometry.\n\n"
            + table(
                ["split", f"{unit} (start:stop)", "count"],
                [[name, f"{a}:{b}", f"{b - a:,}"] for name, (a, b) in splits.items()],
            ),
            "## Lineage\n\n"
            + table(
                ["stage", "code version", "fingerprint"],
                [[name, s.code_version, f"`{s.fingerprint}`"] for name, s in info.lineage.items()],
            )
            + "\n\nSource recordings: "
            + (", ".join(f"`{s.source}` (sha256 `{s.sha256}`)" for s in info.sources) or "not recorded")
            + ".",
            f"## Licence\n\n{info.licence}",
            "## Configuration\n\n```json\n" + json.dumps(info.config, indent=2, sort_keys=True) + "\n```",
        ]
    )
