"""evaluate from a script without the ``__main__`` guard: one clear line, not ``BrokenProcessPool``."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from lfhcp_data.evaluate.worlds import WORLDS_FORMAT

CALL = """\
import sys
from pathlib import Path
from lfhcp_data.evaluate.run import evaluate
from lfhcp_data.evaluate.settings import EvaluationSettings
"""
EVALUATE = (
    "evaluate(['straight'], sys.argv[1], Path(sys.argv[2]), trials=2, workers=2, "
    "settings=EvaluationSettings(episodes_per_task=1))\n"
)


def _run(tmp_path, script: str) -> subprocess.CompletedProcess[str]:
    worlds = tmp_path / "worlds.json"
    worlds.write_text(json.dumps({"format": WORLDS_FORMAT, "worlds": [{"name": "w0", "timeout_s": 1}]}))
    path = tmp_path / "script.py"
    path.write_text(script)
    return subprocess.run(
        [sys.executable, str(path), str(worlds), str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )


def test_a_script_without_the_guard_is_told_to_add_it(tmp_path):
    done = _run(tmp_path, CALL + EVALUATE)  # two tasks (2 trials, 1 episode a task) on 2 workers
    assert done.returncode != 0
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("lfhcp_data.errors.InputError: ") and str(tmp_path / "script.py") in last
    assert 'if __name__ == "__main__":' in last and "workers=1" in last
    assert not (tmp_path / "out" / "summary.json").exists()


@pytest.mark.integration  # a whole evaluation on two spawned workers: about 4 s
def test_a_guarded_script_runs_on_two_workers(tmp_path):
    done = _run(tmp_path, CALL + "if __name__ == '__main__':\n" + textwrap.indent(EVALUATE, "    "))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "summary.json").exists()
