"""Exports of a published dataset to the robot-learning ecosystem's formats.

``export_dataset(url, "lerobot" | "hf" | another registered format, dest)`` writes a LeRobot v3.0 dataset (``lerobot``) or Hugging
Face Parquet (``hf``) to a folder or any fsspec URL, streaming chunk by chunk with a progress bar,
resumable to the bytes of an uninterrupted export. Modules: ``run`` (the entry point), ``lerobot`` and
``hf`` (the two layouts), ``order`` (episodes by split), ``reader`` (rows by sequence id, chunk by
chunk), ``columns`` (Arrow columns as ``datasets`` writes them), ``stats`` (LeRobot's statistics),
``record`` (the resumable progress record), ``files`` (atomic file writes), ``cards`` (README.md),
``options``, ``summary`` and ``format`` (what a format is, and the registry ``EXPORTERS`` of them).
"""

from __future__ import annotations

from lfhcp_data.export.format import EXPORTERS, ExportFormat
from lfhcp_data.export.options import HfOptions, LeRobotOptions
from lfhcp_data.export.run import export_dataset
from lfhcp_data.export.summary import ExportSummary

__all__ = ["EXPORTERS", "ExportFormat", "ExportSummary", "HfOptions", "LeRobotOptions", "export_dataset"]
