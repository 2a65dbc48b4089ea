"""What an export format is, and the registry of them.

An :class:`ExportFormat` is its options (a pydantic model: ``export --option key=value`` fills it,
a Python caller passes it) and the function that writes a published dataset into a destination
folder or URL. :data:`EXPORTERS` names the formats: the built-ins ``lerobot`` and ``hf``, and every
format a distribution registers in the entry-point group ``lfhcp_data.exporters`` (an
``ExportFormat`` object, by import path).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel
from rich.console import Console

from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.export.summary import ExportSummary
from lfhcp_data.registry import Registry
from lfhcp_data.store.location import StorePath


@dataclass(frozen=True)
class ExportFormat:
    """An export format: ``write(dataset, dest, options, console)`` with ``options`` an instance of
    ``options``. ``write`` streams (memory must not grow with the dataset), shows its progress on
    ``console``, and resumes an interrupted export into the same ``dest``."""

    options: type[BaseModel]
    write: Callable[[Dataset, StorePath, Any, Console], ExportSummary]
    description: str


EXPORTERS: Registry[ExportFormat] = Registry("export format", "lfhcp_data.exporters")
EXPORTERS.register("lerobot", "lfhcp_data.export.lerobot:LEROBOT")
EXPORTERS.register("hf", "lfhcp_data.export.hf:HF")
