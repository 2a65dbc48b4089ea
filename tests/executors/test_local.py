"""The local process pool: one set of worker processes for every ``run`` until it is closed."""

from __future__ import annotations

import os

import pytest

from lfhcp_data.executors import LocalExecutor


def _pid(_: int) -> int:
    return os.getpid()


def _fail_on_three(i: int) -> int:
    if i == 3:
        raise ValueError("task 3 fails")
    return i


def test_runs_share_the_worker_processes_until_close():
    with LocalExecutor(2) as executor:
        first, second = set(), set()
        executor.run(_pid, range(8), lambda _, pid: first.add(pid))
        executor.run(_pid, range(8), lambda _, pid: second.add(pid))
        assert os.getpid() not in first and len(first) <= 2
        assert second <= first  # the same processes served the second run: no new start-up
        executor.close()
        third = set()
        executor.run(_pid, range(8), lambda _, pid: third.add(pid))
        assert not third & first  # closed, then a fresh pool


def test_a_failed_run_raises_and_leaves_no_pool_behind():
    executor = LocalExecutor(2)
    with pytest.raises(ValueError, match="task 3 fails"):
        executor.run(_fail_on_three, range(8), lambda *_: None)
    assert executor._pool is None
    done = []
    executor.run(_fail_on_three, range(3), lambda task, result: done.append(result))  # usable again
    assert sorted(done) == [0, 1, 2]
    executor.close()
