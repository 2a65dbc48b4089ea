"""Issue 23, items 3, 4, 5, 6, 8, 12 and 18: worlds files and ``evaluate`` under hostile input.

A worlds path linked to ``/dev/zero`` or a FIFO, a file of hundreds of MB, absurd obstacle and
keyframe counts, JSON the parser cannot take (deep nesting, a 5,000-digit integer), coordinates of
1e308, a start inside a wall or an obstacle and ``--trials 100000000`` are each refused with one
error naming the file and the field, within bounded memory and time. Tracks are stored without
padding to the longest, the results hold no copy of an oversized input, the progress bar shows
before any per-trial preparation, a worker imports only what its task needs, and an evaluation's
fingerprint follows a learned planner's weights.
"""

from __future__ import annotations

import io
import json
import math
import os
import pickle
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests.faults.support import (
    CHILD_ENV,
    REPO,
    assert_error_names,
    assert_probe_refused,
    assert_refused,
    invoke,
    probe,
    run_cli,
)

HANG_TIMEOUT_S = 30.0
READ = {"read_worlds": "lfhcp_data.evaluate.worlds", "Path": "pathlib"}
#: Resident memory (bytes) a refused or small read stays below: the interpreter, numpy and pydantic
#: take about 80 MB.
SMALL_PEAK = 250_000_000


def document(*worlds: dict[str, Any], source: str = "test") -> dict[str, Any]:
    return {"format": "lfhcp-worlds/1", "source": source, "worlds": list(worlds)}


def world(name: str = "w", **fields: Any) -> dict[str, Any]:
    """A small world as JSON: the robot at (3, 0) facing its goal at the origin."""
    return {
        "name": name,
        "start": {"x": 3.0, "y": 0.0, "yaw": math.pi},
        "goal": {"x": 0.0, "y": 0.0},
        "timeout_s": 2.0,
        **fields,
    }


def static(x: float, y: float, radius: float = 0.5) -> dict[str, Any]:
    return {"radius": radius, "loop_s": 1.0, "keyframes": [[0.0, x, y]]}


def write(path: Path, doc: dict[str, Any] | str) -> Path:
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def evaluate_cli(worlds: Path, out: Path, *extra: str) -> Any:
    return invoke(
        "evaluate", "straight", "--worlds", str(worlds), "--out", str(out), "--workers", "1", *extra
    )


# --- item 4: links and special files ---------------------------------------------------------------


def test_a_worlds_path_linked_to_dev_zero_is_refused_unread(tmp_path):
    link = tmp_path / "worlds.json"
    link.symlink_to("/dev/zero")
    result = probe(
        f"read_worlds(Path({str(link)!r}))", READ, timeout=HANG_TIMEOUT_S, trace_memory_errors=True
    )
    assert_probe_refused(result, str(link), "file")
    assert result["maxrss_bytes"] < SMALL_PEAK, f"peak {result['maxrss_bytes'] / 1e6:.0f} MB"


def test_a_worlds_path_linked_to_a_real_file_is_refused(tmp_path):
    target = write(tmp_path / "real.json", document(world()))
    link = tmp_path / "worlds.json"
    link.symlink_to(target)
    refused = evaluate_cli(link, tmp_path / "eval")
    assert_refused(refused, str(link), "file")
    assert not (tmp_path / "eval").exists()


def test_a_worlds_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "worlds.json"
    os.mkfifo(fifo)
    result = probe(f"read_worlds(Path({str(fifo)!r}))", READ, timeout=HANG_TIMEOUT_S)
    assert_probe_refused(result, str(fifo), "file")


# --- item 5: sizes and counts ----------------------------------------------------------------------


def test_a_worlds_file_of_hundreds_of_megabytes_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.json"
    with path.open("w") as f:
        f.write('{"format": "lfhcp-worlds/1", "source": "')
        f.truncate(300_000_000)  # sparse: the size a reader sees, without 300 MB of disk
    result = probe(f"read_worlds(Path({str(path)!r}))", READ, trace_memory_errors=True)
    assert_probe_refused(result, str(path), "file")
    assert "bytes" in result["message"], result["message"]
    assert result["maxrss_bytes"] < SMALL_PEAK, f"peak {result['maxrss_bytes'] / 1e6:.0f} MB"


