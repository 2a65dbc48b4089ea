"""Small worlds and stub policies for the evaluation tests (importable by worker processes)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from lfhcp_data.evaluate.worlds import Obstacle, Point, Pose, Wall, World


def world(
    name: str = "w",
    *,
    obstacles=(),
    walls=(),
    start=(3.0, 0.0, math.pi),
    goal=(0.0, 0.0),
    timeout: float = 30.0,
    tier: str = "t",
) -> World:
    """A small world: by default the robot 3 m from its goal, facing it."""
    return World(
        name=name,
        tier=tier,
        start=Pose(x=start[0], y=start[1], yaw=start[2]),
        goal=Point(x=goal[0], y=goal[1]),
        timeout_s=timeout,
        obstacles=list(obstacles),
        walls=[Wall(x_min=a, y_min=b, x_max=c, y_max=d) for a, b, c, d in walls],
    )


def static(x: float, y: float, radius: float = 0.5) -> Obstacle:
    """A cylinder that never moves."""
    return Obstacle(radius=radius, loop_s=1.0, keyframes=[(0.0, x, y)])


def mover(frames, loop: float, radius: float = 0.5) -> Obstacle:
    """A cylinder through keyframes [(t, x, y), ...] repeating every ``loop`` s."""
    return Obstacle(radius=radius, loop_s=loop, keyframes=[tuple(map(float, f)) for f in frames])


class GoalSeeker(torch.nn.Module):
    """(B, L, 720), (B, L, 2), (B, 2) -> (B, L, N, 2): forward at up to 1 m/s while the beams
    ahead are clear beyond 1 m, turning towards the goal."""

    def __init__(self, horizon: int):
        super().__init__()
        self.horizon = horizon

    def forward(self, scans: torch.Tensor, past_actions: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        front = scans[..., 300:420].amin(dim=-1)
        v = (front - 1.0).clamp(0.0, 1.0)
        w = 2.0 * goal[:, None, 1].expand_as(v)
        actions = torch.stack([v, w], dim=-1)
        return actions[:, :, None, :].expand(-1, -1, self.horizon, -1).contiguous()


class Recorder(torch.nn.Module):
    """Outputs action (k, -k) at call k (position L - 1, step 0) and keeps every input it saw."""

    def __init__(self, history: int, horizon: int):
        super().__init__()
        self.history, self.horizon, self.calls = history, horizon, []

    def forward(self, scans: torch.Tensor, past_actions: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        self.calls.append((scans.clone(), past_actions.clone(), goal.clone()))
        k = float(len(self.calls))
        out = torch.zeros(scans.shape[0], self.history, self.horizon, 2)
        out[:, -1, 0] = torch.tensor([k, -k])
        out[:, -1, 1:] = 99.0  # later horizon steps are never executed
        out[:, :-1] = -99.0  # nor earlier positions
        return out


@dataclass
class StubPolicy:
    """What ``load_planner`` gives: a model in eval mode, its history L and horizon N."""

    model: torch.nn.Module
    history: int
    horizon: int


def goal_seeker(history: int = 3, horizon: int = 2) -> StubPolicy:
    """A picklable policy loader for a learned PlannerSpec in tests."""
    return StubPolicy(GoalSeeker(horizon).eval(), history, horizon)
