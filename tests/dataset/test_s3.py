"""Publish to and load from a real S3-compatible server (moto's server mode on 127.0.0.1), not a mock of fsspec."""

from __future__ import annotations

import numpy as np
import pytest
import s3fs
import torch

from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.dataset.verify import verify_dataset
from lfhcp_data.errors import InputError
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec


@pytest.fixture(autouse=True)
def dummy_credentials(monkeypatch):
    for key, value in {
        "AWS_ACCESS_KEY_ID": "testing",
        "AWS_SECRET_ACCESS_KEY": "testing",
        "AWS_DEFAULT_REGION": "us-east-1",
    }.items():
        monkeypatch.setenv(key, value)


def test_publish_verify_load_and_republish_over_s3(make_run, s3_server, tmp_path):
    run = make_run()
    result = publish_run(run, "s3://lfhcp/datasets/jackal", "1.0.0", storage_options=s3_server)
    assert result.status == "published" and result.url == "s3://lfhcp/datasets/jackal/1.0.0"
    fs = s3fs.S3FileSystem(**s3_server)
    assert fs.isfile("lfhcp/datasets/jackal/1.0.0/dataset.json") and fs.isfile(
        "lfhcp/datasets/jackal/1.0.0/report.html"
    )

    report = verify_dataset(result.url, storage_options=s3_server)
    assert report.ok and report.files > 30

    local = publish_run(run, str(tmp_path / "local"), "1.0.0").url
    remote_ds = LfHCPDataset(result.url, split="all", storage_options=s3_server)
    local_ds = LfHCPDataset(local, split="all")
    assert (
        len(remote_ds) == len(local_ds)
        and open_dataset(result.url, s3_server).info.fingerprint == open_dataset(local).info.fingerprint
    )
    for index in (0, 777, len(local_ds) - 1):
        for key, value in local_ds[index].items():
            assert torch.equal(remote_ds[index][key], value)
    batch = next(iter(remote_ds.dataloader(batch_size=128, num_workers=2)))  # workers open S3 lazily
    assert batch["scans"].shape == (128, 5, 720) and np.isfinite(batch["scans"].numpy()).all()

    assert (
        publish_run(run, "s3://lfhcp/datasets/jackal", "1.0.0", storage_options=s3_server).status
        == "unchanged"
    )
    other = make_run(SyntheticSpec(windows=12, samples_per_window=4, seed=3))
    with pytest.raises(InputError, match="already published with other content"):
        publish_run(other, "s3://lfhcp/datasets/jackal", "1.0.0", storage_options=s3_server)

    key = "lfhcp/datasets/jackal/1.0.0/dataset.zarr/scans/c/2/0/0"
    data = bytearray(fs.cat_file(key))
    data[100] ^= 0x01
    fs.pipe_file(key, bytes(data))
    bad = verify_dataset(result.url, storage_options=s3_server)
    assert [(p.file, p.problem) for p in bad.problems] == [
        ("dataset.zarr/scans/c/2/0/0", "sha256 differs from the manifest (content changed)")
    ]


def test_s3_prefix_without_dataset_json_is_refused(s3_server):
    fs = s3fs.S3FileSystem(**s3_server)
    fs.pipe_file("lfhcp/half/1.0.0/samples.parquet", b"partial")
    with pytest.raises(InputError, match="incomplete"):
        open_dataset("s3://lfhcp/half/1.0.0", s3_server)