def test_a_source_as_long_as_a_book_is_refused_and_never_copied(tmp_path):
    path = write(tmp_path / "worlds.json", document(world(), source="x" * 2_000_000))
    refused = evaluate_cli(path, tmp_path / "eval")
    assert_refused(refused, str(path), "source")
    assert not (tmp_path / "eval").exists()


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        (document(world(obstacles=[static(100.0 + i, 50.0) for i in range(5_000)])), "worlds[0].obstacles"),
        (
            document(
                world(obstacles=[{"loop_s": 2e5, "keyframes": [[t, 5.0, 5.0] for t in range(200_000)]}])
            ),
            "worlds[0].obstacles[0].keyframes",
        ),
        (
            document(
                world(walls=[{"x_min": i, "y_min": 50, "x_max": i + 0.5, "y_max": 51} for i in range(5_000)])
            ),
            "worlds[0].walls",
        ),
        (document(*[world(f"w{i}") for i in range(20_000)]), "worlds"),
        (document(world(name="n" * 10_000)), "worlds[0].name"),
    ],
    ids=["5000-obstacles", "200000-keyframes", "5000-walls", "20000-worlds", "a-long-name"],
)
def test_absurd_counts_are_refused_naming_the_field(tmp_path, doc, field):
    path = write(tmp_path / "worlds.json", doc)
    result = probe(f"read_worlds(Path({str(path)!r}))", READ)
    assert_probe_refused(result, str(path), field)
    assert result["maxrss_bytes"] < 500_000_000, f"peak {result['maxrss_bytes'] / 1e6:.0f} MB"


def test_a_million_obstacles_are_refused_by_the_file_size(tmp_path):
    obstacle = json.dumps(static(100.0, 50.0))
    path = tmp_path / "worlds.json"
    path.write_text(
        json.dumps(document(world()))[:-3] + ', "obstacles": [' + ",".join([obstacle] * 1_000_000) + "]}]}"
    )
    result = probe(f"read_worlds(Path({str(path)!r}))", READ, timeout=60)
    assert_probe_refused(result, str(path), "file")
    assert result["maxrss_bytes"] < SMALL_PEAK, f"peak {result['maxrss_bytes'] / 1e6:.0f} MB"


