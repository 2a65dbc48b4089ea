"""Closed-loop evaluation of planners among moving obstacles (issue 17), DynaBARN's protocol in 2D.

Modules: ``worlds`` (the worlds file format ``lfhcp-worlds/1``), ``dynabarn`` (the seeded
DynaBARN-like generator, paper Table III), ``settings`` (the simulator's and the deployment's
numbers), ``planners`` (straight, dwa, learned, and the safety check), ``episode`` (lockstep
episodes: control loop, contact, outcome, BARN score), ``summary`` (rates and means with 95 %
intervals), ``results`` and ``page`` (the files of an evaluation), ``run`` (:func:`evaluate`).
The numerical kernels are in ``lfhcp_data.kernels.sim``.
"""

from __future__ import annotations

from lfhcp_data.evaluate.run import DYNABARN_LIKE, evaluate
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.evaluate.worlds import WorldsFile, read_worlds

__all__ = [
    "DYNABARN_LIKE",
    "EvaluationSettings",
    "EvaluationSummary",
    "WorldsFile",
    "evaluate",
    "read_worlds",
]
