"""The viewer's server and JSON API: loopback only, offline page, search, one sequence at a time."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from importlib import resources

import numpy as np
import pytest

from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.export.reader import ChunkReader
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.view import Viewer, ViewerData
from lfhcp_data.view.scene import coverage_cells, critical_points


def get(viewer: Viewer, path: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(viewer.url.rstrip("/") + path, timeout=30) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def get_json(viewer: Viewer, path: str) -> dict:
    status, body = get(viewer, path)
    assert status == 200, body
    return json.loads(body)


def test_binds_loopback_and_serves_an_offline_page(viewer: Viewer):
    assert viewer.server.server_address[0] == "127.0.0.1" and viewer.url.startswith("http://127.0.0.1:")
    status, page = get(viewer, "/")
    assert status == 200 and b'<script src="/static/app.js">' in page and b'<canvas id="scene"' in page
    for name in ("index.html", "app.js", "style.css"):
        text = resources.files("lfhcp_data.view").joinpath("static", name).read_text()
        assert "http://" not in text and "https://" not in text and "//cdn" not in text, name
        assert get(viewer, f"/static/{name}")[0] == 200
    assert get(viewer, "/static/../data.py")[0] == 404 and get(viewer, "/nothing")[0] == 404


def test_info(viewer: Viewer, viewed_dataset: str):
    info = get_json(viewer, "/api/info")
    assert (
        info["counts"]["sequences"] == 160
        and info["version"] == "1.0.0"
        and info["steps"] == 47
        and info["beams"] == 720
    )
    assert (
        info["footprint_m"] == {"length": 0.508, "width": 0.43}
        and info["fingerprint"] == open_dataset(viewed_dataset).info.fingerprint
    )


def test_search_filters_and_pages(viewer: Viewer, viewed_dataset: str):
    samples = open_dataset(viewed_dataset).samples().to_pydict()
    page = get_json(viewer, "/api/sequences?kind=open_space&limit=5")
    assert page["total"] == samples["kind"].count("open_space") and len(page["rows"]) == 5
    assert all(r["kind"] == "open_space" for r in page["rows"])
    window = get_json(viewer, "/api/sequences?window=7")
    assert [r["sequence_id"] for r in window["rows"]] == [
        i for i, w in enumerate(samples["window_id"]) if w == 7
    ]
    val = get_json(viewer, "/api/sequences?split=val&limit=200")
    assert [r["sequence_id"] for r in val["rows"]] == LfHCPDataset(
        viewed_dataset, split="val"
    ).sequences.tolist()
    second = get_json(viewer, "/api/sequences?offset=50&limit=20")
    assert [r["sequence_id"] for r in second["rows"]] == list(range(50, 70)) and second["total"] == 160
    assert get_json(viewer, "/api/sequences?limit=100000")["limit"] == 200
    assert get_json(viewer, "/api/sequences?id=12")["rows"][0]["window_id"] == samples["window_id"][12]


def test_bad_queries_are_400_with_the_reason(viewer: Viewer):
    status, body = get(viewer, "/api/sequences?kind=lava")
    assert status == 400 and "'lava' is not a sequence kind" in json.loads(body)["error"]
    status, body = get(viewer, "/api/sequence/160")
    assert status == 400 and "160 is not a sequence (0 .. 159)" in json.loads(body)["error"]
    assert get(viewer, "/api/sequences?offset=x")[0] == 400


def test_a_sequence_is_its_arrays(viewer: Viewer, viewed_dataset: str):
    group = open_dataset(viewed_dataset).group()
    s = get_json(viewer, "/api/sequence/33")
    assert (
        s["sequence_id"] == 33
        and s["kind"] == "critical"
        and np.array_equal(np.array(s["scans_mm"]), group["scans"][33])
    )
    assert np.allclose(s["pose"], group["pose"][33], atol=1e-5) and np.allclose(
        s["cmd"], group["cmd"][33], atol=1e-5
    )
    kind = group["obstacle_kind"][33]
    assert [o["slot"] for o in s["obstacles"]] == np.flatnonzero(kind).tolist()
    assert {o["kind"] for o in s["obstacles"]} <= {"critical", "random"}
    assert np.allclose(
        s["obstacles"][0]["track"], group["obstacles"][33][s["obstacles"][0]["slot"]], atol=1e-4
    )
    assert len(s["critical_points"]) == int((kind == 1).sum()) and len(s["coverage"]["steps"]) == 47


def test_one_sequence_decodes_one_chunk(viewed_dataset: str, monkeypatch: pytest.MonkeyPatch):
    loads, real = [], ChunkReader._load

    def counting(self: ChunkReader, c: int) -> dict:
        if c != self._chunk_index:
            loads.append(c)
        return real(self, c)

    monkeypatch.setattr(ChunkReader, "_load", counting)
    data = ViewerData(viewed_dataset)
    data.sequence(5), data.sequence(6), data.sequence(40)
    assert loads == [0, 5]  # chunks of 8 sequences: 5 and 6 share chunk 0


def test_critical_points_are_closest_approaches():
    pose = np.zeros((3, 3))
    obstacles = np.array([[[3.0, 0.0], [2.0, 0.0], [4.0, 0.0]], [[0.5, 0.0], [0.5, 0.0], [0.5, 0.0]]])
    points = critical_points(pose, obstacles, np.array([0.5, 0.2]), np.array([1, 2], dtype=np.int8))
    assert points == [
        {"slot": 0, "step": 1, "x": 2.0, "y": 0.0, "r": 1.5}
    ]  # the random one is no critical point


def test_coverage_cells_are_table_one_bins():
    pose = np.zeros((2, 3))
    obstacles = np.array([[[1.25, 0.0], [0.0, 1.25]]])  # r = 0.75 m ahead, then 0.75 m to the left
    radius, kind = np.array([0.5]), np.array([1], dtype=np.int8)
    cells = coverage_cells(pose, obstacles, np.array([[[0.0, 1.5], [0.0, 1.5]]]), radius, kind)
    assert cells["steps"] == [
        [[6, 36]],
        [[6, 54]],
    ]  # r bin (0.75 - 0.15) / 0.1; theta bins (0 + 180) / 5, (90 + 180) / 5
    assert (
        cells["cells"] == [[6, 36, 0, 1], [6, 54, 1, 1]]
        and len(cells["r_edges"]) == 20
        and len(cells["theta_edges"]) == 73
    )
    too_slow = coverage_cells(
        pose, obstacles, np.array([[[0.0, 0.5], [0.0, 0.5]]]), radius, kind
    )  # s = 0.5 m/s is below Table I
    assert too_slow["cells"] == [] and too_slow["steps"] == [[], []]
