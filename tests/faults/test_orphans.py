"""Issue 13, case 1: workers die with their parent, and a stale task never commits into a newer run.

The races are made deterministic by pausing: a task function of ``support`` records its worker's
pid and polls for a "go" file, so the test kills the parent exactly while every worker is mid-task,
then releases the tasks and watches whether anything still writes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.faults.support import (
    CHILD_ENV,
    COMPLETE,
    PAUSED_CLI,
    PAUSED_POOL,
    REPO,
    TINY,
    alive,
    descendants_of,
    files_under,
    invoke,
    kill_all,
    sha256,
    wait_until,
)

KIND = "_KIND"  # what made the folder (lfhcp_data/layout.py), a marker like COMPLETE
SCRATCH = "_scratch"  # a stage's resumable work in progress (lfhcp_data/store/run.py's layout)
DEATH_BOUND_S = 10.0  # how long the orphans may take to notice their parent is gone
QUIET_S = 2.0  # how long the run is watched for new files after the release


def _kill_parent_mid_task(
    argv: list[str], paused: Path, go: Path, sig: signal.Signals, watched: Path, workers: int = 2
) -> tuple[dict[int, str], list[int], list[str]]:
    """Start ``argv``, wait until ``workers`` workers are paused mid-task, send ``sig`` to the parent
    only, release the tasks and watch ``watched``.

    Returns the parent's descendants (pid -> start time: workers, the resource tracker), those
    still alive ``DEATH_BOUND_S`` after the release, and the files that appeared under
    ``watched`` after the parent died.
    """
    paused.mkdir()
    parent = subprocess.Popen(
        argv,
        cwd=REPO,
        env={**CHILD_ENV, "LFHCP_FAULTS_PAUSED": str(paused), "LFHCP_FAULTS_GO": str(go)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    children: dict[int, str] = {}
    try:
        if not wait_until(lambda: len(list(paused.iterdir())) >= workers, timeout=120):
            parent.kill()
            pytest.fail(f"the workers never started their tasks:\n{parent.communicate()[1].decode()[-3000:]}")
        children = descendants_of(parent.pid)
        assert {int(p.name) for p in paused.iterdir()} <= set(children), (
            "the paused tasks do not run in the parent's descendants"
        )
        os.kill(parent.pid, sig)
        try:
            parent.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail(
                f"the parent did not exit within 30 s of {sig.name} (it waits for its paused workers)"
            )
        before = files_under(watched)
        go.write_text("go\n")
        wait_until(lambda: not alive(children), timeout=DEATH_BOUND_S)
        survivors = alive(children)
        wait_until(lambda: False, timeout=QUIET_S)
        return children, survivors, sorted(set(files_under(watched)) - set(before))
    finally:
        kill_all([parent.pid, *children])  # a failing run must not leave orphans behind
        parent.wait(timeout=30)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
def test_pool_workers_die_with_their_parent_and_write_nothing_after(tmp_path, sig):
    """LocalExecutor(2) with two tasks paused in its workers: kill only the parent, then release them."""
    paused, go, out = tmp_path / "paused", tmp_path / "go", tmp_path / "out"
    out.mkdir()
    argv = [sys.executable, "-c", PAUSED_POOL, str(paused), str(go), str(out)]
    children, survivors, new = _kill_parent_mid_task(argv, paused, go, sig, watched=out)
    assert len(children) >= 2
    assert not survivors, (
        f"{len(survivors)} of the parent's {len(children)} processes (workers, resource tracker) outlived it by {DEATH_BOUND_S:g} s"
    )
    assert not new, f"orphaned workers wrote {new} after their parent died"


@pytest.mark.integration
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
def test_generate_workers_die_with_it_and_write_no_part_after(tiny_run, tmp_path, sig):
    """``generate --workers 2`` killed while sample's tasks are paused in both workers: no worker
    outlives it, and no new file appears in the run once the tasks are released."""
    run = tiny_run("filter")
    paused, go = tmp_path / "paused", tmp_path / "go"
    argv = [sys.executable, "-c", PAUSED_CLI, "generate", "--run", str(run), "--workers", "2", *TINY]
    children, survivors, new = _kill_parent_mid_task(argv, paused, go, sig, watched=run)
    assert not survivors, (
        f"{len(survivors)} of generate's {len(children)} child processes outlived it by {DEATH_BOUND_S:g} s"
    )
    assert not new, f"orphaned workers wrote {new} into the run after generate died"


def _sample_tables(run: Path) -> dict[str, str]:
    """sha256 of each of the sample stage's three tables."""
    return {
        name: sha256(run / "sample" / name)
        for name in ("sequences.parquet", "obstacles.parquet", "windows.parquet")
    }


@pytest.mark.integration
def test_a_task_of_another_fingerprint_never_commits_into_the_stage_being_built(tiny_run, monkeypatch):
    """Tasks built for sample.seed=0 (fingerprint A) run after the sample folder was begun for
    seed=1 (fingerprint B), as orphans of a killed run do: the seed-1 run must not take their parts.

    The stale tasks are the real ones the stage built for A (captured from a real run), run with
    the real ``sample_task`` right after the runner begins the folder for B and before B looks for
    finished parts. Whether they are refused or fail, their output must stay invisible: B's tables
    are byte-identical to a clean seed-1 run's and the completed folder holds no stale part.
    """
    import lfhcp_data.stages.sample as sample_stage
    from lfhcp_data.store.run import RunDir

    clean, run = tiny_run("filter"), tiny_run("filter")
    seed1 = [*TINY, "--set", "sample.seed=1", "--workers", "1"]
    assert invoke("sample", "--run", str(clean), *seed1).code == 0
    expected = _sample_tables(clean)

    real_task, stale = sample_stage.sample_task, []

    def recording(task):
        stale.append(task)
        return real_task(task)

    monkeypatch.setattr(sample_stage, "sample_task", recording)
    first = invoke("sample", "--run", str(run), *TINY, "--workers", "1")
    assert first.code == 0, first.output
    assert len(stale) >= 2 and _sample_tables(run) != expected
    monkeypatch.setattr(sample_stage, "sample_task", real_task)

    real_begin, outcomes = RunDir.begin, []

    def begin_then_stale_writers(self, stage, *args, **kwargs):
        folder = real_begin(self, stage, *args, **kwargs)
        if stage == "sample":
            (Path(folder) / SCRATCH).mkdir(
                exist_ok=True
            )  # as the new run is about to look for finished parts there
            for task in stale:
                try:
                    real_task(task)
                    outcomes.append("ran")
                except Exception as exc:
                    outcomes.append(f"{type(exc).__name__}: {exc}")
        return folder

    monkeypatch.setattr(RunDir, "begin", begin_then_stale_writers)
    second = invoke("sample", "--run", str(run), *seed1)
    assert second.code == 0 and second.exception is None, second.output
    assert outcomes, "the runner never began the sample folder for the new fingerprint"
    assert _sample_tables(run) == expected, (
        f"seed-1 tables differ from a clean seed-1 run: parts of seed-0 tasks were committed into them (stale tasks: {outcomes[:2]})"
    )
    assert json.loads((run / "sample" / "manifest.json").read_text())["config"]["seed"] == 1
    leftovers = sorted(
        p.relative_to(run).as_posix()
        for p in (run / "sample").rglob("*")
        if p.is_file()
        and p.name
        not in {"sequences.parquet", "obstacles.parquet", "windows.parquet", "manifest.json", COMPLETE, KIND}
    )
    assert not leftovers, f"stale parts left in the completed stage folder: {leftovers}"
