"""A learned planner deployed as the public code deploys it (``LfD_2D/run_policy.py``).

Every control step (0.05 s, line 26) the policy gets the last L scans, the last L commands it
output and the local goal, and the first horizon step of its last position is executed (lines
331-347: ``cmd[-1]`` then ``cmd[0]``). The scan buffer takes each new scan (the LiDAR runs at
10 Hz, the buffer's 0.1 s spacing) and starts as L copies of the first scan (line 280). The
past-action buffer starts as zeros (line 100) and takes the policy's output at every call, not
the executed command (lines 343-345), so it is spaced by the control period, 0.05 s, as there.
The local goal is :func:`lfhcp_data.evaluate.planners.base.goal_direction`. The optional safety
check wraps this planner (:mod:`lfhcp_data.evaluate.planners.safety`). Not reproduced: the
public code's filter that replaces an all-max-range scan by the previous one when it differs from
the mean of the last five by more than 0.2 m (lines 264-276), a guard against sensor dropouts this
simulator does not have.

torch is imported here only, so the simulator and the other planners never need it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import torch

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.planners.base import Observation, goal_direction

if TYPE_CHECKING:
    from lfhcp_data.planner.folder import LoadedPlanner


class LoadedPolicy(Protocol):
    """What a planner folder gives (``lfhcp_data.planner.folder.LoadedPlanner``)."""

    @property
    def model(self) -> torch.nn.Module:
        """In eval mode: model(scans (B, L, 720) float32 m, past_actions (B, L, 2), goal (B, 2)) -> (B, L, N, 2)."""
        ...

    @property
    def history(self) -> int:
        """L, scans and past actions per call."""
        ...

    @property
    def horizon(self) -> int:
        """N, actions predicted per position."""
        ...


@lru_cache(maxsize=8)
def load_folder_policy(folder: str) -> LoadedPlanner:
    """The planner of a ``train-planner`` folder (loaded once per process)."""
    from lfhcp_data.planner.folder import load_planner

    return load_planner(Path(folder))


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run torch on one thread inside the block (a worker per core; the same bits on any machine)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


class LearnedPlanner:
    """A policy network driving B lockstep episodes (see the module notes)."""

    def __init__(self, policy: LoadedPolicy):
        self.policy = policy
        self.history, self.horizon = int(policy.history), int(policy.horizon)
        self._scans: np.ndarray | None = None
        self._actions = np.zeros((0, self.history, 2), dtype=np.float32)

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` episodes: empty scan buffers, zero past actions."""
        self._scans = None
        self._actions = np.zeros((n_episodes, self.history, 2), dtype=np.float32)

    def interventions(self) -> np.ndarray:
        """No safety check of its own: zeros (B,)."""
        return np.zeros(len(self._actions), dtype=np.int64)

    def act(self, observation: Observation) -> np.ndarray:
        """Commands (B, 2): output[:, -1, 0] of one batched policy call over the active episodes."""
        scan = np.asarray(observation.scan, dtype=np.float32)
        if self._scans is None:
            self._scans = np.repeat(scan[:, None], self.history, axis=1)
        elif observation.scan_is_new:
            self._scans = np.concatenate([self._scans[:, 1:], scan[:, None]], axis=1)
        rows = np.flatnonzero(observation.active)
        out = np.zeros((len(scan), 2))
        if not len(rows):
            return out
        goal = goal_direction(observation.pose[rows], observation.goal[rows])
        with torch.inference_mode():
            actions = self.policy.model(
                torch.from_numpy(np.ascontiguousarray(self._scans[rows])),
                torch.from_numpy(np.ascontiguousarray(self._actions[rows])),
                torch.from_numpy(goal),
            )
        expected = (len(rows), self.history, self.horizon, 2)
        if tuple(actions.shape) != expected:
            raise InputError(
                "planner",
                "model output",
                f"shape {tuple(actions.shape)}, expected {expected} (B, L, N, 2)",
                "evaluate a planner folder written by train-planner",
            )
        command = actions[:, -1, 0].to(torch.float32).numpy()
        self._actions[rows] = np.concatenate([self._actions[rows, 1:], command[:, None]], axis=1)
        out[rows] = command
        return out
