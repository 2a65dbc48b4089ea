"""lfhcp-data: Learning from Hallucinating Critical Points as a resumable, versioned data pipeline.

``from lfhcp_data import LfHCPDataset`` gives the PyTorch loader of published datasets; it is
imported lazily so that the command line and worker processes do not pay for torch.

Importing the package sets ``OMP_WAIT_POLICY=PASSIVE`` unless it is set already: idle OpenMP
threads otherwise spin on the other cores, and on a small or shared machine they take the cores
torch's steps need (a 128 x 10 decoder pass measured 4x slower under a load of 2). OpenMP reads
the variable once, when torch first loads, so import lfhcp_data before torch (or set the variable
yourself, e.g. ``OMP_WAIT_POLICY=ACTIVE`` to restore spinning on a dedicated machine); a warning
says when torch was imported first.
"""

from __future__ import annotations

import os
import sys
import warnings
from typing import Any

if "OMP_WAIT_POLICY" not in os.environ:
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    if "torch" in sys.modules:
        warnings.warn(
            "torch was imported before lfhcp_data, so its OpenMP threads keep spinning when idle; "
            "import lfhcp_data first, or set OMP_WAIT_POLICY=PASSIVE before starting Python",
            stacklevel=2,
        )

from lfhcp_data.version import __version__

__all__ = ["LfHCPDataset", "__version__"]


def __getattr__(name: str) -> Any:
    if name == "LfHCPDataset":
        from lfhcp_data.loader import LfHCPDataset

        return LfHCPDataset
    raise AttributeError(f"module 'lfhcp_data' has no attribute {name!r}")
