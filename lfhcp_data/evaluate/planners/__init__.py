"""The planners an evaluation can run, named as on the command line.

A planner is any object with the :class:`~lfhcp_data.evaluate.planners.base.Planner` protocol
(``reset``, ``act``, ``interventions``), made by a *factory* called with the planner's options as
keywords. :data:`PLANNERS` names the factories: the built-ins ``straight`` (drive at the goal) and
``dwa`` (BARN's dynamic-window baseline on the scan), the references ``oracle`` and ``oracle-sensed``
(privileged: they read the worlds; ``oracle`` module), and every factory a distribution registers in
the entry-point group ``lfhcp_data.planners``; an import path ``package.module:factory`` works
too. A folder that ``train-planner`` wrote is a learned planner, deployed as ``run_policy.py``
deploys it, with the optional safety check. A :class:`PlannerSpec` names a planner picklably
(its factory by import path), so parallel tasks carry it to worker processes, which build it with
:func:`open_planner`.

Modules: ``base`` (the observation, the protocol, the local goal), ``straight``, ``dwa``,
``learned``, ``safety``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.planners.base import Observation, Planner
from lfhcp_data.evaluate.planners.safety import SafetyGuard
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.registry import Registry, load_object

#: Planner factories by name: ``factory(**options) -> Planner``.
PLANNERS: Registry[Callable[..., Planner]] = Registry("planner", "lfhcp_data.planners")
PLANNERS.register("straight", "lfhcp_data.evaluate.planners.straight:StraightPlanner")
PLANNERS.register("dwa", "lfhcp_data.evaluate.planners.dwa:dwa_planner")
PLANNERS.register("oracle", "lfhcp_data.evaluate.planners.oracle:oracle")
PLANNERS.register("oracle-sensed", "lfhcp_data.evaluate.planners.oracle:oracle_sensed")

LEARNED = "learned"

__all__ = [
    "LEARNED",
    "PLANNERS",
    "Observation",
    "Planner",
    "PlannerSpec",
    "open_planner",
    "planner_spec",
]


@dataclass(frozen=True)
class PlannerSpec:
    """A planner by name: its label in the results, its kind (the registered name or import path of
    its factory, or ``learned``), the factory's import path and options, whether the planner is
    privileged (it reads the worlds: a reference, not a deployable planner), and for a learned
    planner a picklable function that loads its policy (``LoadedPolicy``) and whether the safety
    check is on; a learned planner's training seed and its training without the seed
    (``seeds.training_key``), by which ``evaluate`` groups the seeds of one training."""

    label: str
    kind: str
    factory: str | None = None
    options: tuple[tuple[str, Any], ...] = ()
    policy: Callable[[], Any] | None = None
    safety: bool = False
    privileged: bool = False
    training_seed: int | None = None
    training_key: str | None = None


def planner_spec(name: str, *, safety: bool, options: Mapping[str, Any] | None = None) -> PlannerSpec:
    """The spec of a registered planner, an import path ``package.module:factory`` or a planner
    folder, checked now (an InputError names it): the planner is built once here, so a factory that
    refuses its options or makes no planner fails before any worker starts.

    The safety switch applies to learned planners, as in the public deployment; the others run
    without it. ``options`` go to a factory as keywords; a learned planner takes none.
    """
    options = dict(options or {})
    folder = Path(name)
    if name not in PLANNERS.names() and folder.is_dir():
        if options:
            raise InputError(
                name,
                "--planner-option",
                "a learned planner takes no options",
                "give options to a registered planner only",
            )
        from lfhcp_data.evaluate.planners.learned import load_folder_policy
        from lfhcp_data.evaluate.seeds import training_key

        loader = partial(load_folder_policy, str(folder.resolve()))
        policy = loader()  # fail here, not in a worker, on a folder that does not load
        key = training_key(
            {
                "planner": policy.config.model_dump(mode="json"),
                "datasets": [dict(vars(ref)) for ref in policy.datasets],
            }
        )
        return PlannerSpec(
            label=name,
            kind=LEARNED,
            policy=loader,
            safety=safety,
            training_seed=policy.config.seed,
            training_key=key,
        )
    if name not in PLANNERS.names() and ":" not in name:
        raise InputError(
            name,
            "planner",
            "neither a registered planner, an import path nor a folder",
            f"give one of {', '.join(PLANNERS.names())}, package.module:factory, or the folder train-planner wrote",
        )
    spec = PlannerSpec(
        label=name, kind=name, factory=PLANNERS.path(name), options=tuple(sorted(options.items()))
    )
    return replace(spec, privileged=bool(getattr(build_planner(spec), "privileged", False)))


def build_planner(spec: PlannerSpec) -> Planner:
    """The planner a factory spec makes, checked against the protocol."""
    if spec.factory is None:
        raise ValueError(f"planner {spec.label!r} has no factory: open a learned planner with open_planner")
    factory = load_object(spec.factory, "planner")
    try:
        planner = factory(**dict(spec.options))
    except TypeError as exc:
        raise InputError(
            spec.label,
            "--planner-option",
            f"the planner's factory refused its options ({exc})",
            "give only the keyword options its factory takes",
        ) from None
    missing = [
        method for method in ("reset", "act", "interventions") if not callable(getattr(planner, method, None))
    ]
    if missing:
        raise InputError(
            spec.label,
            "planner",
            f"{spec.factory} made a {type(planner).__name__}, which has no {', '.join(missing)}",
            "return an object with the Planner protocol (lfhcp_data.evaluate.planners.base.Planner)",
        )
    built: Planner = planner
    return built


@contextmanager
def open_planner(spec: PlannerSpec, settings: EvaluationSettings) -> Iterator[Planner]:
    """The planner of ``spec``, for the duration of the block (a learned one on one torch thread)."""
    if spec.factory is not None:
        yield build_planner(spec)
        return
    from lfhcp_data.evaluate.planners.learned import LearnedPlanner, one_torch_thread

    if spec.policy is None:
        raise ValueError(f"learned planner {spec.label!r} has no policy loader")
    planner: Planner = LearnedPlanner(spec.policy())
    if spec.safety:
        planner = SafetyGuard(planner, metric=settings.safety_metric, backup_speed=settings.backup_speed)
    with one_torch_thread():
        yield planner
