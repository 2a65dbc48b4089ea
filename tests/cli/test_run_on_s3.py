"""A whole run stored on S3 (moto's server on 127.0.0.1), its heavy stages on a Dask LocalCluster
whose workers read and write the bucket themselves: the same bytes as a run in a local folder."""

from __future__ import annotations

import hashlib
import json
import uuid
from pathlib import Path

import pytest
from typer.testing import CliRunner

distributed = pytest.importorskip("distributed")  # imported before any CliRunner swaps the streams
s3fs = pytest.importorskip("s3fs")

from lfhcp_data.cli import app  # noqa: E402
from lfhcp_data.layout import TMP_PREFIX  # noqa: E402
from tests.runs import STAGES, TINY  # noqa: E402

pytestmark = pytest.mark.integration  # an S3 server and a whole run

#: TINY with a filter loose enough to keep critical obstacles, several sample tasks and render shards.
ARGS = [
    *TINY,
    "--set=filter.max_loss_ratio=10",
    "--set=sample.windows_per_task=16",
    "--set=render.rows_per_chunk=8",
    "--set=render.rows_per_shard=8",
]
RESULT_KEYS = ("fingerprint", "inputs", "outputs", "rows", "counts")  # not when it ran, nor how fast
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(autouse=True)
def isolated(monkeypatch, tmp_path):
    """No real AWS credentials or region are looked up, and URL runs' lock files go under tmp_path."""
    for key, value in {
        "AWS_ACCESS_KEY_ID": "testing",
        "AWS_SECRET_ACCESS_KEY": "testing",
        "AWS_DEFAULT_REGION": "us-east-1",
    }.items():
        monkeypatch.setenv(key, value)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


def run_options(s3_server: dict) -> list[str]:
    return [f"--storage-option={key}={value}" for key, value in s3_server.items()]


def comparable(results: dict[str, dict]) -> dict[str, dict]:
    """The results that do not record wall time: the training log's step times (and the report,
    which shows them) differ between any two runs; every other output is compared byte for byte."""
    results = json.loads(json.dumps(results))
    results["hallucinate"]["outputs"] = [
        o for o in results["hallucinate"]["outputs"] if o["path"] != "training_log.parquet"
    ]
    results["hallucinate"]["counts"].pop("training_time_s")
    results["report"] = {"fingerprint": results["report"]["fingerprint"]}
    return results


def results_on_disk(run: Path) -> dict[str, dict]:
    return {
        s: {k: v for k, v in json.loads((run / s / "manifest.json").read_text()).items() if k in RESULT_KEYS}
        for s in STAGES
    }


def results_on_s3(fs, prefix: str) -> dict[str, dict]:
    return {
        s: {
            k: v
            for k, v in json.loads(fs.cat_file(f"{prefix}/{s}/manifest.json")).items()
            if k in RESULT_KEYS
        }
        for s in STAGES
    }


def test_a_run_on_s3_with_dask_workers_gives_the_local_folder_run_bytes(s3_server, tmp_path):
    local = tmp_path / "local"
    first = invoke("generate", "--run", str(local), "--workers", "1", *ARGS)
    assert first.exit_code == 0, first.output

    prefix = f"lfhcp/runs/{uuid.uuid4().hex}"
    url = f"s3://{prefix}"
    remote = invoke(
        "generate", "--run", url, *run_options(s3_server), "--executor", "dask-local", "--workers", "2", *ARGS
    )
    assert remote.exit_code == 0, remote.output
    assert remote.output.count("dask: 2 workers") == 1

    fs = s3fs.S3FileSystem(**s3_server)
    assert comparable(results_on_s3(fs, prefix)) == comparable(results_on_disk(local))
    for stage in STAGES:  # every file the manifests list is in the bucket, whole
        for output in json.loads(fs.cat_file(f"{prefix}/{stage}/manifest.json"))["outputs"]:
            assert (
                hashlib.sha256(fs.cat_file(f"{prefix}/{stage}/{output['path']}")).hexdigest()
                == output["sha256"]
            )
    assert fs.cat_file(f"{prefix}/render/_COMPLETE") == (local / "render" / "_COMPLETE").read_bytes()
    assert not [key for key in fs.find(prefix) if TMP_PREFIX in key or key.endswith("/parts")]

    again = invoke("generate", "--run", url, *run_options(s3_server), *ARGS)
    assert again.exit_code == 0, again.output
    assert again.output.count("skipped") == len(STAGES)

    status = invoke("status", "--run", url, *run_options(s3_server), "--json", *ARGS)
    assert status.exit_code == 0, status.output
    assert {s["name"]: s["state"] for s in json.loads(status.stdout)["stages"]} == dict.fromkeys(
        STAGES, "complete"
    )

    storage = [f"--storage-option={key}={value}" for key, value in s3_server.items()]
    checked = invoke("verify", f"{url}/render", *storage)
    assert checked.exit_code == 0, checked.output

    published = invoke(
        "publish",
        "--run",
        url,
        *run_options(s3_server),
        "--to",
        str(tmp_path / "datasets"),
        "--version",
        "1.0.0",
    )
    assert published.exit_code == 0, published.output
    from_local = invoke(
        "publish", "--run", str(local), "--to", str(tmp_path / "from-local"), "--version", "1.0.0"
    )
    assert from_local.exit_code == 0, from_local.output
    # The same data (the card names its own URL, and the report its run's timings).
    fingerprints = [
        json.loads((tmp_path / dest / "1.0.0" / "dataset.json").read_text())["fingerprint"]
        for dest in ("datasets", "from-local")
    ]
    assert fingerprints[0] == fingerprints[1]
    assert invoke("verify", str(tmp_path / "datasets" / "1.0.0")).exit_code == 0


def test_a_bad_run_url_is_a_clear_error(tmp_path):
    result = invoke("status", "--run", "nosuchprotocol://bucket/run", "--json", *ARGS)
    assert result.exit_code == 1
    assert "nosuchprotocol://bucket/run" in result.output and "url" in result.output