def test_tracks_are_not_padded_to_the_longest(tmp_path):
    """999 static obstacles and one of 10,000 keyframes: padded, 1,000 x 10,001 slots (240 MB)."""
    long = {"loop_s": 1e4, "keyframes": [[t, 5.0 + (t % 7), 5.0] for t in range(10_000)]}
    path = write(
        tmp_path / "worlds.json",
        document(world(obstacles=[static(100.0 + i % 100, 50.0 + i // 100) for i in range(999)] + [long])),
    )
    result = probe(
        f"read_worlds(Path({str(path)!r})).worlds[0].tracks().positions(1234.5)[-1].tolist()",
        READ,
        trace_memory_errors=True,
    )
    assert "error" not in result, result
    assert json.loads(result["returned"]) == [5.0 + (1234 % 7) + 0.5 * ((1235 % 7) - (1234 % 7)), 5.0]
    assert result["maxrss_bytes"] < SMALL_PEAK, f"peak {result['maxrss_bytes'] / 1e6:.0f} MB"


def test_the_results_draw_what_they_need_and_copy_the_worlds_once(tmp_path):
    """One world of 1,000 obstacles of 500 keyframes each (9 MB): summary and page stay small."""
    obstacles = [
        {"loop_s": 500.0, "keyframes": [[t, -8.0 + (t % 16) + 0.01 * k, 6.0 + k / 200] for t in range(500)]}
        for k in range(1_000)
    ]
    path = write(tmp_path / "worlds.json", document(world(obstacles=obstacles)))
    out = tmp_path / "eval"
    done = evaluate_cli(path, out, "--trials", "1")
    assert done.code == 0, done.output
    sizes = {p.name: p.stat().st_size for p in out.iterdir()}
    assert sizes["summary.json"] < 20_000, sizes
    assert sizes["page.html"] < 2_000_000, sizes
    assert sizes["worlds.json"] < 1.2 * path.stat().st_size, sizes


# --- item 6: trials and progress -------------------------------------------------------------------


def test_a_hundred_million_trials_are_refused_at_once(tmp_path):
    path = write(tmp_path / "worlds.json", document(world()))
    start = time.monotonic()
    try:
        refused = run_cli(
            "evaluate",
            "straight",
            "--worlds",
            str(path),
            "--trials",
            "100000000",
            "--out",
            str(tmp_path / "e"),
            timeout=60,
        )
    except subprocess.TimeoutExpired:
        pytest.fail("--trials 100000000 ran for a minute without refusing")
    assert_refused(refused, "evaluate", "trials")
    assert time.monotonic() - start < 60 and not (tmp_path / "e").exists()


class _Stop(Exception):
    """Raised by the recording executor: the test needs no episode run."""


class _TimedWrites(io.StringIO):
    """A console file that notes when it was first written to."""

    first: float | None = None

    def write(self, s: str) -> int:
        if self.first is None and s.strip():
            self.first = time.perf_counter()
        return super().write(s)


class _StopAtRun:
    """An executor that notes when it is handed the tasks and stops there."""

    at: float | None = None

    def run(self, fn: Any, tasks: Any, on_result: Any) -> None:
        self.at = time.perf_counter()
        raise _Stop


def test_the_progress_bar_shows_before_the_trial_draws(tmp_path):
    """An obstacle parked on the start for all but the last second of its loop makes every trial's
    start-time draw try all its candidates: 100 trials x 100 draws over 1,000 tracks (seconds)."""
    from rich.console import Console

    from lfhcp_data.evaluate.planners import planner_spec
    from lfhcp_data.evaluate.run import run_evaluation
    from lfhcp_data.evaluate.settings import EvaluationSettings
    from lfhcp_data.evaluate.worlds import WorldsFile

    park = {"loop_s": 1000.0, "keyframes": [[0, 3.0, 0.0], [999, 3.0, 0.0], [999.5, 9.0, 9.0]]}
    movers = [
        {"loop_s": 400.0, "keyframes": [[t, 20.0 + k % 30, 20.0 + k // 30 + t / 400] for t in range(400)]}
        for k in range(999)
    ]
    worlds = WorldsFile.model_validate(document(world(obstacles=[park, *movers])))
    screen, executor = _TimedWrites(), _StopAtRun()
    start = time.perf_counter()
    with pytest.raises(_Stop):
        run_evaluation(
            [planner_spec("straight", safety=True)],
            worlds,
            tmp_path / "out",
            trials=100,
            seed=0,
            executor=executor,
            console=Console(file=screen, force_terminal=True, width=120),
            settings=EvaluationSettings(),
        )
    assert screen.first is not None and "evaluate" in screen.getvalue()
    shown = screen.first - start
    assert shown < 1.0, f"the progress bar showed {shown:.1f} s after the call (after the trial draws)"


# --- item 8: what the parser cannot take, and absurd coordinates ------------------------------------


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ('{"format": "lfhcp-worlds/1", "worlds": ' + "[" * 100_000 + "]" * 100_000 + "}", "file"),
        ('{"format": "lfhcp-worlds/1", "worlds": [{"name": "w", "timeout_s": ' + "9" * 5_000 + "}]}", "file"),
        (
            json.dumps(document(world(obstacles=[{"loop_s": 1, "keyframes": [[0, 1e308, 0]]}]))),
            "worlds[0].obstacles[0].keyframes[0]",
        ),
        (json.dumps(document(world(start={"x": 1e308, "y": 0.0}))), "worlds[0].start.x"),
        (json.dumps(document(world(goal={"x": 0.0, "y": -1e300}))), "worlds[0].goal.y"),
        (
            json.dumps(document(world(walls=[{"x_min": -1e308, "y_min": 0, "x_max": 1, "y_max": 1}]))),
            "worlds[0].walls[0].x_min",
        ),
        (json.dumps(document(world(start={"x": 3.0, "y": 0.0, "yaw": 1e200}))), "worlds[0].start.yaw"),
    ],
    ids=[
        "nested-brackets",
        "5000-digit-integer",
        "keyframe-1e308",
        "start-1e308",
        "goal-1e300",
        "wall-1e308",
        "yaw-1e200",
    ],
)
def test_what_the_parser_or_the_simulator_cannot_take_is_one_error_line(tmp_path, text, field):
    path = write(tmp_path / "worlds.json", text)
    refused = evaluate_cli(path, tmp_path / "eval", "--trials", "1")
    assert_refused(refused, str(path), field)
    assert not (tmp_path / "eval").exists()


# --- item 12: a start inside a wall or an obstacle ---------------------------------------------------


@pytest.mark.parametrize(
    "obstacles_and_walls",
    [
        {"walls": [{"x_min": 2.9, "y_min": -1.0, "x_max": 3.1, "y_max": 1.0}]},
        {"walls": [{"x_min": 3.25, "y_min": -1.0, "x_max": 4.0, "y_max": 1.0}]},  # touching the footprint
        {"obstacles": [static(3.0, 0.3)]},
        {"obstacles": [{"loop_s": 4.0, "keyframes": [[0, 2.9, 0.0], [2, 3.1, 0.2]]}]},  # always on it
    ],
    ids=["wall-across", "wall-touching", "static-obstacle", "obstacle-on-it-all-loop"],
)
def test_a_start_inside_a_wall_or_an_obstacle_is_refused_naming_it(tmp_path, obstacles_and_walls):
    path = write(tmp_path / "worlds.json", document(world("fine"), world("bad", **obstacles_and_walls)))
    refused = evaluate_cli(path, tmp_path / "eval", "--trials", "1")
    assert_refused(refused, str(path), "worlds[1].start")
    assert not (tmp_path / "eval").exists()


def test_an_obstacle_that_only_crosses_the_start_is_evaluated(tmp_path):
    """Guard: the trial start times keep a passing obstacle clear of the robot, so the world runs."""
    crossing = {"loop_s": 8.0, "keyframes": [[0, 3.0, -4.0], [4, 3.0, 4.0]]}
    path = write(tmp_path / "worlds.json", document(world(obstacles=[crossing])))
    done = evaluate_cli(path, tmp_path / "eval", "--trials", "2")
    assert done.code == 0, done.output


# --- item 18: what a worker imports ------------------------------------------------------------------

WORKER = r"""
import pickle, sys
fn, task = pickle.loads(sys.stdin.buffer.read())
fn(task)
heavy = ("pyarrow", "polars", "zarr", "fsspec", "upath", "rich", "typer", "torch", "scipy", "pandas", "dask")
print(sorted({m.split(".")[0] for m in sys.modules} & set(heavy)))
"""


class _Capture:
    """An executor that keeps the function and the first task it is handed."""

    got: tuple[Any, Any] | None = None

    def run(self, fn: Any, tasks: Any, on_result: Any) -> None:
        self.got = (fn, next(iter(tasks)))
        raise _Stop


def test_a_worker_imports_only_what_its_task_needs(tmp_path):
    """A straight-line planner's task, unpickled and run in a fresh interpreter as a spawned worker
    does, imports no table, storage, console, torch or scipy library."""
    from lfhcp_data.evaluate import evaluate

    path = write(tmp_path / "worlds.json", document(world(obstacles=[static(1.0, 2.0)])))
    capture = _Capture()
    with pytest.raises(_Stop):
        evaluate(["straight"], str(path), tmp_path / "out", trials=1, executor=capture)
    child = subprocess.run(
        [sys.executable, "-c", WORKER],
        input=pickle.dumps(capture.got),
        cwd=REPO,
        env=CHILD_ENV,
        capture_output=True,
        timeout=120,
    )
    assert child.returncode == 0, child.stderr.decode()[-3000:]
    assert child.stdout.decode().strip() == "[]", f"the worker imported {child.stdout.decode().strip()}"


# --- item 3: the weights are part of the evaluation's fingerprint -----------------------------------


def planner_folder(path: Path, seed: int) -> Path:
    """A complete planner folder (manifest.json, _COMPLETE) of a small untrained model; the seed is not
    part of its fingerprint, so two seeds give two folders of one fingerprint and different weights."""
    import torch

    from lfhcp_data.config.planner import PlannerConfig
    from lfhcp_data.planner.folder import write_config, write_manifest, write_weights
    from lfhcp_data.planner.model import MotionPlannerTransformer
    from lfhcp_data.store.artefact import Built, build_artefact

    config = PlannerConfig(embed_dim=32, feedforward=64, cnn_channels=(8, 16))

    def build(out: Any) -> Built:
        torch.manual_seed(seed)
        model = MotionPlannerTransformer(config)
        write_weights(Path(out), model)
        write_config(Path(out), config, [], model)
        write_manifest(Path(out))
        return Built()

    build_artefact(path, "train-planner", "lfhcp_data.planner.folder", {"test": 1}, {}, build)
    return path


def swap_weights(folder: Path, other: Path) -> None:
    """Put ``other``'s model.pt into ``folder`` and rewrite its manifests to match (manifest.parquet,
    and the rows of manifest.json), as a tool that "repairs" manifests would: the folder's
    fingerprint stays the same."""
    swapped = ("model.pt", "manifest.parquet")
    for name in swapped:
        shutil.copyfile(other / name, folder / name)
    manifest = json.loads((folder / "manifest.json").read_text())
    theirs = {o["path"]: o for o in json.loads((other / "manifest.json").read_text())["outputs"]}
    manifest["outputs"] = [theirs[o["path"]] if o["path"] in swapped else o for o in manifest["outputs"]]
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")


def test_swapped_weights_run_the_evaluation_again(tmp_path):
    pytest.importorskip("torch")
    from lfhcp_data.evaluate.artefact import evaluate_folder
    from lfhcp_data.evaluate.planners.learned import load_folder_policy

    a, b = planner_folder(tmp_path / "a", seed=0), planner_folder(tmp_path / "b", seed=1)
    fingerprints = [json.loads((p / "manifest.json").read_text())["fingerprint"] for p in (a, b)]
    assert (
        fingerprints[0] == fingerprints[1] and (a / "model.pt").read_bytes() != (b / "model.pt").read_bytes()
    )
    path = write(tmp_path / "worlds.json", document(world(timeout_s=0.5)))
    first = evaluate_folder([str(a)], str(tmp_path / "eval"), worlds=str(path), trials=1)
    swap_weights(a, b)
    load_folder_policy.cache_clear()  # a new process would load the new weights
    again = evaluate_folder([str(a)], str(tmp_path / "eval"), worlds=str(path), trials=1)
    assert again.built, "the evaluation said 'complete, skipped' with the results of the old weights"
    assert again.manifest.fingerprint != first.manifest.fingerprint


def test_weights_that_differ_from_the_planners_manifest_are_refused(tmp_path):
    pytest.importorskip("torch")
    from lfhcp_data.evaluate.artefact import evaluate_folder

    a, b = planner_folder(tmp_path / "a", seed=0), planner_folder(tmp_path / "b", seed=1)
    for name in ("model.pt", "manifest.parquet"):  # manifest.json still records a's weights
        shutil.copyfile(b / name, a / name)
    path = write(tmp_path / "worlds.json", document(world(timeout_s=0.5)))
    with pytest.raises(Exception) as caught:
        evaluate_folder([str(a)], str(tmp_path / "eval"), worlds=str(path), trials=1)
    assert_error_names(caught.value, str(a / "model.pt"))
    assert not (tmp_path / "eval").exists()
