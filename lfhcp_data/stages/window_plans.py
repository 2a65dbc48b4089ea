"""The window stage's plans as training and the filter read them: every window, checked finite.

A module of its own so that ``filter`` depends on how plans are read, not on ``hallucinate``'s code.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lfhcp_data.errors import InputError
from lfhcp_data.layout import WINDOW_ARRAYS
from lfhcp_data.store.arrays import open_group, read
from lfhcp_data.store.location import StorePath

if TYPE_CHECKING:
    import torch

    from lfhcp_data.models.plans import Plans


def read_plans(window_dir: StorePath, device: torch.device) -> Plans:
    """Every window of the ``window`` stage (row i = window_id i) as ``Plans`` on ``device``; a value that
    is NaN or inf is refused naming the array and the window, before it reaches training or the decoder."""
    from lfhcp_data.models.plans import Plans

    group = open_group(window_dir / WINDOW_ARRAYS)
    arrays = {name: read(group, name) for name in ("encoder", "plan_pos", "plan_vel", "reference_pts")}
    for name, values in arrays.items():
        bad = ~np.isfinite(values.reshape(len(values), -1)).all(axis=1)
        if bad.any():
            raise InputError(
                str(window_dir / WINDOW_ARRAYS),
                name,
                "holds NaN or inf",
                "re-run the window stage from a clean ingest",
                row=int(np.flatnonzero(bad)[0]),
            )
    return Plans.from_arrays(arrays, device)
