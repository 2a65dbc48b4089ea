"""Closed-loop evaluation of planners among moving obstacles (issue 17), DynaBARN's protocol in 2D.

Modules: ``worlds`` (the worlds file format ``lfhcp-worlds/1``), ``dynabarn`` (the seeded
DynaBARN-like generator, paper Table III), ``settings`` (the simulator's and the deployment's
numbers), ``planners`` (straight, dwa, learned, and the safety check), ``episode`` (lockstep
episodes: control loop, contact, outcome, BARN score), ``task`` (the parallel task a worker runs),
``summary`` (rates and means with 95 % intervals), ``results`` and ``page`` (the files of an
evaluation), ``run`` (:func:`evaluate`). The numerical kernels are in ``lfhcp_data.kernels.sim``.

The names below are imported on first use, so that a worker process, which imports
``lfhcp_data.evaluate.task`` and hence this package, loads no table, storage or console library.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lfhcp_data.evaluate.run import DYNABARN_LIKE, evaluate
    from lfhcp_data.evaluate.settings import EvaluationSettings
    from lfhcp_data.evaluate.summary import EvaluationSummary
    from lfhcp_data.evaluate.worlds import WorldsFile, read_worlds

_WHERE = {
    "DYNABARN_LIKE": "lfhcp_data.evaluate.run",
    "evaluate": "lfhcp_data.evaluate.run",
    "EvaluationSettings": "lfhcp_data.evaluate.settings",
    "EvaluationSummary": "lfhcp_data.evaluate.summary",
    "WorldsFile": "lfhcp_data.evaluate.worlds",
    "read_worlds": "lfhcp_data.evaluate.worlds",
}

__all__ = [
    "DYNABARN_LIKE",
    "EvaluationSettings",
    "EvaluationSummary",
    "WorldsFile",
    "evaluate",
    "read_worlds",
]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'lfhcp_data.evaluate' has no attribute {name!r}")
