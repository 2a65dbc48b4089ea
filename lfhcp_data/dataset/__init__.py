"""Dataset format v1: writing it (render), publishing, verifying and reading versions of it.

Modules: ``format`` (array specs, schemas, version checks), ``info`` (``dataset.json``'s
DatasetInfo), ``files`` (file manifests), ``writer`` (Zarr shards and Parquet tables, kill-safe),
``reader`` (open a version by path or URL), ``splits`` (train/val/test by window with a gap),
``verify``, ``publish``, ``card`` (README.md) and ``synthetic`` (a small fake dataset for tests).
File names are in :mod:`lfhcp_data.layout`; the PyTorch loader is ``lfhcp_data.loader.LfHCPDataset``.
Nothing is imported here, so a stage that needs one of these modules depends on that one alone.
"""
