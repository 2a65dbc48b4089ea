"""``publish``, ``verify`` and ``inspect`` through Typer's CliRunner on their command group alone."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from lfhcp_data.cli.dataset import app

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_publish_verify_inspect(make_run, tmp_path):
    run, dest = make_run(), tmp_path / "dest"
    first = invoke(
        "publish",
        "--run",
        str(run),
        "--to",
        str(dest),
        "--version",
        "1.2.3",
        "--licence",
        "CC0-1.0",
        "--splits",
        "0.7,0.2,0.1",
    )
    assert first.exit_code == 0, first.output
    assert "published" in first.output and (dest / "1.2.3" / "dataset.json").is_file()
    again = invoke("publish", "--run", str(run), "--to", str(dest), "--version", "1.2.3")
    assert again.exit_code == 0 and "already published with this content" in again.output

    ok = invoke("verify", str(dest / "1.2.3"))
    assert ok.exit_code == 0 and "intact" in ok.stdout

    summary = json.loads(invoke("inspect", str(dest / "1.2.3"), "--json").stdout)
    assert (
        summary["version"] == "1.2.3"
        and summary["licence"] == "CC0-1.0"
        and summary["splits"]["fractions"]["val"] == 0.2
    )
    assert (
        summary["command"]
        == f"lfhcp-data publish --run {run} --to {dest} --version 1.2.3 --licence CC0-1.0 --splits 0.7,0.2,0.1"
    )
    assert summary["bytes"] > 0 and summary["counts"]["sequences"] == 48
    text = invoke("inspect", str(dest / "1.2.3"))
    assert text.exit_code == 0
    for word in (
        "1.2.3",
        "lfhcp-dataset/1",
        "48 sequences",
        "obstacle_velocity",
        "(48, 27, 47, 2)",
        "coverage",
        "lineage",
        "command",
    ):
        assert word in text.stdout


def test_verify_exits_1_naming_each_bad_file(published):
    (Path(published) / "dataset.zarr" / "cmd" / "c" / "0" / "0" / "0").unlink()
    (Path(published) / "extra.bin").write_bytes(b"1")
    result = invoke("verify", published, "--quick")
    assert result.exit_code == 1
    assert "dataset.zarr/cmd/c/0/0/0: missing" in result.stdout and "extra.bin: extra file" in result.stdout
    assert "2 problem(s)" in result.stdout


def test_errors_are_one_line_with_a_fix(make_run, published, tmp_path):
    refused = invoke(
        "publish",
        "--run",
        str(make_run(coverage=False)),
        "--to",
        str(Path(published).parent),
        "--version",
        "1.0.0",
        "--splits",
        "0.5,0.5,0.5",
    )
    assert refused.exit_code == 1 and "--splits" in refused.output and "Fix:" in refused.output
    missing = invoke("inspect", str(tmp_path))
    assert missing.exit_code == 1 and "dataset.json" in missing.output and "Fix:" in missing.output
    bad_option = invoke("verify", published, "--storage-option", "nokey")
    assert bad_option.exit_code == 1 and "KEY=VALUE" in bad_option.output
