"""ROS 1 and ROS 2 bags, written here with rosbags, read to the same table as the pickle of the data."""

from __future__ import annotations

import numpy as np
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.kernels.frames import quat_to_matrix
from lfhcp_data.sources import read_source
from lfhcp_data.sources.resample import ON_GRID_TOLERANCE_S
from lfhcp_data.sources.rosbag import _choose_topic
from tests.factories import (
    BAG_START_S,
    ODOM_TYPE,
    TWIST_TYPE,
    assert_same_odometry,
    bag_stamps,
    quat_from_euler,
    trajectory,
    write_ros1_bag,
    write_ros2_bag,
)

WRITERS = {
    "ros1": lambda path, data, **kw: write_ros1_bag(path.with_suffix(".bag"), data, **kw),
    "ros2-sqlite3": lambda path, data, **kw: write_ros2_bag(path, data, storage="sqlite3", **kw),
    "ros2-mcap": lambda path, data, **kw: write_ros2_bag(path, data, storage="mcap", **kw),
}


@pytest.mark.parametrize("stamped", [False, True], ids=["Twist", "TwistStamped"])
@pytest.mark.parametrize("kind", WRITERS)
def test_a_bag_reads_to_the_same_table_as_the_pickle_of_the_same_data(
    tmp_path, kind, stamped, rec, pickled, config
):
    bag = WRITERS[kind](tmp_path / "run", rec, cmd_stamped=stamped)
    odom = read_source(bag, config)
    assert odom.t[0] == BAG_START_S  # the bag keeps its clock
    assert_same_odometry(odom, pickled, atol=1e-12, relative_t=True)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_ros2_storage_file_reads_without_its_directory(tmp_path, storage, rec, pickled, config):
    bag = write_ros2_bag(tmp_path / "run", rec, storage=storage)
    (storage_file,) = [p for p in bag.iterdir() if p.suffix in (".db3", ".mcap")]
    assert_same_odometry(read_source(storage_file, config), pickled, atol=1e-12, relative_t=True)


def _still(steps: int, ori: np.ndarray, body_vel, body_ang_vel) -> dict[str, np.ndarray]:
    """A recording holding one orientation (4,) and one body-frame twist, world velocity unknown."""
    return {
        "pos": np.zeros((steps, 3)),
        "ori": np.tile(ori, (steps, 1)),
        "vel": np.zeros((steps, 3)),
        "ang_vel": np.zeros((steps, 3)),
        "body_vel": np.tile(body_vel, (steps, 1)),
        "body_ang_vel": np.tile(body_ang_vel, (steps, 1)),
        "cmd_vel": np.zeros(steps),
        "cmd_ang_vel": np.zeros(steps),
    }


@pytest.mark.parametrize(
    ("ori", "body_vel", "body_ang_vel", "world_vel", "world_ang_vel"),
    [
        # Facing +y (yaw 90 degrees): driving forward is +y in the world, yaw rate stays on z.
        ([0, 0, np.sqrt(0.5), np.sqrt(0.5)], [1, 0, 0], [0, 0, 0.5], [0, 1, 0], [0, 0, 0.5]),
        # Facing -x (yaw 180 degrees), sliding left: body +y is world -y.
        ([0, 0, 1, 0], [0, 2, 0], [0, 0, -1], [0, -2, 0], [0, 0, -1]),
        # Rolled 90 degrees about x: body z is world -y, body y is world z.
        ([np.sqrt(0.5), 0, 0, np.sqrt(0.5)], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, -1, 0]),
    ],
)
def test_body_frame_twist_is_rotated_into_the_world_frame(
    tmp_path, ori, body_vel, body_ang_vel, world_vel, world_ang_vel, config
):
    bag = write_ros2_bag(tmp_path / "turned", _still(300, np.array(ori, float), body_vel, body_ang_vel))
    odom = read_source(bag, config)
    np.testing.assert_allclose(odom.vel, np.tile(world_vel, (300, 1)), atol=1e-12)
    np.testing.assert_allclose(odom.ang_vel, np.tile(world_ang_vel, (300, 1)), atol=1e-12)


