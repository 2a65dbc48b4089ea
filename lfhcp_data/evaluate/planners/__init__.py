"""The planners an evaluation can run, named as on the command line.

``straight`` (drive at the goal), ``dwa`` (BARN's dynamic-window baseline on the scan), or the
path of a planner folder from ``train-planner`` (deployed as ``run_policy.py`` deploys it, with
the optional safety check). Modules: ``base`` (the observation, the planner protocol, the local
goal), ``straight``, ``dwa``, ``learned``, ``safety``. A :class:`PlannerSpec` names a planner
picklably, so parallel tasks carry it to worker processes, which build it with
:func:`open_planner`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Literal

from ...errors import InputError
from ..settings import EvaluationSettings
from .base import Observation, Planner
from .dwa import DwaPlanner
from .safety import SafetyGuard
from .straight import StraightPlanner

BUILTIN = ("straight", "dwa")

__all__ = ["BUILTIN", "Observation", "Planner", "PlannerSpec", "open_planner", "planner_spec"]


@dataclass(frozen=True)
class PlannerSpec:
    """A planner by name: its label in the results, its kind, and for a learned planner a picklable
    function that loads its policy (``LoadedPolicy``) and whether the safety check is on."""

    label: str
    kind: Literal["straight", "dwa", "learned"]
    policy: Callable[[], Any] | None = None
    safety: bool = False


def planner_spec(name: str, *, safety: bool) -> PlannerSpec:
    """The spec of ``straight``, ``dwa`` or a planner folder path (checked now: an InputError names it).

    The safety switch applies to learned planners, as in the public deployment; the baselines run
    without it.
    """
    if name == "straight":
        return PlannerSpec(label=name, kind="straight")
    if name == "dwa":
        return PlannerSpec(label=name, kind="dwa")
    folder = Path(name)
    if not folder.is_dir():
        raise InputError(name, "planner", "neither a built-in planner nor a folder", f"give one of {', '.join(BUILTIN)} or the folder train-planner wrote")
    from .learned import load_folder_policy

    loader = partial(load_folder_policy, str(folder.resolve()))
    loader()  # fail here, not in a worker, on a folder that does not load
    return PlannerSpec(label=name, kind="learned", policy=loader, safety=safety)


@contextmanager
def open_planner(spec: PlannerSpec, settings: EvaluationSettings) -> Iterator[Planner]:
    """The planner of ``spec``, for the duration of the block (a learned one on one torch thread)."""
    if spec.kind == "straight":
        yield StraightPlanner()
    elif spec.kind == "dwa":
        yield DwaPlanner()
    else:
        from .learned import LearnedPlanner, one_torch_thread

        assert spec.policy is not None, "a learned PlannerSpec carries its policy loader"
        planner: Planner = LearnedPlanner(spec.policy())
        if spec.safety:
            planner = SafetyGuard(planner, metric=settings.safety_metric, backup_speed=settings.backup_speed)
        with one_torch_thread():
            yield planner
