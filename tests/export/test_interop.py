"""The exports read by real clients: Hugging Face ``datasets`` (our optional extra), and LeRobot's own
loader (the standalone ``lerobot-dataset`` package) and ``lerobot-doctor``, each in a venv the test
builds under a cache folder (their pins conflict with ours), so a second run reuses it.

Why ``torch==2.14.1`` there and not the 2.13.0 CPU wheel we use: ``lerobot-dataset`` imports
torchvision, and PyPI's torchvision is built against CUDA torch (its ``_C.so`` links
``libtorch_cuda.so``), so beside the CPU wheel it fails to import ("operator torchvision::nms does not
exist"). torch 2.14.1 with torchvision 0.29.1 (CUDA builds, about 5.5 GB in the venv) is what this
machine has on disk for that; elsewhere pip downloads it. ``lerobot-doctor`` needs no torch and gets
a small venv of its own.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from lfhcp_data.dataset.format import STEPS
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.export import HfOptions, LeRobotOptions, export_dataset

pytestmark = pytest.mark.interop

LEROBOT_PINS = ("torch==2.14.1", "torchvision==0.29.1", "lerobot-dataset==0.4.4")
DOCTOR_PINS = ("lerobot-doctor==0.2.0",)
CACHE = Path(os.environ.get("LFHCP_INTEROP_CACHE", Path.home() / ".cache" / "lfhcp-data" / "interop"))


def client_venv(name: str, pins: tuple[str, ...]) -> Path:
    """A venv with ``pins`` under CACHE, built once (a lock keeps parallel runs from building it twice)."""
    folder = CACHE / f"{name}-{hashlib.sha256(' '.join(pins).encode()).hexdigest()[:12]}"
    python = folder / "bin" / "python"
    CACHE.mkdir(parents=True, exist_ok=True)
    with open(CACHE / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (folder / ".installed").is_file():
            try:
                subprocess.run(
                    [sys.executable, "-m", "venv", "--clear", str(folder)],
                    check=True,
                    capture_output=True,
                    timeout=300,
                )
                subprocess.run(
                    [str(python), "-m", "pip", "install", "--quiet", *pins],
                    check=True,
                    capture_output=True,
                    text=True,
                    timeout=3000,
                )
            except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as exc:
                message = f"could not build the {name} venv with {' '.join(pins)}: {getattr(exc, 'stderr', '') or exc}"
                if os.environ.get("CI") == "true":
                    pytest.fail(message)
                pytest.skip(message)
            (folder / ".installed").write_text(" ".join(pins) + "\n")
    return folder


def client_env(tmp_path: Path) -> dict[str, str]:
    """Offline Hugging Face settings with caches under the test's folder."""
    return {
        **os.environ,
        "HF_HOME": str(tmp_path / "hf-home"),
        "HF_HUB_OFFLINE": "1",
        "HF_DATASETS_OFFLINE": "1",
        "PYTHONPATH": "",
    }