def test_jittered_stamps_are_interpolated_onto_the_uniform_clock(tmp_path, config):
    rng = np.random.default_rng(7)
    stamps = bag_stamps(400) + rng.integers(-4_000_000, 4_000_001, 400)  # +-4 ms on a 20 ms period
    t_raw = (stamps - BAG_START_S * 1_000_000_000) / 1e9
    truth = trajectory(t_raw)  # float64, evaluated exactly at the jittered stamps
    odom = read_source(write_ros1_bag(tmp_path / "jitter.bag", truth, stamps_ns=stamps), config)

    rel = odom.t - odom.t[0]
    assert len(odom.t) == int(np.floor((t_raw[-1] - t_raw[0]) * 50 + 1e-6)) + 1
    np.testing.assert_allclose(np.diff(odom.t), 0.02, atol=1e-6)
    assert abs(odom.t[0] - stamps[0] / 1e9) < 1e-6  # the clock starts at the first stamp
    at_clock = trajectory(t_raw[0] + rel)
    assert np.abs(odom.pos - truth["pos"][: len(rel)]).max() > 1e-3  # it did resample
    np.testing.assert_allclose(odom.pos, at_clock["pos"], atol=1e-4)
    np.testing.assert_allclose(odom.vel, at_clock["vel"], atol=1e-4)  # world frame, after rotation
    np.testing.assert_allclose(odom.ang_vel, at_clock["ang_vel"], atol=1e-3)
    # Orientation: slerp leaves a rotation error far below a degree.
    relative = np.einsum("nji,njk->nik", quat_to_matrix(odom.ori), quat_to_matrix(at_clock["ori"]))
    angle = np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert angle.max() < 1e-4
    np.testing.assert_allclose(np.linalg.norm(odom.ori, axis=1), 1.0, atol=1e-12)
    # Commands: the latest one at or before each clock time (zero-order hold; a stamp within
    # ON_GRID_TOLERANCE_S after a clock time counts as at it).
    clock_abs = t_raw[0] + rel
    held = [
        truth["cmd_vel"][max(i for i in range(400) if t_raw[i] <= c + ON_GRID_TOLERANCE_S)] for c in clock_abs
    ]
    np.testing.assert_array_equal(odom.cmd_v, held)


def test_header_stamps_time_odometry_and_stamped_commands_but_twist_uses_record_time(
    tmp_path, rec, pickled, config
):
    delay = 30_000_000  # every message recorded 30 ms (1.5 periods) after its stamp
    stamped = read_source(
        write_ros2_bag(tmp_path / "a", rec, cmd_stamped=True, record_delay_ns=delay), config
    )
    assert stamped.t[0] == BAG_START_S
    assert_same_odometry(stamped, pickled, atol=1e-12, relative_t=True)
    plain = read_source(write_ros2_bag(tmp_path / "b", rec, cmd_stamped=False, record_delay_ns=delay), config)
    np.testing.assert_array_equal(plain.pos, stamped.pos)
    # A Twist recorded 30 ms late takes effect two clock steps later; nothing before it.
    np.testing.assert_array_equal(plain.cmd_v[:2], 0.0)
    np.testing.assert_array_equal(plain.cmd_v[2:], pickled.cmd_v[:-2])


