"""The evaluation's page: the results table, a map of every world and film strips of chosen episodes.

Self-contained like the report (``lfhcp_data.report.html``: no script, no network): maps and frames
are inline SVG. A world map shows its walls, the obstacles' keyframe paths, the start, the goal
circle and every planner's path in trial 0 (a cross where it collided). A film strip shows one
episode at six instants, 10 m around the robot: the obstacles where they stood, the robot's
footprint and its path so far.
Strips are drawn for each planner's first success and first collision, in world order; a
collision's strip carries its failure fields (:mod:`.failure`) and an anchor
(``strip-PLANNER-WORLD-TRIAL``, indexes from 0) that its row of the collisions section links to.
That section lists the first MAX_COLLISION_ROWS collisions with their failure fields, and the
results section has the failure counts per planner and tier beside the rates.

The page draws what a reader can see, so its size stays bounded whatever the worlds hold: maps of
the first MAX_MAPS worlds, at most PATH_POINTS keyframes of paths per map (evenly chosen along
each obstacle's path; DynaBARN's paths are drawn whole), and in a frame only the obstacles in it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from lfhcp_data.evaluate.summary import EvaluationSummary, Mean, Rate
from lfhcp_data.evaluate.worlds import World, WorldsFile
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH
from lfhcp_data.report.html import Section, page, paragraph, table, text

if TYPE_CHECKING:
    from lfhcp_data.evaluate.episode import EpisodeResult
    from lfhcp_data.evaluate.failure import Failure
    from lfhcp_data.evaluate.results import PlannerResults

COLOURS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#7f7f7f")
FRAMES = 6
MAP_PX = 220
FRAME_PX = 170
FRAME_M = 10.0  # m: width of a film-strip frame, centred on the robot
GRID = 'style="display:flex;flex-wrap:wrap;gap:10px"'
MAX_MAPS = 100  # worlds drawn as maps
PATH_POINTS = 5_000  # keyframes drawn per map, shared by its obstacles' paths
MAX_COLLISION_ROWS = 500  # collisions listed with their failure fields


def evaluation_page(results: Sequence[PlannerResults], worlds: WorldsFile, summary: EvaluationSummary) -> str:
    """The whole HTML document."""
    subtitle = f"{summary.worlds} worlds x {summary.trials} trials, seed {summary.seed}; worlds: {worlds.source.split(':')[0] or 'given'}"
    sections = [
        Section("results", "Results", _results_table(summary) + _failure_table(summary)),
        Section("worlds", "Worlds", _legend(results) + _world_maps(results, worlds)),
        Section("collisions", "Collisions", _collision_rows(results, worlds)),
        Section("episodes", "Episodes", _film_strips(results, worlds)),
    ]
    return page("lfhcp-data closed-loop evaluation", subtitle, sections)


def _rate(r: Rate) -> str:
    return f"{100 * r.rate:.1f} % [{100 * r.low:.1f}, {100 * r.high:.1f}]"


def _mean(m: Mean, digits: int) -> str:
    if m.mean is None:
        return "-"
    if m.low is None or m.high is None:
        return f"{m.mean:.{digits}f}"
    return f"{m.mean:.{digits}f} [{m.low:.{digits}f}, {m.high:.{digits}f}]"


def _results_table(summary: EvaluationSummary) -> str:
    header = [
        "planner",
        "safety",
        "group",
        "episodes",
        "success",
        "collision",
        "timeout",
        "time of successes (s)",
        "score",
    ]
    rows: list[list[object]] = []
    rules: list[int] = []
    for p in summary.planners:
        rules.append(len(rows))
        for g in p.groups:
            rows.append(
                [
                    p.planner + (" (privileged: reads the worlds)" if p.privileged else ""),
                    "on" if p.safety else "off",
                    g.group,
                    g.episodes,
                    _rate(g.success),
                    _rate(g.collision),
                    _rate(g.timeout),
                    _mean(g.time_s, 1),
                    _mean(g.score, 3),
                ]
            )
    note = paragraph(
        f"Intervals: {summary.intervals}. Score: BARN's success x T_opt / clip(T, 2 T_opt, 8 T_opt)."
    )
    return table(header, rows, numeric=(3, 4, 5, 6, 7, 8), rules=rules[1:]) + note


def _failure_table(summary: EvaluationSummary) -> str:
    """Per planner and group: what its collisions were (the counts of summary.json's failures)."""
    header = [
        "planner",
        "group",
        "collisions",
        "obstacle",
        "wall",
        "front",
        "side",
        "rear",
        "stopped",
        "reversing",
        "safety had intervened",
        "obstacle never in a scan",
        "warning (s)",
    ]
    rows: list[list[object]] = []
    rules: list[int] = []
    for p in summary.planners:
        rules.append(len(rows))
        for g in p.groups:
            f = g.failures
            if f is not None:
                rows.append(
                    [
                        p.planner,
                        g.group,
                        f.collisions,
                        f.obstacle,
                        f.wall,
                        f.front,
                        f.side,
                        f.rear,
                        f.stopped,
                        f.reversing,
                        f.intervened,
                        f.unseen,
                        _mean(f.warning_s, 1),
                    ]
                )
    note = paragraph(
        "What the collisions were (episodes.parquet's failure fields): front, side and rear are the "
        "bearing of the thing hit within 45 degrees of ahead, between, within 45 degrees of behind; "
        "stopped |v| < 0.05 m/s; reversing v <= -0.05 m/s; warning: from the first scan in which the "
        "obstacle gave a return (in range and field of view, not occluded) to the contact."
    )
    return (table(header, rows, numeric=tuple(range(2, 13)), rules=rules[1:]) + note) if rows else ""


def _strip_anchor(planner: int, episode: EpisodeResult) -> str:
    return f"strip-{planner}-{episode.world_index}-{episode.trial}"


def _failure_cells(failure: Failure) -> list[str]:
    """A collision's failure fields as the cells of the collisions table (after planner, world, trial, time)."""
    seen = "never" if failure.first_seen_s is None else f"{failure.first_seen_s:.1f}"
    return [
        f"{failure.hit} {failure.hit_index}",
        f"{failure.approach} ({failure.approach_deg:+.0f} deg)",
        f"{failure.robot_v_mps:+.2f}",
        "-" if failure.obstacle_speed_mps is None else f"{failure.obstacle_speed_mps:.2f}",
        "stopped" if failure.stopped else "reversing" if failure.reversing else "forward",
        "-" if failure.last_intervention_s is None else f"yes (last {failure.last_intervention_s:.2f} s)",
        "-" if failure.hit == "wall" else seen,
        "-" if failure.warning_s is None else f"{failure.warning_s:.1f}",
    ]


FAILURE_HEADER = (
    "hit",
    "approach",
    "robot v (m/s)",
    "obstacle speed (m/s)",
    "robot",
    "safety had intervened",
    "first seen (s)",
    "warning (s)",
)


def _collision_rows(results: Sequence[PlannerResults], worlds: WorldsFile) -> str:
    """The first MAX_COLLISION_ROWS collisions, one row each, linked to their film strip where one is drawn."""
    stripped = {(i, _first(r, "collision")) for i, r in enumerate(results)}
    collisions = [
        (i, r, e, failure)
        for i, r in enumerate(results)
        for e in r.episodes
        if (failure := e.failure) is not None
    ]
    head = "".join(
        f"<th>{text(h)}</th>" for h in ("planner", "world", "trial", "sim time (s)", *FAILURE_HEADER)
    )
    body = []
    for i, r, e, failure in collisions[:MAX_COLLISION_ROWS]:
        name = text(worlds.worlds[e.world_index].name)
        if (i, (e.world_index, e.trial)) in stripped:
            name = f'<a href="#{_strip_anchor(i, e)}">{name}</a>'
        cells = [text(r.spec.label), name, str(e.trial), f"{e.sim_time_s:.2f}"]
        cells += [text(c) for c in _failure_cells(failure)]
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    if not body:
        return paragraph("No collisions.")
    more = len(collisions) > MAX_COLLISION_ROWS
    note = paragraph(
        f"The first {MAX_COLLISION_ROWS} of {len(collisions)} collisions; episodes.parquet holds them all."
    )
    return (
        f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
        + (note if more else "")
        + paragraph("A world's name links to the episode's film strip where one is drawn.")
    )


def _first(r: PlannerResults, outcome: str) -> tuple[int, int] | None:
    """(world index, trial) of a planner's first episode with ``outcome``, in world order (None: none)."""
    episode = next((e for e in r.episodes if e.outcome == outcome), None)
    return None if episode is None else (episode.world_index, episode.trial)


def _legend(results: Sequence[PlannerResults]) -> str:
    items = "".join(
        f'<span style="color:{COLOURS[i % len(COLOURS)]};margin-right:1.2em">&#9632; {text(r.spec.label)}</span>'
        for i, r in enumerate(results)
    )
    return f"<p>{items} (trial 0; a cross marks a collision)</p>"


def _bounds(world: World) -> tuple[float, float, float, float]:
    """x_min, y_min, x_max, y_max (m) of everything static in a world, with a margin."""
    xs = [world.start.x, world.goal.x]
    ys = [world.start.y, world.goal.y]
    for w in world.walls:
        xs += [w.x_min, w.x_max]
        ys += [w.y_min, w.y_max]
    for o in world.obstacles:
        xs += [f[1] for f in o.keyframes]
        ys += [f[2] for f in o.keyframes]
    x0, y0, x1, y1 = min(xs) - 1, min(ys) - 1, max(xs) + 1, max(ys) + 1
    grow = max(0.0, (x1 - x0) / 2 - (y1 - y0)) / 2  # no flatter than 2 : 1
    return x0, y0 - grow, x1, y1 + grow


def _svg(world: World, px: int, body: str, bounds: tuple[float, float, float, float] | None = None) -> str:
    """An SVG ``px`` pixels wide of the world's walls, start and goal and ``body``, in world
    coordinates (y up), showing ``bounds`` (x_min, y_min, x_max, y_max m; default the whole world)."""
    x0, y0, x1, y1 = bounds or _bounds(world)
    w, h = x1 - x0, y1 - y0
    height = round(px * h / w)
    return (
        f'<svg width="{px}" height="{height}" viewBox="{x0:.2f} {-y1:.2f} {w:.2f} {h:.2f}" style="background:#fff;border:1px solid #dde3e8">'
        f'<g transform="scale(1,-1)">{_statics(world)}{body}</g></svg>'
    )


def _statics(world: World) -> str:
    walls = "".join(
        f'<rect x="{w.x_min:.2f}" y="{w.y_min:.2f}" width="{w.x_max - w.x_min:.2f}" height="{w.y_max - w.y_min:.2f}" fill="#556"/>'
        for w in world.walls
    )
    goal = f'<circle cx="{world.goal.x:.2f}" cy="{world.goal.y:.2f}" r="{world.goal_tolerance_m:.2f}" fill="none" stroke="#2a2" stroke-width="0.12"/>'
    start = f'<circle cx="{world.start.x:.2f}" cy="{world.start.y:.2f}" r="0.3" fill="#222"/>'
    return walls + goal + start


def _polyline(xy: np.ndarray, colour: str, width: float, opacity: float = 1.0) -> str:
    points = " ".join(f"{x:.2f},{y:.2f}" for x, y in xy)
    return f'<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="{width}" stroke-opacity="{opacity}"/>'


def _cross(x: float, y: float, colour: str) -> str:
    d = 0.5
    return f'<path d="M{x - d:.2f},{y - d:.2f}L{x + d:.2f},{y + d:.2f}M{x - d:.2f},{y + d:.2f}L{x + d:.2f},{y - d:.2f}" stroke="{colour}" stroke-width="0.2"/>'


def _path(keyframes: Sequence[tuple[float, float, float]], points: int) -> np.ndarray:
    """At most ``points`` (>= 2) of an obstacle's keyframe positions (M, 2) m, evenly chosen, ends kept."""
    xy = np.array(keyframes)[:, 1:]
    if len(xy) <= points:
        return xy
    return xy[np.unique(np.linspace(0, len(xy) - 1, points).round().astype(int))]


def _world_maps(results: Sequence[PlannerResults], worlds: WorldsFile) -> str:
    firsts = [{e.world_index: e for e in r.episodes if e.trial == 0} for r in results]
    maps = []
    for index, world in enumerate(worlds.worlds[:MAX_MAPS]):
        points = max(2, PATH_POINTS // max(1, len(world.obstacles)))
        body = "".join(
            _polyline(_path(o.keyframes, points), "#d62728", 0.06, 0.6)
            for o in world.obstacles
            if len(o.keyframes) > 1
        )
        body += "".join(
            f'<circle cx="{o.keyframes[0][1]:.2f}" cy="{o.keyframes[0][2]:.2f}" r="{o.radius:.2f}" fill="#d62728" fill-opacity="0.35"/>'
            for o in world.obstacles
        )
        for i, episodes in enumerate(firsts):
            episode = episodes.get(index)
            if episode is None:
                continue
            colour = COLOURS[i % len(COLOURS)]
            body += _polyline(episode.trajectory[::5, 1:3], colour, 0.15)
            if episode.outcome == "collision":
                body += _cross(float(episode.trajectory[-1, 1]), float(episode.trajectory[-1, 2]), colour)
        caption = f"{world.name} ({world.tier}, {len(world.obstacles)} obstacles)"
        maps.append(f"<figure>{_svg(world, MAP_PX, body)}<figcaption>{text(caption)}</figcaption></figure>")
    more = len(worlds.worlds) > MAX_MAPS
    note = paragraph(f"The first {MAX_MAPS} of {len(worlds.worlds)} worlds; worlds.json holds them all.")
    return f"<div {GRID}>{''.join(maps)}</div>" + (note if more else "")


def _footprint(pose: np.ndarray, length: float = JACKAL_LENGTH, width: float = JACKAL_WIDTH) -> str:
    x, y, yaw = pose
    return (
        f'<rect x="{-length / 2:.3f}" y="{-width / 2:.3f}" width="{length:.3f}" height="{width:.3f}" fill="#111"'
        f' transform="translate({x:.3f},{y:.3f}) rotate({np.degrees(yaw):.1f})"/>'
    )


def _film_strips(results: Sequence[PlannerResults], worlds: WorldsFile) -> str:
    strips = []
    for i, r in enumerate(results):
        colour = COLOURS[i % len(COLOURS)]
        for outcome in ("success", "collision"):
            episode = next((e for e in r.episodes if e.outcome == outcome), None)
            if episode is None:
                continue
            world = worlds.worlds[episode.world_index]
            tracks, radii = world.tracks(), world.radii()
            frames = []
            for t in np.linspace(0.0, episode.sim_time_s, FRAMES):
                k = int(np.searchsorted(episode.trajectory[:, 0], t, side="right")) - 1
                body = _polyline(episode.trajectory[: k + 1 : 2, 1:3], colour, 0.12) if k > 0 else ""
                pose = episode.trajectory[max(k, 0), 1:4]
                if len(tracks):
                    centres = tracks.positions(t + episode.start_offset_s)
                    seen = (np.abs(centres - pose[:2]) <= FRAME_M / 2 + radii[:, None]).all(axis=1)
                    body += "".join(
                        f'<circle cx="{c[0]:.2f}" cy="{c[1]:.2f}" r="{rad:.2f}" fill="#d62728"/>'
                        for c, rad in zip(centres[seen], radii[seen])
                    )
                body += _footprint(pose)
                view = (
                    pose[0] - FRAME_M / 2,
                    pose[1] - FRAME_M / 2,
                    pose[0] + FRAME_M / 2,
                    pose[1] + FRAME_M / 2,
                )
                frames.append(
                    f"<figure>{_svg(world, FRAME_PX, body, view)}<figcaption>t = {t:.1f} s</figcaption></figure>"
                )
            title = (
                f"{r.spec.label}: {world.name} trial {episode.trial}, {outcome} after {episode.time_s:.1f} s"
            )
            fields = ""
            if episode.failure is not None:
                fields = table(FAILURE_HEADER, [_failure_cells(episode.failure)])
            strips.append(
                f'<h3 id="{_strip_anchor(i, episode)}">{text(title)}</h3><div {GRID}>{"".join(frames)}</div>{fields}'
            )
    return "".join(strips) or paragraph("No episodes to show.")
