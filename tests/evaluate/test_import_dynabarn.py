"""import-dynabarn: DynaBARN's .world files (with their non-XML quirks) and keyframes as a worlds file."""

from __future__ import annotations

import json
import math
import warnings

import pytest
from typer.testing import CliRunner

from lfhcp_data.cli import app
from lfhcp_data.errors import InputError, InputWarning
from lfhcp_data.evaluate.import_dynabarn import (
    import_dynabarn,
    parse_keyframes_csv,
    parse_keyframes_json,
    parse_plugin_source,
    parse_tiers,
    parse_world,
    read_keyframes,
    write_worlds_file,
)
from lfhcp_data.evaluate.plugin_binary import read_plugin_binary
from lfhcp_data.evaluate.worlds import read_worlds

CYLINDER = """
    <model name='{name}'>
      <static>1</static>
      <pose frame=''>-0.225000 0.075000 0.000000 0.000000 0.000000 0.000000</pose>
      <link name='link'>
        <collision name='collision'><geometry><cylinder><radius>{radius}</radius><length> 1 </length></cylinder></geometry></collision>
        <visual name='visual'><geometry><cylinder><radius>{radius}</radius></cylinder></geometry></visual>
      </link>
      {plugin}
    </model>"""
# The quirks of base_boilerplate.world: <pose frame=> and a stray backslash between two elements.
WORLD = (
    """<?xml version="1.0" ?>
<sdf version="1.6">
   <world name="default">
      <include><uri>model://ground_plane</uri></include>
      <include><uri>model://sun</uri></include>
      <light name='l'/>"""
    + CYLINDER.format(
        name="libobs_0", radius="0.5000", plugin="<plugin name='libobs_0' filename='libobs_0.so'/>"
    )
    + CYLINDER.format(
        name="easylibobs_7", radius="0.25", plugin="<plugin name='x' filename='easylibobs_7.so'/>"
    )
    + CYLINDER.format(name="post", radius="0.3", plugin="")
    + """
      <model name="back_wall">
      <static>1</static>\\   <pose frame=>-10 0 .5 0 0 0</pose>        <link name="box_link">
        <collision name='collision'><geometry><box><size>.5 20 1</size></box></geometry></collision>
      </link></model>
      <model name="turned_wall"><pose frame=>0 10 .5 0 0 1.5707963267948966</pose><link name="l">
        <collision name='c'><geometry><box><size>.5 20 1</size></box></geometry></collision></link></model>
      <model name="slanted"><pose>0 0 0 0 0 0.7</pose><link name="l">
        <collision name='c'><geometry><box><size>1 1 1</size></box></geometry></collision></link></model>
      <model name="ball"><link name="l"><collision name='c'><geometry><sphere><radius>1</radius></sphere></geometry></collision></link></model>
   </world>
</sdf>
"""
)
ANIMATIONS = [
    {"name": "obs_0", "length": 3.5, "loop": True, "keyframes": [[0, -10, 2], [1.5, 0, 3], [3.5, 10, 4]]},
    {"name": "easylibobs_7", "length": 2.0, "loop": True, "keyframes": [[0, 1, -10], [2, 1, 10]]},
]
CSV = """name,length,loop,t,x,y
obs_0,3.5,true,0,-10,2
easylibobs_7,2.0,1,0,1,-10
obs_0,3.5,true,1.5,0,3
obs_0,3.5,true,3.5,10,4
easylibobs_7,2.0,1,2,1,10
"""
# What DynaBARN's create_plugin_polynomial.py (make_head, make_waypoint) writes for one obstacle.
PLUGIN_SOURCE = """
namespace gazebo
{
  class obs_0 : public ModelPlugin
  {
    public: void Load(physics::ModelPtr _parent, sdf::ElementPtr /*_sdf*/)
    {
        gazebo::common::PoseAnimationPtr anim(
              // name the animation 'obs_0',
              new gazebo::common::PoseAnimation("obs_0", 3.50, true));
        gazebo::common::PoseKeyFrame *key;
        key = anim->CreateKeyFrame(0.00);
        key->Translation(ignition::math::Vector3d(-10.00, 2.00, 0));
        key->Rotation(ignition::math::Quaterniond(0, 0, 0));
        key = anim->CreateKeyFrame(1.50);
        key->Translation(ignition::math::Vector3d(0.00, 3.00, 0));
        key->Rotation(ignition::math::Quaterniond(0, 0, 0));
        key = anim->CreateKeyFrame(3.50);
        key->Translation(ignition::math::Vector3d(10.00, 4.00, 0));
        key->Rotation(ignition::math::Quaterniond(0, 0, 0));
        _parent->SetAnimation(anim);
    }
  };
  GZ_REGISTER_MODEL_PLUGIN(obs_0)
}
"""


def dynabarn(tmp_path, worlds=(3, 25), animations=ANIMATIONS):
    """A folder of world_N.world files and a keyframes JSON file."""
    folder = tmp_path / "worlds"
    folder.mkdir()
    for n in worlds:
        (folder / f"world_{n}.world").write_text(WORLD)
    keyframes = tmp_path / "keyframes.json"
    keyframes.write_text(json.dumps(animations))
    return folder, keyframes