def test_commands_are_held_between_messages_and_time_out(tmp_path, rec, config):
    rows = np.arange(0, 100, 5)  # a 10 Hz command stream that stops after 2 s
    bag = write_ros1_bag(tmp_path / "sparse.bag", rec, cmd_rows=rows)
    odom = read_source(bag, config)
    cmd = rec["cmd_vel"].astype(np.float64)
    np.testing.assert_array_equal(odom.cmd_v[:100], cmd[(np.arange(100) // 5) * 5])
    np.testing.assert_array_equal(odom.cmd_v[100:121], cmd[95])  # last command at 1.9 s, held 0.5 s
    np.testing.assert_array_equal(odom.cmd_v[121:], 0.0)
    forever = read_source(bag, config.model_copy(update={"cmd_timeout_s": None}))
    np.testing.assert_array_equal(forever.cmd_v[100:], cmd[95])


def test_a_bag_without_a_command_topic_has_commands_zero(tmp_path, rec, pickled, config):
    odom = read_source(write_ros2_bag(tmp_path / "quiet", rec, cmd_topic=None), config)
    assert not odom.cmd_v.any() and not odom.cmd_w.any()
    np.testing.assert_allclose(odom.pos, pickled.pos, atol=0)


def test_topics_are_auto_detected_when_unique(tmp_path, rec, pickled, config):
    bag = write_ros1_bag(tmp_path / "named.bag", rec, odom_topics=("/robot/odom",), cmd_topic="/robot/cmd")
    assert_same_odometry(read_source(bag, config), pickled, atol=1e-12, relative_t=True)


def test_a_default_topic_wins_over_other_candidates(tmp_path, rec, pickled, config):
    bag = write_ros1_bag(tmp_path / "two.bag", rec, odom_topics=("/odom", "/gps/odom"))
    assert_same_odometry(read_source(bag, config), pickled, atol=1e-12, relative_t=True)
    types = {"/odom": ODOM_TYPE, "/odometry/filtered": ODOM_TYPE, "/cmd_vel": TWIST_TYPE}
    chosen = _choose_topic(types, None, (ODOM_TYPE,), ("/odometry/filtered", "/odom"), "odom_topic", "f")
    assert chosen == "/odometry/filtered"


def test_ambiguous_topics_are_refused_listing_the_candidates(tmp_path, rec, config):
    bag = write_ros1_bag(tmp_path / "many.bag", rec, odom_topics=("/a/odom", "/b/odom"))
    problem = "2 nav_msgs/msg/Odometry topics and none of the defaults: /a/odom, /b/odom"
    with pytest.raises(InputError, match=problem) as caught:
        read_source(bag, config)
    assert caught.value.field == "ingest.odom_topic" and "--set ingest.odom_topic=" in caught.value.fix
    chosen = config.model_copy(update={"odom_topic": "/b/odom"})
    assert len(read_source(bag, chosen).t) == 400
    many_cmds = write_ros1_bag(
        tmp_path / "cmds.bag",
        rec,
        cmd_topic="/a/cmd",
        other_topics={"/b/cmd": "geometry_msgs/msg/TwistStamped"},
    )
    with pytest.raises(InputError, match="/a/cmd, /b/cmd"):
        read_source(many_cmds, config)
    assert read_source(many_cmds, config.model_copy(update={"cmd_topic": "/a/cmd"})).cmd_v.any()


def test_a_configured_topic_must_exist_with_the_right_type(tmp_path, rec, config):
    bag = write_ros2_bag(tmp_path / "bag", rec)
    with pytest.raises(
        InputError, match="topic /nope is not in the bag; nav_msgs/msg/Odometry topics: /odom"
    ):
        read_source(bag, config.model_copy(update={"odom_topic": "/nope"}))
    with pytest.raises(
        InputError, match="topic /cmd_vel is geometry_msgs/msg/Twist, not nav_msgs/msg/Odometry"
    ):
        read_source(bag, config.model_copy(update={"odom_topic": "/cmd_vel"}))


def test_a_bag_without_odometry_is_refused_listing_its_topics(tmp_path, rec, config):
    bag = write_ros2_bag(
        tmp_path / "bag", rec, odom_topics=(), other_topics={"/scan": "sensor_msgs/msg/LaserScan"}
    )
    problem = (
        r"no nav_msgs/msg/Odometry topic in the bag \(topics: /cmd_vel \(geometry_msgs/msg/Twist\), /scan"
    )
    with pytest.raises(InputError, match=problem):
        read_source(bag, config)


def test_bag_orientations_off_unit_norm_name_the_message(tmp_path, config):
    t = np.arange(300) / 50.0
    data = trajectory(t)
    data["ori"] = quat_from_euler(0 * t, 0 * t, t)
    data["ori"][123] *= 0.5
    with pytest.raises(InputError, match="quaternion norm is 0.5") as caught:
        read_source(write_ros2_bag(tmp_path / "bad", data), config)
    assert (caught.value.field, caught.value.row) == ("/odom pose.pose.orientation", 123)
