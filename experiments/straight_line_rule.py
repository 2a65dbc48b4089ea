"""How many of a public run's accepted windows the coverage notebook's straight-line drop would remove.

    usage: python experiments/straight_line_rule.py RUN [RUN ...]

``visualization/iros25.ipynb`` (cell 11) in Saadmaghani/LfH-CP drops, besides the live rules, a
window kept only by the low-loss rule (ratio above 0.1, loss below 5) whose loss is above the loss
of the plan's chord; ``LfH/eval.py:135-138`` has the same rule commented out. This counts those
windows in finished filter stages (``filter/windows.parquet``'s ``final_loss`` and ``loss_ratio``,
the plans of ``window/windows.zarr``), to size the rule against the public code's 3,741 accepted
windows (docs/fidelity.md). The run's filter must use ``loss_ratio = "public"`` with
``max_loss_ratio`` 0.1 and ``absolute_loss_keep`` 5.0, as ``pipelines/public.toml`` sets them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import zarr

from lfhcp_data.kernels.selection import chord_error  # before torch: lfhcp_data sets torch's thread policy
from lfhcp_data.store.run import RunDir


def count(run: Path) -> dict[str, int]:
    """Accepted windows, those kept only by the low-loss rule, and those of them the rule drops."""
    import torch

    manifest = RunDir(run).manifest("filter")
    if manifest is None:
        raise SystemExit(f"{run}: its filter stage is not complete")
    config = manifest.config
    if (config["loss_ratio"], config["max_loss_ratio"], config["absolute_loss_keep"]) != ("public", 0.1, 5.0):
        raise SystemExit(
            f"{run}: its filter does not use the public ratio rules (filter.loss_ratio, max_loss_ratio, absolute_loss_keep)"
        )
    table = pq.read_table(
        run / "filter" / "windows.parquet", columns=["window_id", "final_loss", "loss_ratio", "accepted"]
    )
    ids = table.column("window_id").to_numpy()
    plans = zarr.open_array(run / "window" / "windows.zarr" / "plan_pos", mode="r")
    chord = chord_error(
        torch.from_numpy(np.asarray(plans.get_orthogonal_selection((ids,)), dtype=np.float64))
    ).numpy()
    final = table.column("final_loss").to_numpy()
    accepted = table.column("accepted").to_numpy()
    low_loss_only = (
        accepted
        & (table.column("loss_ratio").to_numpy() > config["max_loss_ratio"])
        & (final <= config["absolute_loss_keep"])
    )
    dropped = low_loss_only & (final > chord)
    return {
        "accepted": int(accepted.sum()),
        "kept_by_low_loss_only": int(low_loss_only.sum()),
        "dropped_by_the_rule": int(dropped.sum()),
    }


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    for path in sys.argv[1:]:
        print(json.dumps({"run": path, **count(Path(path))}))