def test_a_world_with_dynabarns_quirks_is_read_and_what_is_left_out_counted():
    parsed = parse_world(WORLD, "w.world")
    assert parsed.walls == [(-10.25, -10.0, -9.75, 10.0), (-10.0, 9.75, 10.0, 10.25)]  # the turned one swaps
    moving = {c.model: c.plugins for c in parsed.cylinders if c.position is None}
    assert moving == {"libobs_0": ("libobs_0", "obs_0"), "easylibobs_7": ("easylibobs_7", "x")}
    (post,) = [c for c in parsed.cylinders if c.position is not None]
    assert post.radius == 0.3 and post.position == pytest.approx((-0.225, 0.075))
    assert parsed.skipped == {
        "<include> model://ground_plane": 1,
        "<include> model://sun": 1,
        "<light>": 1,
        "boxes turned off the axes": 1,
        "sphere geometry": 1,
    }
    assert parsed.repaired == {
        "attributes without a value (<pose frame=>), dropped": 2,
        "stray backslashes between elements, removed": 1,
    }


def test_keyframes_as_json_csv_and_plugin_source_read_the_same(tmp_path):
    from_json = parse_keyframes_json(json.dumps(ANIMATIONS), "k.json")
    from_csv = parse_keyframes_csv(CSV, "k.csv")
    strip = lambda found: {k: (a.length, a.loop, a.keyframes) for k, a in found.items()}  # noqa: E731
    assert strip(from_json) == strip(from_csv)
    assert from_json["obs_0"].keyframes == ((0, -10, 2), (1.5, 0, 3), (3.5, 10, 4))
    source = parse_plugin_source(PLUGIN_SOURCE, "obs_0.cc")
    assert (source.name, source.length, source.loop, source.keyframes) == (
        "obs_0",
        3.5,
        True,
        from_json["obs_0"].keyframes,
    )
    (tmp_path / "obs_0.cc").write_text(PLUGIN_SOURCE)
    assert strip(read_keyframes(tmp_path)) == {"obs_0": strip(from_json)["obs_0"]}


def test_import_writes_a_worlds_file_the_reader_takes(tmp_path):
    folder, keyframes = dynabarn(tmp_path)
    with pytest.warns(InputWarning) as caught:
        worlds = import_dynabarn(folder, keyframes, "easy=0-19,medium=20-39")
    lines = [str(w.message) for w in caught]
    assert f"{folder}: 2 <light>, skipped (in 2 of 2 world files)" in lines
    assert f"{folder}: 4 attributes without a value (<pose frame=>), dropped (in 2 of 2 world files)" in lines
    assert len(lines) == 7  # one line per kind
    assert [(w.name, w.tier) for w in worlds.worlds] == [("world_3", "easy"), ("world_25", "medium")]
    w = worlds.worlds[0]
    assert (w.start.x, w.start.y, w.start.yaw, w.goal.x, w.goal.y) == (11.0, 0.0, math.pi, -9.0, 0.0)
    assert len(w.walls) == 2 and [o.radius for o in w.obstacles] == [0.5, 0.25, 0.3]
    assert all(o.interpolation == "gazebo" for o in w.obstacles)
    assert w.obstacles[0].loop_s == 3.5 and w.obstacles[0].keyframes[-1] == (3.5, 10.0, 4.0)
    out = tmp_path / "out.json"
    write_worlds_file(worlds, out)
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)  # every world has its start and goal
        assert read_worlds(out) == worlds


def test_the_command_writes_the_file_and_says_what_it_skipped(tmp_path):
    folder, _ = dynabarn(tmp_path, worlds=(0,))
    keyframes = tmp_path / "k.csv"
    keyframes.write_text(CSV)
    out = tmp_path / "out.json"
    done = CliRunner().invoke(
        app, ["worlds", "import-dynabarn", str(folder), str(keyframes), "--out", str(out)]
    )
    assert done.exit_code == 0, done.output
    assert "1 worlds: easy 1 (3 obstacles)" in done.output and "<light>, skipped" in done.output
    assert read_worlds(out).worlds[0].obstacles[1].keyframes == [(0.0, 1.0, -10.0), (2.0, 1.0, 10.0)]


@pytest.mark.parametrize(
    ("text", "tiers"),
    [
        ("easy=0-19,medium=20-39,hard=40-59", [("easy", 0, 19), ("medium", 20, 39), ("hard", 40, 59)]),
        ("all=0-59", [("all", 0, 59)]),
        (" one = 4 , two=5-6", [("one", 4, 4), ("two", 5, 6)]),
    ],
)
def test_tiers_are_ranges_of_world_indices(text, tiers):
    assert parse_tiers(text) == tiers


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("easy", "NAME=FIRST-LAST"),
        ("a=5-3", "backwards"),
        ("a=0-9,b=9-12", "overlaps a=0-9"),
        ("a=0-1,", "(empty)"),
    ],
)
def test_bad_tiers_are_refused(text, words):
    with pytest.raises(InputError, match="--tiers") as caught:
        parse_tiers(text)
    assert words in str(caught.value)


