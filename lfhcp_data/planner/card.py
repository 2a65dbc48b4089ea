"""The model card (``README.md`` of a planner folder): lineage, configuration, losses, test metrics."""

from __future__ import annotations

from collections.abc import Sequence

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.planner.evaluation import PREDICTORS, PlannerMetrics
from lfhcp_data.planner.folder import LOG_FILE, DatasetRef
from lfhcp_data.version import __version__

PREDICTOR_NAMES = {
    "planner": "planner",
    "last_action": "repeat the last action",
    "train_mean": "training mean action",
}


def _metrics_table(metrics: PlannerMetrics, key: str) -> list[str]:
    horizon = len(metrics.errors["planner"].mse)
    head = (
        "| predictor | loss | "
        + " | ".join(f"v {k + 1}" for k in range(horizon))
        + " | "
        + " | ".join(f"omega {k + 1}" for k in range(horizon))
        + " |"
    )
    lines = [head, "|" + "---|" * (2 + 2 * horizon)]
    for name in PREDICTORS:
        mse = getattr(metrics.errors[name], key)
        lines.append(
            f"| {PREDICTOR_NAMES[name]} | {mse.sum(-1).mean():.5f} | "
            + " | ".join(f"{x:.5f}" for x in mse[:, 0])
            + " | "
            + " | ".join(f"{x:.5f}" for x in mse[:, 1])
            + " |"
        )
    return lines


def render_card(
    config: PlannerConfig,
    datasets: Sequence[DatasetRef],
    parameters: int,
    steps_done: int,
    final_train_loss: float,
    final_val_loss: float,
    wall_time_s: float,
    metrics: PlannerMetrics,
) -> str:
    """The model card's Markdown text."""
    lines = [
        "# LfH-CP motion planner",
        "",
        f"A `MotionPlannerTransformer` (the paper's causal transformer, public `LfD_2D/models.py`) of {parameters:,} parameters, "
        f"L = {config.history} scans and past actions in, N = {config.horizon} actions (v, omega) out at every position, "
        f"trained by lfhcp-data {__version__} for {steps_done:,} steps of {config.batch_size} items ({wall_time_s / 60:.1f} min of training).",
        "",
        "## Datasets",
        "",
        "| url | version | fingerprint | format |",
        "|---|---|---|---|",
        *(f"| {d.url} | {d.version} | `{d.fingerprint}` | {d.format} |" for d in datasets),
        "",
        f"Sequence kinds: {', '.join(config.kinds)}; splits by window with a gap (`LfHCPDataset`).",
        "",
        "## Losses",
        "",
        "Squared error summed over (v, omega), mean over batch, positions and horizon.",
        "",
        f"- final training loss (last log interval, augmented): {final_train_loss:.5f}",
        f"- final validation loss ({config.val_batches} x {config.batch_size} fixed items): {final_val_loss:.5f}",
        f"- the curve: `{LOG_FILE}`",
        "",
        "## Test split",
        "",
        f"{metrics.items:,} test items. MSE per horizon step, (m/s)^2 for v and (rad/s)^2 for omega, over all positions:",
        "",
        *_metrics_table(metrics, "mse"),
        "",
        "At the last position only (the one a deployed planner executes):",
        "",
        *_metrics_table(metrics, "mse_last"),
        "",
        f"Training mean action: v {metrics.train_mean_action[0]:.4f} m/s, omega {metrics.train_mean_action[1]:.4f} rad/s. "
        f"The planner {'beats' if metrics.beats_baselines() else 'does NOT beat'} both baselines.",
        "",
        "## Configuration",
        "",
        "| key | value |",
        "|---|---|",
        *(f"| {k} | {v} |" for k, v in config.model_dump(mode="json").items()),
        "",
        "## Loading",
        "",
        "```python",
        "from lfhcp_data.planner import load_planner",
        'planner = load_planner("THIS_FOLDER")  # .model in eval mode, .history, .horizon',
        "actions = planner.model(scans, past_actions, goal)  # (B, L, 720) m, (B, L, 2), (B, 2) -> (B, L, N, 2)",
        "```",
        "",
        "`model.pt` is a plain state dict (`torch.load(path, weights_only=True)`); `manifest.parquet` lists every file's size and sha256.",
        "",
    ]
    return "\n".join(lines)
