"""Dataset format v1: writing it (render), publishing, verifying and reading versions of it.

Modules: ``format`` (names, array specs, schemas, version checks), ``info`` (``dataset.json``'s
DatasetInfo), ``files`` (file manifests), ``writer`` (Zarr shards and Parquet tables, kill-safe),
``reader`` (open a version by path or URL), ``splits`` (train/val/test by window with a gap),
``verify``, ``publish``, ``card`` (README.md) and ``synthetic`` (a small fake dataset for tests).
The PyTorch loader is ``lfhcp_data.loader.LfHCPDataset``.
"""

from __future__ import annotations

from .format import FORMAT_VERSION, FormatTooNewError, FormatTooOldError
from .info import DatasetInfo
from .publish import PublishResult, publish_run
from .reader import Dataset, open_dataset
from .verify import VerifyReport, verify_dataset
from .writer import create_dataset, missing_shards, write_file_manifest, write_samples, write_shard

__all__ = [
    "FORMAT_VERSION",
    "Dataset",
    "DatasetInfo",
    "FormatTooNewError",
    "FormatTooOldError",
    "PublishResult",
    "VerifyReport",
    "create_dataset",
    "missing_shards",
    "open_dataset",
    "publish_run",
    "verify_dataset",
    "write_file_manifest",
    "write_samples",
    "write_shard",
]