@pytest.mark.parametrize(
    ("setup", "file", "field", "words"),
    [
        (
            lambda a: a[0].update(keyframes=[[0, 0, 0], [0, 1, 1]]),
            "keyframes.json",
            "[0].keyframes",
            "increase",
        ),
        (lambda a: a[0].update(length=1.0), "keyframes.json", "[0].length", "shorter than the last keyframe"),
        (lambda a: a[0].update(loop=False), "keyframes.json", "[0].loop", "looping"),
        (lambda a: a[1].update(keyframes=[[0, 1]]), "keyframes.json", "[1].keyframes[0]", "[t, x, y]"),
        (lambda a: a[1].update(length="2"), "keyframes.json", "[1].length", "a number"),
        (lambda a: a[1].update(name="obs_0"), "keyframes.json", "[1].name", "appears twice"),
        (
            lambda a: a.pop(1),
            "world_3.world",
            "<model name='easylibobs_7'> <plugin>",
            "'easylibobs_7' or 'x'",
        ),
    ],
)
def test_bad_keyframes_name_the_file_and_field_and_write_nothing(tmp_path, setup, file, field, words):
    animations = json.loads(json.dumps(ANIMATIONS))
    setup(animations)
    folder, keyframes = dynabarn(tmp_path, worlds=(3,), animations=animations)
    out = tmp_path / "out.json"
    done = CliRunner().invoke(
        app, ["worlds", "import-dynabarn", str(folder), str(keyframes), "--out", str(out)]
    )
    assert done.exit_code == 1 and not out.exists()
    with pytest.raises(InputError) as caught:
        import_dynabarn(folder, keyframes)
    assert caught.value.file.endswith(file) and caught.value.field == field and words in str(caught.value)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["keyframes.json", "worlds"]


@pytest.mark.parametrize(
    ("text", "field", "row", "words"),
    [
        ("name,t,x,y\n", "header", None, "is 'name,t,x,y'"),
        ("name,length,loop,t,x,y\nobs_0,3,true,0,1\n", "row", 2, "5 values"),
        ("name,length,loop,t,x,y\nobs_0,3,true,0,1,nan\n", "y", 2, "not a number"),
        ("name,length,loop,t,x,y\nobs_0,3,yes,0,1,2\n", "loop", 2, "true or false"),
        ("name,length,loop,t,x,y\nobs_0,3,true,0,1,2\nobs_0,4,true,1,1,2\n", "length", 3, "row 2"),
    ],
)
def test_bad_csv_names_the_row_and_column(text, field, row, words):
    with pytest.raises(InputError) as caught:
        parse_keyframes_csv(text, "k.csv")
    assert (caught.value.file, caught.value.field, caught.value.row) == ("k.csv", field, row)
    assert words in str(caught.value)


def test_an_error_leaves_an_existing_worlds_file_as_it_was(tmp_path):
    folder, keyframes = dynabarn(tmp_path, worlds=(3,))
    out = tmp_path / "out.json"
    out.write_text("old")
    (folder / "world_4.world").write_text(WORLD.replace("</world>", ""))  # not even repairable
    with pytest.raises(InputError) as caught:
        write_worlds_file(import_dynabarn(folder, keyframes), out)
    assert caught.value.file.endswith("world_4.world") and caught.value.field.startswith("line ")
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == [
        "keyframes.json",
        "out.json",
        "worlds",
    ]


@pytest.mark.parametrize(
    ("name", "content", "field", "words"),
    [
        ("world_1.world", "<sdf><model/></sdf>", "<sdf>", "no <world>"),
        ("world_1.world", '<!DOCTYPE x [<!ENTITY a "b">]><sdf/>', "file", "DOCTYPE"),
        ("world_61.world", WORLD, "world index", "61 is in no tier"),
    ],
)
def test_bad_world_files_are_refused_naming_them(tmp_path, name, content, field, words):
    folder, keyframes = dynabarn(tmp_path, worlds=())
    (folder / name).write_text(content)
    with pytest.raises(InputError) as caught:
        import_dynabarn(folder, keyframes)
    assert caught.value.file.endswith(name) and caught.value.field == field and words in str(caught.value)


def test_a_folder_without_worlds_or_plugins_is_refused(tmp_path):
    folder, keyframes = dynabarn(tmp_path, worlds=())
    with pytest.raises(InputError, match="no world_N.world"):
        import_dynabarn(folder, keyframes)
    with pytest.raises(InputError, match=r"no plugin \(\*.cc or \*.so\)"):
        read_keyframes(folder)


def test_a_file_that_is_not_a_compiled_plugin_is_refused():
    with pytest.raises(InputError, match="not a DynaBARN obstacle plugin") as caught:
        read_plugin_binary(b"\x7fELF not really", "obs_1.so")
    assert (caught.value.file, caught.value.field) == ("obs_1.so", "Load")
