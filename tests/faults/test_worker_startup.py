"""Issue 23 item 17: a driver killed while its pool's spawned workers are still starting (importing
the package) leaves no descendant alive 2 s later: the workers tie themselves to the parent before
any heavy import, and the resource tracker ends with them."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.faults.support import CHILD_ENV, alive, descendants_of

#: A driver shaped like the installed ``lfhcp-data`` script (its module imports the CLI, which every
#: spawned worker imports again as ``__mp_main__``), whose pool runs tasks that import the stages.
DRIVER = """
import time
from lfhcp_data.cli import main  # what the console script's module does
from lfhcp_data.executors.local import LocalExecutor
from lfhcp_data.kernels.raycast import beam_angles  # a task function whose module imports numpy

if __name__ == "__main__":
    with LocalExecutor(2) as pool:
        pool.run(beam_angles, [720] * 64, lambda task, result: None)
        time.sleep(60)
"""
DEADLINE_S = 2.0


def first_children(pid: int, timeout: float = 30.0) -> None:
    """Wait until ``pid`` has started some child process (its pool is spawning)."""
    end = time.monotonic() + timeout
    while not descendants_of(pid):
        if time.monotonic() > end:
            raise AssertionError("the driver started no worker")
        time.sleep(0.002)


@pytest.mark.parametrize("delay_s", [0.0, 0.05, 0.15, 0.3, 0.6, 1.2])
def test_no_worker_outlives_a_driver_killed_while_its_workers_start(tmp_path: Path, delay_s: float):
    script = tmp_path / "lfhcp-data-like.py"
    script.write_text(DRIVER)
    driver = subprocess.Popen([sys.executable, str(script)], env=CHILD_ENV, stderr=subprocess.DEVNULL)
    try:
        first_children(driver.pid)
        time.sleep(delay_s)
        family = descendants_of(driver.pid)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    killed = time.monotonic()
    while alive(family) and time.monotonic() - killed < DEADLINE_S:
        time.sleep(0.02)
    left = alive(family)
    assert not left, f"{len(left)} of {len(family)} descendants alive {DEADLINE_S} s after the driver's death"
