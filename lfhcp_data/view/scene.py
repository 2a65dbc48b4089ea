"""What the viewer draws of one sequence, derived from its arrays: critical points and coverage cells.

A published dataset does not store the critical time t_crit of an obstacle (the sample stage keeps
its motion law, not dataset.zarr), so the viewer marks each critical obstacle's point of closest
approach to the robot over the 47 scans: g(K) passes the obstacle through its critical point at
t_crit, beside the plan where the robot is then, so the closest approach is where and when the
obstacle presses on the plan. Coverage cells are the paper's Table I (r, theta) bins
(``lfhcp_data.kernels.coverage``) of every critical obstacle at every scan whose four components
r, theta, s, psi all lie within bounds, the points the DCS counts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfhcp_data.dataset.format import CRITICAL
from lfhcp_data.kernels.coverage import PAPER_BINS, obstacle_components

R_BINS, THETA_BINS = PAPER_BINS[0], PAPER_BINS[1]


def critical_points(
    pose: np.ndarray, obstacles: np.ndarray, radius: np.ndarray, kind: np.ndarray
) -> list[dict[str, Any]]:
    """Closest approach of every critical obstacle: slot, step, x, y (window frame, m) and r (m, surface to robot centre).

    pose (T, 3) m, m, rad; obstacles (K, T, 2) m; radius (K,) m; kind (K,) int8.
    """
    out = []
    for k in np.flatnonzero(kind == CRITICAL):
        r = np.hypot(*(obstacles[k] - pose[:, :2]).T) - radius[k]
        if not np.isfinite(r).any():
            continue
        t = int(np.nanargmin(r))
        out.append(
            {
                "slot": int(k),
                "step": t,
                "x": float(obstacles[k, t, 0]),
                "y": float(obstacles[k, t, 1]),
                "r": float(r[t]),
            }
        )
    return out


def coverage_cells(
    pose: np.ndarray, obstacles: np.ndarray, velocity: np.ndarray, radius: np.ndarray, kind: np.ndarray
) -> dict[str, Any]:
    """The Table I (r, theta) bins this sequence fills.

    Inputs as ``critical_points`` plus velocity (K, T, 2) m/s. Returns ``r_edges`` (m) and
    ``theta_edges`` (deg), ``cells`` [[r_bin, theta_bin, first_step, points], ...] and ``steps``:
    for each of the T steps, the [r_bin, theta_bin] pairs filled at that step.
    """
    critical = np.flatnonzero(kind == CRITICAL)
    steps: list[list[list[int]]] = [[] for _ in range(pose.shape[0])]
    cells: dict[tuple[int, int], list[int]] = {}
    if len(critical):
        parts = obstacle_components(
            pose[None], obstacles[critical], velocity[critical], radius[critical, None]
        )  # 4 x (M, T)
        inside = np.ones(parts[0].shape, dtype=bool)
        bins = []
        for spec, values in zip(PAPER_BINS, parts):
            index, ok = spec.index(values)
            inside &= ok
            bins.append(index)
        for m, t in zip(*np.nonzero(inside)):
            cell = (int(bins[0][m, t]), int(bins[1][m, t]))
            steps[t].append(list(cell))
            first = cells.setdefault(cell, [int(t), 0])
            first[0], first[1] = min(first[0], int(t)), first[1] + 1
    return {
        "r_edges": R_BINS.edges.tolist(),
        "theta_edges": THETA_BINS.edges.tolist(),
        "cells": [[r, th, first, count] for (r, th), (first, count) in sorted(cells.items())],
        "steps": steps,
    }
