"""lfhcp-data: Learning from Hallucinating Critical Points as a resumable, versioned data pipeline.

``from lfhcp_data import LfHCPDataset`` gives the PyTorch loader of published datasets; it is
imported lazily so that the command line and worker processes do not pay for torch.
"""

from __future__ import annotations

from typing import Any

from .version import __version__

__all__ = ["LfHCPDataset", "__version__"]


def __getattr__(name: str) -> Any:
    if name == "LfHCPDataset":
        from .loader import LfHCPDataset

        return LfHCPDataset
    raise AttributeError(f"module 'lfhcp_data' has no attribute {name!r}")