@pytest.fixture(scope="module")
def lerobot_export(split_dataset: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    dest = tmp_path_factory.mktemp("lerobot-interop") / "lfhcp"
    export_dataset(split_dataset, "lerobot", str(dest), options=LeRobotOptions(data_files_size_in_mb=1))
    return dest


def expected_arrays(url: str, dest: Path, path: Path) -> None:
    """The dataset's arrays in episode order, for a client to compare with (npz at ``path``)."""
    import pyarrow.parquet as pq

    sequences = np.concatenate(
        [
            pq.read_table(p, columns=["lfhcp/sequence_id"]).column(0).to_numpy()
            for p in sorted((dest / "meta/episodes").glob("*/*.parquet"))
        ]
    )
    group = open_dataset(url).group()
    np.savez(
        path,
        scans=group["scans"][:][sequences],
        pose=group["pose"][:][sequences],
        cmd=group["cmd"][:][sequences],
        goal=group["goal"][:][sequences],
    )


LEROBOT_CHILD = textwrap.dedent("""
    import json, sys
    import numpy as np
    from ledataset.datasets.lerobot_dataset import LeRobotDataset

    root, expected = sys.argv[1], np.load(sys.argv[2])
    ds = LeRobotDataset("lfhcp/planner", root=root)
    n = ds.meta.total_episodes
    scan = np.stack([t.numpy() for t in ds.hf_dataset["observation.scan"]]).reshape(n, 47, 720)
    out = {"frames": len(ds), "episodes": ds.num_episodes, "fps": ds.fps, "tasks": ds.meta.tasks.index.tolist(),
           "scan_dtype": str(scan.dtype), "scan_mm_equal": bool(np.array_equal(np.round(scan.astype(np.float64) * 1000).astype(np.uint16), expected["scans"]))}
    for feature, key in (("observation.pose", "pose"), ("observation.goal", "goal"), ("action", "cmd")):
        values = np.stack([t.numpy() for t in ds.hf_dataset[feature]]).reshape(expected[key].shape)
        out[f"{key}_equal"] = bool(np.array_equal(values, expected[key]))
    item = ds[3 * 47 + 10]
    out["item"] = {"episode_index": int(item["episode_index"]), "frame_index": int(item["frame_index"]), "task": item["task"],
                   "scan_shape": list(item["observation.scan"].shape),
                   "scan_equal": bool(np.array_equal(np.round(item["observation.scan"].numpy().astype(np.float64) * 1000), expected["scans"][3, 10]))}
    windowed = LeRobotDataset("lfhcp/planner", root=root, delta_timestamps={"observation.scan": [-0.4, -0.3, -0.2, -0.1, 0.0], "action": [0.0, 0.1, 0.2, 0.3, 0.4]})
    first = windowed[0]
    out["windowed"] = {"scan_shape": list(first["observation.scan"].shape), "action_shape": list(first["action"].shape),
                       "scan_is_pad": first["observation.scan_is_pad"].tolist()}
    val = [int(x) for x in ds.meta.info["splits"]["val"].split(":")]
    out["val_frames"] = len(LeRobotDataset("lfhcp/planner", root=root, episodes=list(range(*val))))
    out["stats_scan_mean_shape"] = list(ds.meta.stats["observation.scan"]["mean"].shape)
    print(json.dumps(out))
""")


def test_lerobot_dataset_loads_the_export(lerobot_export: Path, split_dataset: str, tmp_path: Path):
    venv = client_venv("lerobot-dataset", LEROBOT_PINS)
    expected_arrays(split_dataset, lerobot_export, tmp_path / "expected.npz")
    done = subprocess.run(
        [str(venv / "bin/python"), "-c", LEROBOT_CHILD, str(lerobot_export), str(tmp_path / "expected.npz")],
        capture_output=True,
        text=True,
        timeout=900,
        env=client_env(tmp_path),
    )
    assert done.returncode == 0, done.stderr[-4000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    info = json.loads((lerobot_export / "meta/info.json").read_text())
    assert (out["frames"], out["episodes"], out["fps"]) == (160 * STEPS, 160, 10)
    assert (
        out["scan_dtype"] == "float32"
        and out["scan_mm_equal"]
        and out["pose_equal"]
        and out["goal_equal"]
        and out["cmd_equal"]
    )
    assert (
        out["item"]["episode_index"] == 3
        and out["item"]["frame_index"] == 10
        and out["item"]["scan_shape"] == [720]
        and out["item"]["scan_equal"]
    )
    assert out["tasks"] == [
        "navigate to the goal among moving obstacles placed at the plan's critical points",
        "navigate to the goal in open space",
    ]
    assert out["windowed"] == {
        "scan_shape": [5, 720],
        "action_shape": [5, 2],
        "scan_is_pad": [True, True, True, True, False],
    }
    a, b = (int(x) for x in info["splits"]["val"].split(":"))
    assert out["val_frames"] == (b - a) * STEPS and out["stats_scan_mean_shape"] == [720]


def test_lerobot_doctor_finds_no_failure(lerobot_export: Path, tmp_path: Path):
    venv = client_venv("lerobot-doctor", DOCTOR_PINS)
    done = subprocess.run(
        [str(venv / "bin/lerobot-doctor"), "check", str(lerobot_export), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
        env=client_env(tmp_path),
    )
    assert done.returncode == 0, done.stderr[-4000:]
    report = json.loads(done.stdout)
    severity = {check["name"]: check["severity"] for check in report["checks"]}
    assert report["format_version"] == "v3" and report["summary"]["FAIL"] == 0, report
    for name in (
        "Metadata & Format Compliance",
        "Temporal Consistency",
        "Feature Consistency",
        "Action Quality",
        "Portability",
    ):
        assert severity[name] == "PASS", (
            name,
            [c["messages"] for c in report["checks"] if c["name"] == name],
        )


def test_datasets_loads_the_hf_export(split_dataset: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    datasets = pytest.importorskip("datasets")
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    dest = tmp_path / "hf"
    export_dataset(split_dataset, "hf", str(dest), options=HfOptions(row_group_mb=1))
    loaded = datasets.load_dataset("parquet", data_dir=str(dest), cache_dir=str(tmp_path / "cache"))
    assert set(loaded) == {"train", "val", "test", "gap"} and sum(len(s) for s in loaded.values()) == 160
    test = loaded["test"]
    assert test.features["scans"] == datasets.Array2D(shape=(47, 720), dtype="float32")
    assert test.features["obstacles"] == datasets.Array3D(shape=(27, 47, 2), dtype="float32")
    rows = test.with_format("numpy")[:]
    group = open_dataset(split_dataset).group()
    sequences = rows["sequence_id"]
    assert rows["scans"].shape == (len(sequences), 47, 720) and rows["scans"].dtype == np.float32
    assert np.array_equal(
        np.round(rows["scans"].astype(np.float64) * 1000).astype(np.uint16), group["scans"][:][sequences]
    )
    assert np.array_equal(rows["obstacles"], group["obstacles"][:][sequences], equal_nan=True)
    assert np.array_equal(rows["pose"], group["pose"][:][sequences])
    assert len(datasets.load_dataset(str(dest), cache_dir=str(tmp_path / "cache2"))["train"]) == len(
        loaded["train"]
    )
