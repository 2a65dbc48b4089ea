"""Critical-point figures: the map of every accepted window's critical points (the paper's "Obstacle
critical points map") and one window's generated obstacle trajectories around its plan (the paper's
"obstacle trajectories are generated from each critical point").

All positions are in the window frame: the robot starts at the origin facing +x, y to its left.
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Circle

from lfhcp_data.report.png import OBSTACLE_COLOUR, PLAN_COLOUR, new_figure, png_bytes


def critical_point_map_png(xy: np.ndarray, t_crit_s: np.ndarray, dpi: int) -> bytes:
    """Scatter of critical points xy (P, 2) m coloured by their critical time t_crit_s (P,) s."""
    fig = new_figure(6.0, 5.0)
    ax = fig.add_subplot()
    if len(xy):
        size = float(np.clip(2000 / len(xy), 0.5, 12))
        points = ax.scatter(xy[:, 0], xy[:, 1], c=t_crit_s, s=size, cmap="viridis", linewidths=0)
        fig.colorbar(points, ax=ax, label="t_crit (s)")
    else:
        ax.text(0.5, 0.5, "no accepted windows", transform=ax.transAxes, ha="center")
    ax.plot(
        [0], [0], marker=(3, 0, -90), color="k", markersize=10, linestyle="none", label="robot at plan start"
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x, ahead (m)")
    ax.set_ylabel("y, left (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    return png_bytes(fig, dpi)


def generated_trajectories_png(
    plan_xy: np.ndarray,
    critical_xy: np.ndarray,
    robot_at_crit: np.ndarray,
    tracks: np.ndarray,
    track_point: np.ndarray,
    radius: float,
    dpi: int,
) -> bytes:
    """One window: its plan, its critical points and the obstacle trajectories sampled through them.

    plan_xy (233, 2) m; critical_xy (M, 2) m, the obstacle centre at its critical time;
    robot_at_crit (M, 2) m, the plan position at that time; tracks (J, T, 2) m, sampled obstacle
    centres at the rendered steps; track_point (J,) int, which critical point each track passes
    through (colours); radius: obstacle radius (m).
    """
    fig = new_figure(6.0, 5.0)
    ax = fig.add_subplot()
    colours = [OBSTACLE_COLOUR, "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
    for j in range(len(tracks)):
        ax.plot(
            tracks[j, :, 0],
            tracks[j, :, 1],
            color=colours[track_point[j] % len(colours)],
            alpha=0.35,
            linewidth=0.8,
        )
    ax.plot(plan_xy[:, 0], plan_xy[:, 1], color=PLAN_COLOUR, linewidth=2.5, label="robot plan")
    for m, (centre, robot) in enumerate(zip(critical_xy, robot_at_crit)):
        colour = colours[m % len(colours)]
        ax.add_patch(Circle(tuple(centre), radius, fill=False, edgecolor=colour, linewidth=2))
        ax.plot([robot[0], centre[0]], [robot[1], centre[1]], ":", color=colour, linewidth=1)
        ax.plot(*robot, "o", color=PLAN_COLOUR, markersize=4)
    ax.plot([], [], color=OBSTACLE_COLOUR, alpha=0.5, label=f"{len(tracks)} generated obstacle trajectories")
    ax.plot([], [], "o", color=PLAN_COLOUR, markersize=4, label="robot at each t_crit")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x, ahead (m)")
    ax.set_ylabel("y, left (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    return png_bytes(fig, dpi)
