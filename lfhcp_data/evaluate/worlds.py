"""The worlds file: what a closed-loop evaluation runs in, as data (``lfhcp-worlds/1``).

A JSON document ``{"format": "lfhcp-worlds/1", "source": ..., "worlds": [...]}``; each world
has a name and a tier (a free label, e.g. ``easy``), the robot's start pose and goal, the
protocol's numbers (goal tolerance, timeout, the distance that starts the clock, the optimal path
length of the BARN score), walls as axis-aligned boxes and obstacles as circles moving through
keyframes ``[t, x, y]`` that loop (``lfhcp_data.kernels.sim.keyframes``). Defaults are
DynaBARN's protocol (docs/method.md section 11; ``Daffan/the-barn-challenge`` ``run.py``: start
(11, 0) facing -x, goal 20 m ahead, success within 1 m, 100 s counted from the moment the robot
has moved 0.1 m). Any file in this format can be evaluated, and every evaluation writes the worlds
it ran beside its results, so a result can be replayed. The JSON Schema is
``WorldsFile.model_json_schema()``.

Every size is bounded, generously (DynaBARN's 60 released worlds take 0.27 MB, 24 obstacles and
16 keyframes at most), so that no file can make an evaluation take unbounded memory or time: the file
(MAX_WORLDS_BYTES, checked before it is read), worlds per file, obstacles and walls per world,
keyframes per obstacle, the lengths of names, and every coordinate (MAX_COORDINATE_M). The file is
read only when it is a regular file, never through a symbolic link, a device or a pipe.
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
import warnings
from itertools import pairwise
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from lfhcp_data.config.base import StrictModel
from lfhcp_data.errors import InputError, InputWarning
from lfhcp_data.kernels.sim.keyframes import Tracks, make_tracks

WORLDS_FORMAT: Literal["lfhcp-worlds/1"] = "lfhcp-worlds/1"

MAX_WORLDS_BYTES = (
    16 * 2**20
)  # 80 times DynaBARN's 60 worlds; parsing one of dense keyframes peaks near 0.5 GB
MAX_WORLDS = 10_000
MAX_OBSTACLES = 1_000  # per world; DynaBARN: 24
MAX_WALLS = 1_000  # per world; DynaBARN: 3
MAX_KEYFRAMES = 10_000  # per obstacle; DynaBARN: 16
MAX_COORDINATE_M = 10_000.0  # m from the origin along x or y; DynaBARN's arena: 10
MAX_YAW = 10.0  # rad either way: any wrapping of a heading, but not degrees
MAX_LOOP_S = 1e6
MAX_NAME = 200  # characters of a world's name or tier
MAX_SOURCE = 1_000  # characters of a file's source
MAX_LISTED_ERRORS = 50  # validation problems one error names; the rest are counted
MAX_LISTED_WORLDS = 5  # worlds a warning names; the rest are counted

Coordinate = Annotated[
    float,
    Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, description=f"m, within +-{MAX_COORDINATE_M:g}."),
]
KeyframeTime = Annotated[float, Field(ge=0, le=MAX_LOOP_S)]
Keyframe = Annotated[tuple[KeyframeTime, Coordinate, Coordinate], Field(strict=False)]
"""[t (s), x (m), y (m)]; not strict, so a JSON array fills it."""


class Pose(StrictModel):
    """A robot pose in the world frame."""

    x: Coordinate = Field(description="x (m).")
    y: Coordinate = Field(description="y (m).")
    yaw: float = Field(
        0.0,
        ge=-MAX_YAW,
        le=MAX_YAW,
        description=f"Heading, counter-clockwise from +x (rad, within +-{MAX_YAW:g}).",
    )


class Point(StrictModel):
    """A point in the world frame."""

    x: Coordinate = Field(description="x (m).")
    y: Coordinate = Field(description="y (m).")


class Wall(StrictModel):
    """An axis-aligned solid box (DynaBARN's walls are 0.5 m thick boxes; base_boilerplate.world)."""

    x_min: Coordinate = Field(description="Left edge (m).")
    y_min: Coordinate = Field(description="Bottom edge (m).")
    x_max: Coordinate = Field(description="Right edge (m).")
    y_max: Coordinate = Field(description="Top edge (m).")

    @model_validator(mode="after")
    def _positive_size(self) -> Wall:
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError("a wall needs x_min < x_max and y_min < y_max")
        return self


class Obstacle(StrictModel):
    """A cylinder moving through keyframes, repeating every ``loop_s`` seconds: linearly in time, or
    as Gazebo plays a looping PoseAnimation (``lfhcp_data.kernels.sim.keyframes``)."""

    radius: float = Field(
        0.5, gt=0, le=100, description="Radius (m); DynaBARN's cylinders: 0.5 (create_plugin_polynomial.py)."
    )
    loop_s: float = Field(
        gt=0,
        le=MAX_LOOP_S,
        description="Loop duration (s), at least the last keyframe time; equal to it, the obstacle jumps back to its first keyframe (a looping Gazebo animation), longer, it returns there linearly.",
    )
    interpolation: Literal["linear", "gazebo"] = Field(
        "linear",
        description="How the obstacle moves between keyframes. linear: at the speed each segment's timing implies, "
        "back to the first keyframe over what is left of the loop. gazebo: as a looping Gazebo 9 PoseAnimation "
        "(DynaBARN's obstacles): a Catmull-Rom cubic Hermite spline in the keyframe index, which overshoots and "
        "ignores the segments' timing, holding the last keyframe until the loop ends, then jumping to the first.",
    )
    keyframes: list[Keyframe] = Field(
        min_length=1,
        max_length=MAX_KEYFRAMES,
        description=f"Keyframes [t (s), x (m), y (m)], the first at t = 0, times strictly increasing, x and y within +-{MAX_COORDINATE_M:g} m; at most {MAX_KEYFRAMES:,}. One keyframe: a static obstacle.",
    )

    @field_validator("keyframes")
    @classmethod
    def _timed(cls, frames: list[Keyframe]) -> list[Keyframe]:
        if frames[0][0] != 0:
            raise ValueError(f"the first keyframe must be at t = 0, got t = {frames[0][0]}")
        for a, b in pairwise(frames):
            if not b[0] > a[0]:
                raise ValueError(f"keyframe times must increase strictly, got {a[0]} then {b[0]}")
        return frames

    @model_validator(mode="after")
    def _loop_covers_keyframes(self) -> Obstacle:
        if self.keyframes[-1][0] > self.loop_s:
            raise ValueError(
                f"loop_s ({self.loop_s}) is shorter than the last keyframe time ({self.keyframes[-1][0]})"
            )
        return self


class World(StrictModel):
    """One world: robot start and goal, the protocol's numbers, walls and moving obstacles."""

    name: str = Field(
        min_length=1, max_length=MAX_NAME, description="A name unique in its file (e.g. world_0)."
    )
    tier: str = Field(
        "default",
        min_length=1,
        max_length=MAX_NAME,
        description="Difficulty label results are grouped by (paper Table III: easy, medium, hard).",
    )
    start: Pose = Field(
        Pose(x=11.0, y=0.0, yaw=math.pi),
        description="Robot start pose; DynaBARN: (11, 0) facing -x (the-barn-challenge run.py INIT_POSITION [11, 0, 3.14]). "
        "The robot's footprint there must not touch a wall, nor an obstacle at every instant of its loop (that is, at "
        "every keyframe): such a world is refused, since any planner would collide at once. An obstacle that only "
        "passes through the start is kept clear of it by the trials' start times.",
    )
    goal: Point = Field(
        Point(x=-9.0, y=0.0),
        description="Goal; DynaBARN: 20 m ahead of the start, (-9, 0) (run.py GOAL_POSITION [-20, 0] relative).",
    )
    goal_tolerance_m: float = Field(
        1.0,
        gt=0,
        le=100,
        description="Success when the robot's centre is this close to the goal (m; run.py: 1).",
    )
    timeout_s: float = Field(
        100.0, gt=0, le=10_000, description="Timeout counted from the clock start (s; run.py: 100)."
    )
    start_distance_m: float = Field(
        0.1,
        ge=0,
        le=10,
        description="The clock starts once the robot is this far from its start (m; run.py: 0.1).",
    )
    path_length_m: float | None = Field(
        None,
        gt=0,
        le=1e6,
        description="Optimal path length of the BARN score, T_opt = path length / 2 m/s (m); default the straight start-goal distance (20 m in DynaBARN).",
    )
    walls: list[Wall] = Field(
        default_factory=list,
        max_length=MAX_WALLS,
        description=f"Solid axis-aligned boxes; at most {MAX_WALLS:,}.",
    )
    obstacles: list[Obstacle] = Field(
        default_factory=list,
        max_length=MAX_OBSTACLES,
        description=f"Moving (or static) cylinders; at most {MAX_OBSTACLES:,}.",
    )

    def optimal_path_m(self) -> float:
        """The path length of the BARN score's optimal time (m)."""
        if self.path_length_m is not None:
            return self.path_length_m
        return math.hypot(self.goal.x - self.start.x, self.goal.y - self.start.y)

    def tracks(self) -> Tracks:
        """The obstacles' keyframe tracks (K obstacles)."""
        return make_tracks(
            [np.array(o.keyframes) for o in self.obstacles],
            [o.loop_s for o in self.obstacles],
            [o.interpolation == "gazebo" for o in self.obstacles],
        )

    def radii(self) -> np.ndarray:
        """Obstacle radii (K,) m."""
        return np.array([o.radius for o in self.obstacles], dtype=np.float64)

    def wall_boxes(self) -> np.ndarray:
        """Walls (W, 4) m: x_min, y_min, x_max, y_max."""
        return np.array([[w.x_min, w.y_min, w.x_max, w.y_max] for w in self.walls], dtype=np.float64).reshape(
            -1, 4
        )


class WorldsFile(StrictModel):
    """A set of worlds to evaluate in (the format an evaluation reads and writes beside its results);
    as a file, at most MAX_WORLDS_BYTES (16 MiB)."""

    format: Literal["lfhcp-worlds/1"] = Field(WORLDS_FORMAT, description="Format name and major version.")
    source: str = Field(
        "",
        max_length=MAX_SOURCE,
        description="Where the worlds come from (generator and seed, or a conversion).",
    )
    worlds: list[World] = Field(
        min_length=1,
        max_length=MAX_WORLDS,
        description=f"The worlds, in evaluation order; at most {MAX_WORLDS:,}.",
    )

    @field_validator("worlds")
    @classmethod
    def _unique_names(cls, worlds: list[World]) -> list[World]:
        seen: set[str] = set()
        for w in worlds:
            if w.name in seen:
                raise ValueError(f"world name {w.name!r} appears twice; names must be unique")
            seen.add(w.name)
        return worlds


def field_path(location: tuple[int | str, ...]) -> str:
    """A pydantic error location as a readable path: ``worlds[3].obstacles[0].keyframes``."""
    out = ""
    for part in location:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "file"


def parse_worlds(text: str, file: str) -> WorldsFile:
    """The worlds of a JSON document, or an InputError naming ``file`` and the offending field."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            file,
            "file",
            f"not JSON ({exc.msg} at line {exc.lineno} column {exc.colno})",
            "write the worlds as a JSON document in the lfhcp-worlds/1 format",
        ) from None
    except (RecursionError, ValueError) as exc:  # nesting too deep; an integer of thousands of digits
        problem = "nested too deeply" if isinstance(exc, RecursionError) else str(exc).split(";")[0]
        raise InputError(
            file,
            "file",
            f"JSON this reader cannot take ({problem})",
            "write the worlds as a JSON document in the lfhcp-worlds/1 format",
        ) from None
    if not isinstance(data, dict):
        raise InputError(
            file,
            "file",
            "the document is not a JSON object",
            'write {"format": "lfhcp-worlds/1", "worlds": [...]}',
        )
    if data.get("format") != WORLDS_FORMAT:
        found = repr(data.get("format"))
        raise InputError(
            file,
            "format",
            f"unknown worlds format {found[:80]}{'...' if len(found) > 80 else ''}",
            f'set "format": "{WORLDS_FORMAT}"',
        )
    try:
        worlds = WorldsFile.model_validate(data)
    except ValidationError as exc:
        raise validation_error(exc, file) from None
    warn_defaulted(data["worlds"], file)
    return worlds


def validation_error(exc: ValidationError, file: str) -> InputError:
    """Every problem of a worlds document that does not validate, as one InputError: its field is
    the first problem's path, its problem names each one's path (up to MAX_LISTED_ERRORS), so a file
    is corrected in one pass."""
    errors = exc.errors(include_url=False, include_input=False)
    paths = [field_path(tuple(e["loc"])) for e in errors]
    problem = errors[0]["msg"]
    if len(errors) > 1:
        listed = [f"{p}: {e['msg']}" for p, e in zip(paths[1:MAX_LISTED_ERRORS], errors[1:])]
        unlisted = len(errors) - 1 - len(listed)
        problem += f"; and {len(errors) - 1} more: " + "; ".join(listed)
        problem += f"; ... ({unlisted} more not listed)" if unlisted else ""
    fix = "correct that field" if len(errors) == 1 else f"correct those {len(errors)} fields"
    return InputError(file, paths[0], problem, fix + " (see the worlds JSON Schema)")


def warn_defaulted(raw_worlds: list[object], file: str) -> None:
    """Warn (InputWarning, one line naming ``file`` and each ``worlds[i]``) when worlds give no start
    or no goal: they get DynaBARN's, and a world given by its name alone is an empty arena, not the
    DynaBARN world of that name."""
    bare = {
        i: w for i, w in enumerate(raw_worlds) if isinstance(w, dict) and not {"start", "goal"} <= w.keys()
    }
    if not bare:
        return
    wall_less = all("walls" not in w for w in bare.values())
    shown = ", ".join(f"worlds[{i}]" for i in list(bare)[:MAX_LISTED_WORLDS]) + (
        f", ... ({len(bare)} of {len(raw_worlds)} worlds)" if len(bare) > MAX_LISTED_WORLDS else ""
    )
    warnings.warn(
        f"{file}: {shown} give no start or no goal, so they get "
        f"DynaBARN's: start (11, 0) facing -x, goal (-9, 0)"
        + (", and they have no walls" if wall_less else "")
        + ". Give each world its start, goal and walls, or import DynaBARN's worlds "
        "(lfhcp-data worlds import-dynabarn)",
        InputWarning,
        stacklevel=2,
    )


def read_worlds(path: Path) -> WorldsFile:
    """The worlds file at ``path`` (see :func:`parse_worlds`): a regular file of at most
    MAX_WORLDS_BYTES, opened without following a symbolic link or waiting on a pipe, its size
    checked before anything is read."""
    label = str(path)
    fix = "give the path of a plain worlds JSON file (not a link, a device or a pipe)"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as exc:
        problem = "is a symbolic link" if exc.errno == errno.ELOOP else f"cannot be read ({exc.strerror})"
        raise InputError(label, "file", problem, fix) from None
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputError(label, "file", "is not a regular file (a folder, device, pipe or socket)", fix)
        data = f.read(MAX_WORLDS_BYTES + 1) if info.st_size <= MAX_WORLDS_BYTES else b""
    if info.st_size > MAX_WORLDS_BYTES or len(data) > MAX_WORLDS_BYTES:
        raise InputError(
            label,
            "file",
            f"{max(info.st_size, len(data)):,} bytes, more than the {MAX_WORLDS_BYTES:,} a worlds file may hold",
            "split the worlds over several files, or give the obstacles fewer keyframes",
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(label, "file", f"not UTF-8 text ({exc.reason} at byte {exc.start})", fix) from None
    return parse_worlds(text, label)


def worlds_json(worlds: WorldsFile) -> str:
    """The worlds as the JSON text an evaluation writes (stable: the same worlds give the same bytes;
    serialised without a copy of the worlds as Python objects)."""
    return worlds.model_dump_json() + "\n"
