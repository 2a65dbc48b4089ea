"""DynaBARN's worlds as a worlds file: its ``.world`` files (SDF, read leniently) and its obstacles' keyframes.

A DynaBARN world (``aninair1905/DynaBARN`` ``create_plugin_polynomial.py:222-241``, the 60 released
ones in ``Daffan/the-barn-challenge`` ``jackal_helper/worlds/DynaBARN``) is the arena of
``base_boilerplate.world`` (three static box walls) with cylinder models of radius 0.5 m, each
moved by a model plugin ``<plugin name='obs_N' filename='libobs_N.so'/>``
(``create_plugin_polynomial.py:87-145``). The plugin plays a looping Gazebo ``PoseAnimation(name,
length, loop)`` through keyframes ``[t, x, y]`` (``create_plugin_polynomial.py:8-59``: the C++
source it writes, ``obs_N.cc``). Keyframes are world positions: the model's own ``<pose>`` is
replaced by the animation (docs/method.md section 11), so it is ignored here.

What is read from a ``.world`` file (:func:`parse_world`): every ``<model>`` of the ``<world>``,
its ``<link>``\\ s and their ``<collision>`` geometry (the visuals are not read). A box of a model
without a plugin is a wall (axis-aligned: its yaw a multiple of 90 degrees); a cylinder is an
obstacle, moving through its plugin's keyframes when the model has a plugin, else static at its
pose. Everything else is skipped and counted: ``<include>`` (ground plane, sun), ``<light>``,
``<physics>``, other geometry, boxes turned off the axes or moved by a plugin, tilted cylinders.
The files are not strict XML: ``<pose frame=>`` (an attribute without a value) and stray
backslashes between elements occur (``base_boilerplate.world:12``), and are repaired (counted)
before parsing.

Keyframes (:func:`read_keyframes`), keyed by the name a ``.world`` file's plugin gives:

- JSON: ``[{"name": "obs_3", "length": 31.2, "loop": true, "keyframes": [[0, -10, 4.5], ...]}, ...]``;
- CSV: a header ``name,length,loop,t,x,y`` and one row per keyframe, in time order per name;
- a folder of the plugin sources DynaBARN's generator writes (``obs_N.cc``), or of the compiled
  plugins the-barn-challenge ships (``jackal_helper/plugins/easylibobs_N.so``,
  :mod:`lfhcp_data.evaluate.plugin_binary`); each is keyed by its file name without the suffix.

A plugin ``filename='libobs_3.so'`` is looked up as ``libobs_3``, then ``obs_3`` (the generator's
source of ``libobs_3.so`` is ``obs_3.cc``), then by the plugin's ``name``. Each world is
``world_N`` of ``world_N.world``, its tier the ``--tiers`` range holding N; the robot starts at
(11, 0) facing -x and drives to (-9, 0) (``Daffan/the-barn-challenge`` ``run.py:48-51``:
``INIT_POSITION = [11, 0, 3.14]``, ``GOAL_POSITION = [-20, 0]`` relative to the start; the yaw is
written as pi). Obstacles are played as Gazebo plays them (``interpolation: gazebo``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import stat
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from lfhcp_data.errors import InputError, InputWarning
from lfhcp_data.evaluate.plugin_binary import read_plugin_binary
from lfhcp_data.evaluate.worlds import (
    MAX_SOURCE,
    WorldsFile,
    field_path,
    parse_worlds,
    validation_error,
    worlds_json,
)
from lfhcp_data.store.atomic import write_text

#: The released worlds' tiers by world index (docs/method.md section 11).
DEFAULT_TIERS = "easy=0-19,medium=20-39,hard=40-59"
#: The robot's start (x, y, yaw) and goal (x, y): the-barn-challenge run.py:50-51 (yaw 3.14 there).
DYNABARN_START = (11.0, 0.0, math.pi)
DYNABARN_GOAL = (-9.0, 0.0)
#: The largest input file read (a released .world is 35 kB, a plugin 185 kB).
MAX_INPUT_BYTES = 16 * 2**20
WORLD_FILE = re.compile(r"world_(\d{1,6})\.world")
CSV_HEADER = ["name", "length", "loop", "t", "x", "y"]
#: A quarter turn's tolerance (rad) for a wall's yaw, and the largest roll or pitch taken as none.
ANGLE_TOLERANCE = 1e-6

_TAG = re.compile(r"<[^<>]*>")
_VALUELESS = re.compile(r"\s+[\w.:-]+=(?=\s|/?>)")  # frame= with no value, inside a tag
_STRAY_BACKSLASH = re.compile(r"\\(?=[^<>]*<)")  # a backslash in the text between two elements
_NUMBER = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
_CC_ANIMATION = re.compile(
    r"PoseAnimation\s*\(\s*\"([^\"]*)\"\s*,\s*" + _NUMBER + r"\s*,\s*(true|false)\s*\)"
)
_CC_KEYFRAME = re.compile(
    r"CreateKeyFrame\s*\(\s*" + _NUMBER + r"\s*\)\s*;\s*key\s*->\s*Translation\s*\(\s*"
    r"ignition::math::Vector3d\s*\(\s*" + _NUMBER + r"\s*,\s*" + _NUMBER + r"\s*,\s*" + _NUMBER + r"\s*\)"
)


@dataclass(frozen=True)
class Animation:
    """One obstacle's looping PoseAnimation: its name, length (s), whether it loops, its keyframes
    (M, 3) [t (s), x (m), y (m)], and where it was read, for errors: the file, the field its own
    fields are under (``[3]`` in a JSON array, empty for a plugin) and the CSV row it starts at."""

    name: str
    length: float
    loop: bool
    keyframes: tuple[tuple[float, float, float], ...]
    file: str
    where: str = ""
    row: int | None = None

    def field(self, name: str) -> str:
        """The field ``name`` of this animation as an error names it."""
        return f"{self.where}.{name}" if self.where else name


@dataclass(frozen=True)
class Cylinder:
    """An obstacle of a .world file: its model, radius (m), and either the plugin names its
    keyframes may be found under (moving; ``offset`` (x, y) m of the collision in the model) or its
    position (x, y) m (static)."""

    model: str
    radius: float
    plugins: tuple[str, ...]
    offset: tuple[float, float] = (0.0, 0.0)
    position: tuple[float, float] | None = None


@dataclass
class ParsedWorld:
    """What a .world file holds for the worlds format: walls (x_min, y_min, x_max, y_max) m,
    cylinders, and the count of each kind of thing skipped or repaired."""

    walls: list[tuple[float, float, float, float]] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    skipped: Counter[str] = field(default_factory=Counter)
    repaired: Counter[str] = field(default_factory=Counter)


# --- tiers ---------------------------------------------------------------------------------------


def parse_tiers(text: str) -> list[tuple[str, int, int]]:
    """``easy=0-19,medium=20-39,hard=40-59`` as (tier, first, last) world indices, both ends included;
    ``NAME=N`` is one index. Ranges must not overlap."""
    fix = f"write --tiers NAME=FIRST-LAST,... e.g. {DEFAULT_TIERS}"
    tiers: list[tuple[str, int, int]] = []
    for item in text.split(","):
        match = re.fullmatch(r"\s*([^=,\s][^=,]*?)\s*=\s*(\d{1,6})\s*(?:-\s*(\d{1,6})\s*)?", item)
        if match is None:
            raise InputError("--tiers", item.strip() or "(empty)", "not NAME=FIRST-LAST", fix)
        name, first = match.group(1), int(match.group(2))
        last = int(match.group(3)) if match.group(3) is not None else first
        if last < first:
            raise InputError("--tiers", item.strip(), f"the range {first}-{last} runs backwards", fix)
        for other, a, b in tiers:
            if first <= b and a <= last:
                raise InputError(
                    "--tiers", item.strip(), f"overlaps {other}={a}-{b}", "give each world index one tier"
                )
        tiers.append((name, first, last))
    return tiers


def tier_of(index: int, tiers: list[tuple[str, int, int]], file: str) -> str:
    """The tier whose range holds world ``index`` (of ``file``)."""
    for name, first, last in tiers:
        if first <= index <= last:
            return name
    ranges = ",".join(f"{n}={a}-{b}" for n, a, b in tiers)
    raise InputError(file, "world index", f"{index} is in no tier of --tiers {ranges}", "extend --tiers")


# --- .world files --------------------------------------------------------------------------------


def repair_sdf(text: str) -> tuple[str, Counter[str]]:
    """The SDF text with the quirks of DynaBARN's files repaired (attributes without a value
    dropped, backslashes between elements removed), and the count of each repair."""
    repaired: Counter[str] = Counter()

    def fix_tag(match: re.Match[str]) -> str:
        tag, n = _VALUELESS.subn("", match.group(0))
        repaired["attributes without a value (<pose frame=>), dropped"] += n
        return tag

    text = _TAG.sub(fix_tag, text)
    text, n = _STRAY_BACKSLASH.subn("", text)
    repaired["stray backslashes between elements, removed"] += n
    return text, +repaired


def parse_world(text: str, file: str) -> ParsedWorld:
    """The walls and cylinders of one .world file (see the module notes), or an InputError naming
    ``file`` and the element."""
    if re.search(r"<!(DOCTYPE|ENTITY)", text):
        raise InputError(file, "file", "declares a DOCTYPE or entities", "give a plain SDF .world file")
    fixed, repaired = repair_sdf(text)
    try:
        root = ET.fromstring(fixed)
    except ET.ParseError as exc:
        line, column = exc.position
        raise InputError(
            file,
            f"line {line} column {column + 1}",
            f"not SDF this reader can repair ({str(exc).split(':')[0]})",
            "give a .world file as Gazebo reads it",
        ) from None
    world = root if root.tag == "world" else root.find("world")
    if world is None:
        raise InputError(file, f"<{root.tag}>", "holds no <world>", "give a Gazebo .world file (SDF)")
    parsed = ParsedWorld(repaired=repaired)
    for element in world:
        if element.tag == "model":
            _read_model(element, (0.0, 0.0, 0.0), file, parsed)
        elif element.tag == "include":
            parsed.skipped[f"<include> {(element.findtext('uri') or '').strip() or '(no uri)'}"] += 1
        else:
            parsed.skipped[f"<{element.tag}>"] += 1
    return parsed


def _pose(element: ET.Element, file: str, where: str) -> tuple[float, float, float]:
    """The (x, y, yaw) of an element's ``<pose>`` (zero without one); roll and pitch must be zero."""
    text = element.findtext("pose")
    if text is None or not text.strip():
        return (0.0, 0.0, 0.0)
    values = _numbers(text, 6, file, f"{where} <pose>")
    if abs(values[3]) > ANGLE_TOLERANCE or abs(values[4]) > ANGLE_TOLERANCE:
        raise _Tilted
    return (values[0], values[1], values[5])


