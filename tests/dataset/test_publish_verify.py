"""publish -> verify -> load round trip, every corruption detected and named, immutable versions, reader refusals."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr

from dataset.conftest import COVERAGE, SMALL
from lfhcp_data.dataset import publish
from lfhcp_data.dataset.files import manifest_table, parse_manifest
from lfhcp_data.dataset.format import FormatTooNewError, FormatTooOldError
from lfhcp_data.dataset.info import json_checksum
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.dataset.verify import verify_dataset
from lfhcp_data.errors import InputError, LfhcpError, StageError
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec


def problems(url: str, quick: bool = False) -> dict[str, str]:
    """File -> its problems joined by '; '."""
    found: dict[str, list[str]] = {}
    for p in verify_dataset(url, quick=quick).problems:
        found.setdefault(p.file, []).append(p.problem)
    return {file: "; ".join(texts) for file, texts in found.items()}


def a_shard(url: str) -> Path:
    return Path(url) / "dataset.zarr" / "scans" / "c" / "1" / "0" / "0"


def test_round_trip_publish_verify_load(make_run, tmp_path):
    run = make_run()
    result = publish_run(run, str(tmp_path / "dest"), "1.0.0", command="lfhcp-data publish ...")
    assert result.status == "published" and result.url == str(tmp_path / "dest" / "1.0.0")
    names = sorted(p.name for p in Path(result.url).iterdir())
    assert names == [
        "README.md",
        "dataset.json",
        "dataset.zarr",
        "manifest.parquet",
        "report.html",
        "samples.parquet",
    ]
    report = verify_dataset(result.url)
    assert (
        report.ok
        and report.kind == "dataset"
        and report.files == len(parse_manifest(pq.read_table(Path(result.url) / "manifest.parquet"), "m"))
    )

    info = open_dataset(result.url).info
    assert info.format == "lfhcp-dataset/1" and info.version == "1.0.0" and info.licence == "CC-BY-4.0"
    assert info.counts.sequences == SMALL.n_sequences and info.counts.windows == SMALL.windows
    assert info.counts.scans == SMALL.n_sequences * 47
    assert info.counts.open_space_sequences == 2 * SMALL.samples_per_window  # windows 4 and 9
    assert info.arrays["obstacles"].shape == [SMALL.n_sequences, 27, 47, 2]
    assert set(info.lineage) == {"ingest", "window", "render", "coverage", "report"}
    assert info.config["render"]["windows"] == SMALL.windows
    assert info.dcs.dcs == 61.5 and info.dcs.subsets[1].components == ["r"] and len(info.dcs.curve) == 2
    assert info.sources[0].sha256 == "synthetic" and info.command == "lfhcp-data publish ..."
    card = (Path(result.url) / "README.md").read_text()
    for text in (
        "LfH-CP training dataset 1.0.0",
        "| sequences | 48 |",
        "61.50",
        "CC-BY-4.0",
        "LfHCPDataset(",
        info.fingerprint,
    ):
        assert text in card

    # The published arrays are the render folder's, byte for byte, and the loader reads them.
    render = zarr.open_group(str(run / "render" / "dataset.zarr"), mode="r")
    dataset = LfHCPDataset(result.url, split="all")
    item = dataset[len(dataset) - 1]
    s, t = int(item["sequence"]), int(item["step"])
    np.testing.assert_array_equal(item["scans"].numpy(), render["scans"][s, t - 4 : t + 1] / np.float32(1000))


def test_content_fingerprint_ignores_the_card_and_follows_the_data(make_run, tmp_path):
    a = publish_run(make_run(), str(tmp_path / "a"), "1.0.0", command="one").info
    b = publish_run(make_run(), str(tmp_path / "b"), "2.0.0", command="two", licence="CC0-1.0").info
    c = publish_run(
        make_run(SyntheticSpec(windows=12, samples_per_window=4, seed=1)), str(tmp_path / "c"), "1.0.0"
    ).info
    assert a.fingerprint == b.fingerprint != c.fingerprint


def test_licence_from_config_and_option(make_run, tmp_path):
    run = make_run(licence="ODbL-1.0")
    assert publish_run(run, str(tmp_path / "a"), "1.0.0").info.licence == "ODbL-1.0"
    assert publish_run(run, str(tmp_path / "b"), "1.0.0", licence="CC0-1.0").info.licence == "CC0-1.0"


def test_without_coverage_and_report_publish_leaves_them_out(make_run, tmp_path):
    result = publish_run(make_run(coverage=False, report=False), str(tmp_path / "dest"), "0.1.0")
    assert result.info.dcs is None and not (Path(result.url) / "report.html").exists()
    assert "no coverage stage" in (Path(result.url) / "README.md").read_text()
    assert verify_dataset(result.url).ok


# --- corruption: each case detected and named -------------------------------------------------


def test_flipped_byte_in_a_shard_is_named_by_full_verify_only(published):
    shard = a_shard(published)
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    assert problems(published) == {
        "dataset.zarr/scans/c/1/0/0": "sha256 differs from the manifest (content changed)"
    }
    assert problems(published, quick=True) == {}  # sizes and metadata only


@pytest.mark.parametrize("rel", ["dataset.zarr/scans/c/1/0/0", "samples.parquet", "README.md"])
def test_truncated_file_is_named(published, rel):
    path = Path(published) / rel
    path.write_bytes(path.read_bytes()[:-10])
    for quick in (False, True):
        found = problems(published, quick)
        assert "truncated" in found[rel]


def test_missing_file_is_named(published):
    a_shard(published).unlink()
    assert problems(published)["dataset.zarr/scans/c/1/0/0"] == "missing"


def test_extra_file_is_named(published):
    (Path(published) / "notes.txt").write_text("hello")
    (Path(published) / "dataset.zarr" / "scans" / "c" / "9").mkdir()
    (Path(published) / "dataset.zarr" / "scans" / "c" / "9" / "0").write_bytes(b"x")
    found = problems(published, quick=True)
    assert found == {
        "notes.txt": "extra file, not in manifest.parquet",
        "dataset.zarr/scans/c/9/0": "extra file, not in manifest.parquet",
    }


def test_tampered_dataset_json_is_named(published):
    path = Path(published) / "dataset.json"
    document = json.loads(path.read_text())
    document["licence"] = "MIT"
    path.write_text(json.dumps(document))
    assert problems(published, quick=True) == {
        "dataset.json": "checksum mismatch: the file was edited after publishing"
    }

    document["counts"]["sequences"] = 47  # and recomputing the checksum does not hide a lie
    document["checksum"] = json_checksum(document)
    path.write_text(json.dumps(document))
    found = verify_dataset(published, quick=True).problems
    assert {p.file for p in found} == {
        "dataset.json"
    } and "arrays.cmd.shape[0] differs from counts.sequences" in found[0].problem

    document["counts"]["sequences"] = 48
    document["counts"]["windows"] = 11
    document["checksum"] = json_checksum(document)
    path.write_text(json.dumps(document))
    assert problems(published, quick=True) == {
        "dataset.json": "counts.windows is 11, samples.parquet gives 12"
    }

    path.write_text("{not json")
    assert "not valid JSON" in problems(published)["dataset.json"]


def test_tampered_manifest_is_named(published):
    path = Path(published) / "manifest.parquet"
    rows = parse_manifest(pq.read_table(path), "m")
    rows = [r if r.path != "samples.parquet" else type(r)(r.path, r.bytes, "0" * 64) for r in rows]
    pq.write_table(manifest_table(rows), path)
    found = problems(published)
    assert found["manifest.parquet"] == "sha256 differs from dataset.json's manifest_sha256"
    assert found["dataset.json"] == "fingerprint differs from the one the manifest's data files give"
    assert found["samples.parquet"] == "sha256 differs from the manifest (content changed)"


def test_zarr_metadata_and_schema_disagreeing_with_dataset_json_are_named(published):
    meta = Path(published) / "dataset.zarr" / "pose" / "zarr.json"
    document = json.loads(meta.read_text())
    document["data_type"] = "float64"
    meta.write_text(json.dumps(document))
    found = [
        p.problem
        for p in verify_dataset(published, quick=True).problems
        if p.file == "dataset.zarr/pose/zarr.json"
    ]
    assert any("rewritten" in p for p in found)  # its size no longer matches the manifest
    assert any("data_type: is 'float64', format v1 has 'float32'" in p for p in found)

    samples = Path(published) / "samples.parquet"
    table = pq.read_table(samples)
    pq.write_table(
        table.set_column(
            table.schema.get_field_index("seed"),
            "seed",
            pa.array(table.column("seed").to_numpy().astype(np.int64)),
        ),
        samples,
    )
    assert "schema: columns" in problems(published, quick=True)["samples.parquet"]


def test_render_folder_verifies_against_its_own_manifest(make_run):
    run = make_run()
    report = verify_dataset(str(run / "render"))
    assert report.ok and report.kind == "render"
    a_shard(str(run / "render")).write_bytes(b"broken")
    assert "truncated" in problems(str(run / "render"))["dataset.zarr/scans/c/1/0/0"]


def test_publish_refuses_a_corrupt_render_folder(make_run, tmp_path):
    run = make_run()
    a_shard(str(run / "render")).unlink()
    with pytest.raises(LfhcpError, match="the render output does not match it"):
        publish_run(run, str(tmp_path / "dest"), "1.0.0")
    assert not (tmp_path / "dest").exists()


# --- re-publishing rules ---------------------------------------------------------------------


def test_same_version_same_content_is_a_no_op(make_run, published):
    before = (Path(published) / "dataset.json").read_bytes()
    again = publish_run(make_run(), str(Path(published).parent), "1.0.0", command="again")
    assert again.status == "unchanged" and (Path(published) / "dataset.json").read_bytes() == before


def test_same_version_other_content_is_refused_and_a_new_version_is_not(make_run, published):
    other = make_run(SyntheticSpec(windows=12, samples_per_window=4, seed=7))
    before = (Path(published) / "dataset.json").read_bytes()
    with pytest.raises(
        InputError, match="already published with other content.*Fix: publish under a new version"
    ):
        publish_run(other, str(Path(published).parent), "1.0.0")
    assert (Path(published) / "dataset.json").read_bytes() == before and verify_dataset(published).ok
    newer = publish_run(other, str(Path(published).parent), "1.1.0")
    assert newer.status == "published" and verify_dataset(newer.url).ok and verify_dataset(published).ok


def test_interrupted_publish_is_refused_by_readers_then_completed(make_run, tmp_path, monkeypatch):
    dest = tmp_path / "dest"

    def killed(*args, **kwargs):  # the publish dies after the data, before manifest.parquet and dataset.json
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(publish, "_check_sizes", killed)
        with pytest.raises(KeyboardInterrupt):
            publish_run(make_run(), str(dest), "1.0.0")
    version = str(dest / "1.0.0")
    assert (dest / "1.0.0" / ".lfhcp-publish.json").is_file() and not (
        dest / "1.0.0" / "dataset.json"
    ).exists()
    with pytest.raises(InputError, match="incomplete"):
        open_dataset(version)
    with pytest.raises(InputError, match="incomplete"):
        LfHCPDataset(version)
    assert publish_run(make_run(), str(dest), "1.0.0").status == "published"
    assert verify_dataset(version).ok and not (dest / "1.0.0" / ".lfhcp-publish.json").exists()


def test_publish_never_deletes_a_file_it_did_not_write(make_run, published):
    (Path(published) / "dataset.json").unlink()  # not an interrupted publish: nothing claims the folder
    mine = Path(published) / "dataset.zarr" / "mydata.bin"
    mine.write_bytes(b"a user's file")
    with pytest.raises(InputError, match="no publish of lfhcp-data wrote"):
        publish_run(make_run(), str(Path(published).parent), "1.0.0")
    assert mine.read_bytes() == b"a user's file"


def test_publish_refuses_a_version_folder_with_foreign_files(make_run, tmp_path):
    (tmp_path / "dest" / "1.0.0").mkdir(parents=True)
    (tmp_path / "dest" / "1.0.0" / "thesis.pdf").write_text("mine")
    with pytest.raises(InputError, match="thesis.pdf"):
        publish_run(make_run(), str(tmp_path / "dest"), "1.0.0")
    assert (tmp_path / "dest" / "1.0.0" / "thesis.pdf").exists()


@pytest.mark.parametrize("version", ["1.0", "v1.0.0", "01.0.0", ""])
def test_publish_refuses_a_version_that_is_not_semver(make_run, tmp_path, version):
    with pytest.raises(InputError, match="semantic version"):
        publish_run(make_run(), str(tmp_path), version)


def test_publish_refuses_a_run_without_a_complete_render(tmp_path):
    with pytest.raises(StageError, match="render is not complete"):
        publish_run(tmp_path / "empty-run", str(tmp_path / "dest"), "1.0.0")


# --- reader refusals -------------------------------------------------------------------------


def test_reader_points_from_the_parent_folder_to_its_versions(published):
    with pytest.raises(InputError, match="point at a version folder.*1.0.0"):
        open_dataset(str(Path(published).parent))


def test_reader_refuses_a_folder_that_is_not_a_dataset(tmp_path):
    with pytest.raises(InputError, match="not a published lfhcp dataset"):
        open_dataset(str(tmp_path))


@pytest.mark.parametrize(
    "fmt, error", [("lfhcp-dataset/0", FormatTooOldError), ("lfhcp-dataset/2", FormatTooNewError)]
)
def test_unknown_major_format_versions_are_refused_with_distinct_errors(published, fmt, error):
    path = Path(published) / "dataset.json"
    document = json.loads(path.read_text())
    document["format"] = fmt
    document["checksum"] = json_checksum(document)
    path.write_text(json.dumps(document))
    with pytest.raises(error, match="older" if error is FormatTooOldError else "newer"):
        open_dataset(published)
    with pytest.raises(error):
        LfHCPDataset(published)
    assert fmt in problems(published)["dataset.json"]


def test_a_later_minor_writer_adding_keys_is_still_read(published):
    path = Path(published) / "dataset.json"
    document = json.loads(path.read_text())
    document["format"], document["new_key"] = "lfhcp-dataset/1.3", {"x": 1}
    document["checksum"] = json_checksum(document)
    path.write_text(json.dumps(document))
    assert open_dataset(published).info.version == "1.0.0"


def test_coverage_json_shape_is_read(published):
    assert open_dataset(published).info.dcs.subsets[0].dcs == COVERAGE["subsets"][0]["dcs"]


def test_copied_version_folder_still_verifies(published, tmp_path):
    copy = shutil.copytree(published, tmp_path / "mirror" / "1.0.0")
    assert verify_dataset(str(copy)).ok


def test_malformed_coverage_json_is_an_input_error_naming_it(make_run, tmp_path):
    run = make_run()
    (run / "coverage" / "coverage.json").write_text(
        json.dumps({"subsets": [{"components": ["r"], "dcs": "lots"}]})
    )
    with pytest.raises(InputError, match="coverage.json: subsets.0.dcs"):
        publish_run(run, str(tmp_path / "dest"), "1.0.0")
