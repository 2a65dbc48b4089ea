"""The worlds format: bad files are refused with the file and the field named; files round-trip."""

from __future__ import annotations

import json

import pytest

from lfhcp_data.errors import InputError, InputWarning
from lfhcp_data.evaluate.worlds import WORLDS_FORMAT, WorldsFile, parse_worlds, read_worlds, worlds_json
from tests.evaluate.helpers import mover, static, world


def document(**world_fields) -> str:
    return json.dumps({"format": WORLDS_FORMAT, "worlds": [{"name": "w0", **world_fields}]})


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        (
            document(obstacles=[{"loop_s": 10, "keyframes": [[1, 0, 0], [2, 1, 1]]}]),
            "worlds[0].obstacles[0].keyframes",
            "t = 0",
        ),
        (
            document(obstacles=[{"loop_s": 10, "keyframes": [[0, 0, 0], [0, 1, 1]]}]),
            "worlds[0].obstacles[0].keyframes",
            "increase",
        ),
        (
            document(obstacles=[{"loop_s": 1, "keyframes": [[0, 0, 0], [2, 1, 1]]}]),
            "worlds[0].obstacles[0]",
            "loop_s",
        ),
        (
            document(obstacles=[{"loop_s": 10, "keyframes": [[0, 0]]}]),
            "worlds[0].obstacles[0].keyframes[0][2]",
            "required",
        ),
        (
            document(obstacles=[{"loop_s": 10, "radius": -1, "keyframes": [[0, 0, 0]]}]),
            "worlds[0].obstacles[0].radius",
            "greater than 0",
        ),
        (
            document(walls=[{"x_min": 1, "y_min": 0, "x_max": 1, "y_max": 2}]),
            "worlds[0].walls[0]",
            "x_min < x_max",
        ),
        (document(timeout_s="long"), "worlds[0].timeout_s", "number"),
        (document(goal={"x": 1}), "worlds[0].goal.y", "required"),
        (document(speed=3), "worlds[0].speed", "Extra"),
        (document(start={"x": "NaN", "y": 0}).replace('"NaN"', "NaN"), "worlds[0].start.x", "finite"),
        (json.dumps({"format": WORLDS_FORMAT, "worlds": []}), "worlds", "at least 1"),
        (json.dumps({"format": WORLDS_FORMAT, "worlds": [{"name": "a"}, {"name": "a"}]}), "worlds", "twice"),
        (json.dumps({"format": "lfhcp-worlds/2", "worlds": []}), "format", "unknown"),
        ("[1, 2]", "file", "object"),
        ('{"format": ', "file", "not JSON"),
    ],
)
def test_bad_files_are_refused_naming_the_field(text, field, words):
    with pytest.raises(InputError) as caught:
        parse_worlds(text, "my-worlds.json")
    assert caught.value.file == "my-worlds.json" and caught.value.field == field
    assert words in str(caught.value)


def test_a_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot be read") as caught:
        read_worlds(tmp_path / "none.json")
    assert caught.value.field == "file"


def test_worlds_round_trip_through_their_json(tmp_path):
    worlds = WorldsFile(
        source="test",
        worlds=[
            world("a", obstacles=[static(1, 2), mover([(0, 1, 1), (2.5, 3, 1)], 4.0)], walls=[(0, 0, 1, 1)]),
            world("b"),
        ],
    )
    path = tmp_path / "worlds.json"
    path.write_text(worlds_json(worlds))
    again = read_worlds(path)
    assert again == worlds and worlds_json(again) == worlds_json(worlds)


def test_defaults_are_dynabarns_protocol():
    w = parse_worlds(document(), "f").worlds[0]
    assert (w.start.x, w.start.y, w.goal.x, w.goal.y) == (11.0, 0.0, -9.0, 0.0)
    assert (w.goal_tolerance_m, w.timeout_s, w.start_distance_m, w.optimal_path_m()) == (
        1.0,
        100.0,
        0.1,
        20.0,
    )


def test_the_json_schema_documents_every_field():
    schema = WorldsFile.model_json_schema()
    obstacle = schema["$defs"]["Obstacle"]["properties"]
    assert "keyframes" in obstacle and "t (s)" in obstacle["keyframes"]["description"]
    for model in ("World", "Obstacle", "Wall", "Pose", "Point"):
        assert all("description" in p for p in schema["$defs"][model]["properties"].values()), model


def test_every_problem_of_a_file_is_reported_at_once():
    text = json.dumps(
        {
            "format": WORLDS_FORMAT,
            "worlds": [
                {"name": "a", "timeout_s": "long"},
                {"name": "b", "goal": {"x": 1}},
                {"name": "c", "speed": 3},
            ],
        }
    )
    with pytest.raises(InputError) as caught:
        parse_worlds(text, "my-worlds.json")
    assert caught.value.field == "worlds[0].timeout_s"
    message = str(caught.value)
    assert message.startswith("my-worlds.json: worlds[0].timeout_s: ") and "\n" not in message
    assert "2 more: worlds[1].goal.y: Field required; worlds[2].speed: Extra inputs" in message
    assert "correct those 3 fields" in message


def test_a_file_of_many_bad_worlds_lists_the_first_problems_and_counts_the_rest():
    text = json.dumps({"format": WORLDS_FORMAT, "worlds": [{"name": f"w{i}", "speed": 1} for i in range(80)]})
    with pytest.raises(InputError) as caught:
        parse_worlds(text, "f")
    message = str(caught.value)
    assert "worlds[49].speed" in message and "worlds[50].speed" not in message
    assert "and 79 more" in message and "(30 more not listed)" in message


def test_a_world_given_by_name_only_is_warned_about_naming_the_file_and_world():
    text = json.dumps(
        {
            "format": WORLDS_FORMAT,
            "worlds": [
                {"name": "world_0"},
                {"name": "full", "start": {"x": 1, "y": 0}, "goal": {"x": 0, "y": 0}},
            ],
        }
    )
    with pytest.warns(InputWarning) as caught:
        worlds = parse_worlds(text, "mine.json")
    assert len(caught) == 1
    message = str(caught[0].message)
    assert message.startswith("mine.json: worlds[0] give no start or no goal") and "worlds[1]" not in message
    assert "(-9, 0)" in message and "no walls" in message and "import-dynabarn" in message
    assert worlds.worlds[0].start.x == 11.0  # the defaults still stand


def test_worlds_with_start_and_goal_give_no_warning(recwarn):
    parse_worlds(document(start={"x": 1, "y": 0}, goal={"x": 0, "y": 0}), "f")
    assert not [w for w in recwarn if issubclass(w.category, InputWarning)]