class _Tilted(Exception):
    """A pose with roll or pitch: not a shape of the plane."""


def _numbers(text: str, count: int, file: str, where: str) -> list[float]:
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise InputError(file, where, f"{text.strip()[:60]!r} is not {count} numbers", "correct that element")
    return values


def _compose(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """Pose b given in the frame of pose a, in a's parent frame (x, y, yaw)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


def _read_model(model: ET.Element, parent: tuple[float, float, float], file: str, out: ParsedWorld) -> None:
    name = model.get("name", "(unnamed)")
    where = f"<model name={name!r}>"
    try:
        pose = _compose(parent, _pose(model, file, where))
    except _Tilted:
        out.skipped["tilted models"] += 1
        return
    plugins = tuple(
        dict.fromkeys(
            key
            for p in model.findall("plugin")
            for key in _plugin_keys(p.get("filename", ""), p.get("name", ""))
        )
    )
    shapes = 0
    for link in model.findall("link"):
        for collision in link.findall("collision"):
            shapes += 1
            _read_collision(model, link, collision, pose, plugins, file, out)
    for nested in model.findall("model"):
        shapes += 1
        _read_model(nested, pose, file, out)
    if not shapes:
        out.skipped["models without a collision"] += 1


def _plugin_keys(filename: str, name: str) -> list[str]:
    """Where a plugin's keyframes may be found: its file name without folder and ``.so``, that
    without a leading ``lib``, and its name."""
    stem = re.sub(r"\.so$", "", filename.rsplit("/", 1)[-1])
    keys = [stem, stem[3:] if stem.startswith("lib") else "", name]
    return [k for k in keys if k]


def _read_collision(
    model: ET.Element,
    link: ET.Element,
    collision: ET.Element,
    pose: tuple[float, float, float],
    plugins: tuple[str, ...],
    file: str,
    out: ParsedWorld,
) -> None:
    name = model.get("name", "(unnamed)")
    where = f"<model name={name!r}> <collision>"
    try:
        local = _compose(_pose(link, file, where), _pose(collision, file, where))
    except _Tilted:
        out.skipped["tilted links or collisions"] += 1
        return
    geometry = collision.find("geometry")
    shape = geometry[0] if geometry is not None and len(geometry) else None
    if shape is None:
        out.skipped["collisions without geometry"] += 1
    elif shape.tag == "cylinder":
        radius = _numbers(shape.findtext("radius") or "", 1, file, f"{where} <radius>")[0]
        if plugins:
            out.cylinders.append(Cylinder(name, radius, plugins, offset=(local[0], local[1])))
        else:
            x, y, _ = _compose(pose, local)
            out.cylinders.append(Cylinder(name, radius, (), position=(x, y)))
    elif shape.tag == "box":
        if plugins:
            out.skipped["boxes moved by a plugin"] += 1
            return
        sx, sy, _ = _numbers(shape.findtext("size") or "", 3, file, f"{where} <size>")
        x, y, yaw = _compose(pose, local)
        quarter = yaw / (math.pi / 2)
        if abs(quarter - round(quarter)) > ANGLE_TOLERANCE:
            out.skipped["boxes turned off the axes"] += 1
            return
        if round(quarter) % 2:
            sx, sy = sy, sx
        out.walls.append((x - sx / 2, y - sy / 2, x + sx / 2, y + sy / 2))
    else:
        out.skipped[f"{shape.tag} geometry"] += 1


# --- keyframes -----------------------------------------------------------------------------------


def parse_keyframes_json(text: str, file: str) -> dict[str, Animation]:
    """Animations from JSON: ``[{"name", "length", "loop", "keyframes": [[t, x, y], ...]}, ...]``."""
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        problem = (
            f"not JSON ({exc.msg} at line {exc.lineno})"
            if isinstance(exc, json.JSONDecodeError)
            else "JSON this reader cannot take"
        )
        raise InputError(file, "file", problem, _JSON_FIX) from None
    if not isinstance(data, list):
        raise InputError(file, "file", "the document is not a JSON array", _JSON_FIX)
    found: dict[str, Animation] = {}
    for i, item in enumerate(data):
        if not isinstance(item, dict):
            raise InputError(file, f"[{i}]", "not a JSON object", _JSON_FIX)
        unknown = sorted(set(item) - {"name", "length", "loop", "keyframes"})
        if unknown:
            raise InputError(file, f"[{i}].{unknown[0]}", "not a field of an animation", _JSON_FIX)
        for key, kind in (("name", str), ("length", int | float), ("loop", bool), ("keyframes", list)):
            value = item.get(key)
            if not isinstance(value, kind) or (key == "length" and isinstance(value, bool)):
                raise InputError(file, f"[{i}].{key}", "missing, or not " + _KIND_WORDS[key], _JSON_FIX)
        frames = []
        for j, frame in enumerate(item["keyframes"]):
            if not (
                isinstance(frame, list)
                and len(frame) == 3
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in frame)
            ):
                raise InputError(file, f"[{i}].keyframes[{j}]", "not [t, x, y] (three numbers)", _JSON_FIX)
            frames.append((float(frame[0]), float(frame[1]), float(frame[2])))
        _add(
            found, Animation(item["name"], float(item["length"]), item["loop"], tuple(frames), file, f"[{i}]")
        )
    return found


_JSON_FIX = 'write [{"name": "obs_3", "length": 31.2, "loop": true, "keyframes": [[0, -10, 4.5], ...]}, ...]'
_KIND_WORDS = {"name": "text", "length": "a number (s)", "loop": "true or false", "keyframes": "an array"}


def parse_keyframes_csv(text: str, file: str) -> dict[str, Animation]:
    """Animations from CSV: header ``name,length,loop,t,x,y``, one row per keyframe, each name's
    rows in time order (they need not be adjacent); ``loop`` is true/false (or 1/0)."""
    fix = "write a header name,length,loop,t,x,y and one row per keyframe, e.g. obs_3,31.2,true,0,-10,4.5"
    rows = csv.reader(io.StringIO(text))
    header = [h.strip() for h in next(rows, [])]
    if header != CSV_HEADER:
        raise InputError(file, "header", f"is {','.join(header)[:80]!r}", fix)
    grouped: dict[str, tuple[float, bool, list[tuple[float, float, float]], int]] = {}
    for row_number, row in enumerate(rows, start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(CSV_HEADER):
            raise InputError(file, "row", f"has {len(row)} values, not 6", fix, row=row_number)
        name = row[0].strip()
        if not name:
            raise InputError(file, "name", "is empty", fix, row=row_number)
        length, t, x, y = (_csv_number(row[k], CSV_HEADER[k], file, row_number, fix) for k in (1, 3, 4, 5))
        loop = {"true": True, "1": True, "false": False, "0": False}.get(row[2].strip().lower())
        if loop is None:
            raise InputError(
                file, "loop", f"{row[2].strip()[:20]!r} is not true or false", fix, row=row_number
            )
        first = grouped.setdefault(name, (length, loop, [], row_number))
        if (first[0], first[1]) != (length, loop):
            raise InputError(
                file,
                "length" if first[0] != length else "loop",
                f"differs from row {first[3]} of the same animation {name!r}",
                "give each row of an animation the same length and loop",
                row=row_number,
            )
        first[2].append((t, x, y))
    found: dict[str, Animation] = {}
    for name, (length, loop, frames, row_number) in grouped.items():
        _add(found, Animation(name, length, loop, tuple(frames), file, row=row_number))
    return found


def _csv_number(cell: str, column: str, file: str, row: int, fix: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InputError(file, column, f"{cell.strip()[:20]!r} is not a number", fix, row=row)
    return value


def parse_plugin_source(text: str, file: str) -> Animation:
    """The animation of a plugin source DynaBARN's generator writes (``obs_N.cc``,
    ``create_plugin_polynomial.py:8-59``): ``new gazebo::common::PoseAnimation("obs_N", LENGTH,
    true)``, then per keyframe ``anim->CreateKeyFrame(T)`` and ``key->Translation(
    ignition::math::Vector3d(X, Y, 0))``."""
    code = re.sub(r"//[^\n]*", "", text)
    heads = _CC_ANIMATION.findall(code)
    if len(heads) != 1:
        raise InputError(
            file,
            "PoseAnimation",
            f'{len(heads)} PoseAnimation("name", length, loop) constructors, not one',
            "give the plugin source DynaBARN's create_plugin_polynomial.py writes",
        )
    name, length, loop = heads[0]
    frames = tuple((float(t), float(x), float(y)) for t, x, y, _ in _CC_KEYFRAME.findall(code))
    if len(frames) != code.count("CreateKeyFrame"):
        raise InputError(
            file,
            "CreateKeyFrame",
            f"{code.count('CreateKeyFrame')} keyframes, of which {len(frames)} are followed by "
            "key->Translation(ignition::math::Vector3d(x, y, z))",
            "give the plugin source DynaBARN's create_plugin_polynomial.py writes",
        )
    return Animation(name, float(length), loop == "true", frames, file)


def _add(found: dict[str, Animation], animation: Animation) -> None:
    if animation.name in found:
        raise InputError(
            animation.file,
            animation.field("name"),
            f"{animation.name!r} appears twice",
            "name each animation once",
            row=animation.row,
        )
    found[animation.name] = animation


def read_keyframes(path: Path) -> dict[str, Animation]:
    """Every animation of a keyframes JSON (``.json``) or CSV (``.csv``) file, or of a folder of
    plugin sources (``*.cc``) and compiled plugins (``*.so``), each keyed by its file name less the
    suffix; an InputError naming the file and field for anything that does not read."""
    label = str(path)
    if path.is_dir():
        found: dict[str, Animation] = {}
        plugins = sorted(p for p in path.iterdir() if p.suffix in (".cc", ".so"))
        if not plugins:
            raise InputError(label, "folder", "holds no plugin (*.cc or *.so)", _KEYFRAMES_FIX)
        for plugin in plugins:
            if plugin.stem in found:
                continue  # obs_3.cc and obs_3.so: the same plugin
            if plugin.suffix == ".cc":
                source = parse_plugin_source(_read_text(plugin), str(plugin))
                length, loop, frames = source.length, source.loop, source.keyframes
            else:
                binary = read_plugin_binary(_read_bytes(plugin), str(plugin))
                length, loop, frames = binary.length, binary.loop, binary.keyframes
            found[plugin.stem] = Animation(plugin.stem, length, loop, frames, str(plugin))
        return found
    if path.suffix.lower() == ".json":
        return parse_keyframes_json(_read_text(path), label)
    if path.suffix.lower() == ".csv":
        return parse_keyframes_csv(_read_text(path), label)
    raise InputError(label, "file", "is neither .json, .csv nor a folder of plugins", _KEYFRAMES_FIX)


_KEYFRAMES_FIX = "give a keyframes .json or .csv file, or a folder of plugin sources (.cc) or plugins (.so)"


def _read_bytes(path: Path) -> bytes:
    """A regular file of at most MAX_INPUT_BYTES, not through a link."""
    label = str(path)
    try:
        info = os.lstat(path)
    except OSError as exc:
        raise InputError(label, "file", f"cannot be read ({exc.strerror})", "give an existing file") from None
    if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_INPUT_BYTES:
        problem = "is not a regular file" if not stat.S_ISREG(info.st_mode) else f"{info.st_size:,} bytes"
        raise InputError(label, "file", problem, f"give a plain file of at most {MAX_INPUT_BYTES:,} bytes")
    return path.read_bytes()


def _read_text(path: Path) -> str:
    try:
        return _read_bytes(path).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            str(path), "file", f"not UTF-8 text (at byte {exc.start})", "give a text file"
        ) from None


# --- conversion ----------------------------------------------------------------------------------


def world_files(world_dir: Path) -> tuple[list[tuple[int, Path]], list[str]]:
    """The ``world_N.world`` files of a folder by N, and the names of its other entries."""
    if not world_dir.is_dir():
        raise InputError(
            str(world_dir), "folder", "is not a folder", "give the folder of DynaBARN's world_N.world files"
        )
    found, others = [], []
    for entry in world_dir.iterdir():
        match = WORLD_FILE.fullmatch(entry.name)
        if match:
            found.append((int(match.group(1)), entry))
        else:
            others.append(entry.name)
    if not found:
        raise InputError(
            str(world_dir), "folder", "holds no world_N.world file", "give the folder of DynaBARN's worlds"
        )
    return sorted(found), sorted(others)


def import_dynabarn(world_dir: Path, keyframes: Path, tiers: str = DEFAULT_TIERS) -> WorldsFile:
    """The worlds of DynaBARN's ``world_N.world`` files in ``world_dir`` with the keyframes of
    ``keyframes`` (see :func:`read_keyframes`), tiered by ``tiers`` (:func:`parse_tiers`). What was
    skipped or repaired is warned about (InputWarning), one line per kind with its count."""
    ranges = parse_tiers(tiers)
    files, others = world_files(world_dir)
    animations = read_keyframes(keyframes)
    counts: Counter[str] = Counter()  # each kind of thing skipped or repaired
    files_with: Counter[str] = Counter()  # the world files holding that kind
    worlds: list[dict[str, Any]] = []
    for index, path in files:
        parsed = parse_world(_read_text(path), str(path))
        found = {f"{kind}, skipped": n for kind, n in parsed.skipped.items()} | dict(parsed.repaired)
        for kind, n in found.items():
            counts[kind] += n
            files_with[kind] += 1
        worlds.append(_world(index, path, parsed, animations, tier_of(index, ranges, str(path))))
    source = f"lfhcp-data worlds import-dynabarn {world_dir} {keyframes} --tiers {tiers}"
    document = {"format": "lfhcp-worlds/1", "source": source[:MAX_SOURCE], "worlds": worlds}
    try:
        result = WorldsFile.model_validate(document)
    except ValidationError as exc:
        raise validation_error(exc, f"{world_dir} (as a worlds file)") from None
    _warn(world_dir, len(files), others, counts, files_with)
    return result


def _world(
    index: int, path: Path, parsed: ParsedWorld, animations: dict[str, Animation], tier: str
) -> dict[str, Any]:
    """One world of the worlds file as JSON data, each obstacle checked (an InputError names the
    .world file and model, or the keyframes file and animation)."""
    obstacles = []
    for cylinder in parsed.cylinders:
        if cylinder.position is not None:
            obstacles.append(
                {
                    "radius": cylinder.radius,
                    "loop_s": 1.0,
                    "interpolation": "gazebo",
                    "keyframes": [[0.0, *cylinder.position]],
                }
            )
            continue
        animation = next((animations[k] for k in cylinder.plugins if k in animations), None)
        if animation is None:
            raise InputError(
                str(path),
                f"<model name={cylinder.model!r}> <plugin>",
                f"no keyframes under {' or '.join(repr(k) for k in cylinder.plugins)}",
                "give the keyframes of every plugin the worlds use",
            )
        obstacles.append(_obstacle(animation, cylinder))
    world = {
        "name": f"world_{index}",
        "tier": tier,
        "start": dict(zip(("x", "y", "yaw"), DYNABARN_START)),
        "goal": dict(zip(("x", "y"), DYNABARN_GOAL)),
        "walls": [dict(zip(("x_min", "y_min", "x_max", "y_max"), w)) for w in parsed.walls],
        "obstacles": obstacles,
    }
    try:
        WorldsFile.model_validate({"worlds": [world]})
    except ValidationError as exc:
        error = exc.errors(include_url=False, include_input=False)[0]
        raise InputError(
            str(path),
            field_path(tuple(error["loc"][2:])) if len(error["loc"]) > 2 else "world",
            error["msg"],
            "correct the .world file or the keyframes",
        ) from None
    return world


def _obstacle(animation: Animation, cylinder: Cylinder) -> dict[str, Any]:
    """A moving obstacle of one animation, checked as the worlds format checks it (naming the
    animation's file and field)."""
    if not animation.loop:
        raise InputError(
            animation.file,
            animation.field("loop"),
            f"is false for {animation.name!r}: the worlds format plays only looping animations (DynaBARN's all loop)",
            "give looping animations",
            row=animation.row,
        )
    dx, dy = cylinder.offset
    obstacle = {
        "radius": cylinder.radius,
        "loop_s": animation.length,
        "interpolation": "gazebo",
        "keyframes": [[t, x + dx, y + dy] for t, x, y in animation.keyframes],
    }
    try:
        WorldsFile.model_validate({"worlds": [{"name": "w", "obstacles": [obstacle]}]})
    except ValidationError as exc:
        error = exc.errors(include_url=False, include_input=False)[0]
        inner = field_path(tuple(error["loc"][4:])).replace("loop_s", "length")
        raise InputError(
            animation.file,
            animation.field("length" if inner == "file" else inner),
            f"{error['msg']} (animation {animation.name!r})",
            "correct that animation",
            row=animation.row,
        ) from None
    return obstacle


def _warn(
    world_dir: Path, n_files: int, others: list[str], counts: Counter[str], files_with: Counter[str]
) -> None:
    """One InputWarning per kind of thing skipped or repaired, with its count and in how many files."""
    if others:
        shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
        warnings.warn(
            f"{world_dir}: {len(others)} entries not named world_N.world ({shown}), skipped",
            InputWarning,
            stacklevel=3,
        )
    for kind, count in sorted(counts.items()):
        warnings.warn(
            f"{world_dir}: {count} {kind} (in {files_with[kind]} of {n_files} world files)",
            InputWarning,
            stacklevel=3,
        )


def write_worlds_file(worlds: WorldsFile, out: Path) -> None:
    """Write the worlds to ``out`` atomically (a temporary beside it, then renamed): an error leaves
    no half-written file, and the text written is checked to read back as the worlds."""
    if out.is_dir():
        raise InputError(str(out), "--out", "is a folder", "give the path of the worlds JSON file to write")
    text = worlds_json(worlds)
    if parse_worlds(text, str(out)) != worlds:
        raise InputError(str(out), "worlds", "does not read back as written", "report this as a bug")
    write_text(out, text)


def summary_counts(worlds: WorldsFile) -> dict[str, tuple[int, int]]:
    """Per tier, in order of first appearance: (worlds, obstacles)."""
    counts: dict[str, tuple[int, int]] = {}
    for w in worlds.worlds:
        n, k = counts.get(w.tier, (0, 0))
        counts[w.tier] = (n + 1, k + len(w.obstacles))
    return counts
