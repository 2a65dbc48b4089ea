"""Builders of small odometry recordings in every source format, shared by the tests.

The same data can be written as an LfH pickle, a Parquet or CSV table, a ROS 1 bag and a ROS 2
bag (sqlite3 or mcap), so a test can check that every reader yields the same table.
``trajectory(t)`` is analytic (smooth 3-D motion with roll and pitch, so frame mistakes show),
which lets a test evaluate the truth at any time, e.g. between jittered stamps.
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_typestore

from lfhcp_data.kernels.frames import world_to_body
from lfhcp_data.sources import Odometry
from lfhcp_data.store.manifest import CodeRecord

RATE_HZ = 50.0
BAG_START_S = 1_700_000_000  # an epoch start, as in a real bag
ODOM_TYPE = "nav_msgs/msg/Odometry"
TWIST_TYPE = "geometry_msgs/msg/Twist"
TWIST_STAMPED_TYPE = "geometry_msgs/msg/TwistStamped"
#: The code record of a manifest a test writes by hand (no stage ran).
NO_CODE = CodeRecord(sha256="0" * 64, modules={}, packages={})


def quat_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Quaternions x y z w (N, 4) of intrinsic Z-Y-X (yaw, pitch, roll) rotations (N,) rad."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.column_stack(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def trajectory(t: np.ndarray) -> dict[str, np.ndarray]:
    """The analytic test motion at times t (T,) s, in the pickle's keys, float64.

    pos (T, 3) m and vel (T, 3) m/s (its exact derivative), world frame; ori (T, 4) with yaw
    turning at about 0.4 rad/s plus a few degrees of roll and pitch; ang_vel (T, 3) rad/s;
    cmd_vel (T,) m/s and cmd_ang_vel (T,) rad/s, smooth but not equal to the motion.
    """
    pos = np.column_stack([3 * np.sin(0.25 * t) + 0.8 * t, 2 * np.cos(0.2 * t) - 2, 0.06 + 0.01 * np.sin(t)])
    vel = np.column_stack([0.75 * np.cos(0.25 * t) + 0.8, -0.4 * np.sin(0.2 * t), 0.01 * np.cos(t)])
    yaw = 0.4 * t + 0.5 * np.sin(0.7 * t)
    ori = quat_from_euler(0.05 * np.sin(1.3 * t), 0.04 * np.cos(0.9 * t), yaw)
    ang_vel = np.column_stack(
        [0.065 * np.cos(1.3 * t), -0.036 * np.sin(0.9 * t), 0.4 + 0.35 * np.cos(0.7 * t)]
    )
    return {
        "pos": pos,
        "ori": ori,
        "vel": vel,
        "ang_vel": ang_vel,
        "cmd_vel": 0.9 + 0.2 * np.sin(0.3 * t),
        "cmd_ang_vel": 0.4 + 0.3 * np.cos(0.6 * t),
    }


def recording(steps: int = 400) -> dict[str, np.ndarray]:
    """``steps`` rows of :func:`trajectory` at 50 Hz from t = 0 as float32: the pickle format."""
    return {key: value.astype(np.float32) for key, value in trajectory(np.arange(steps) / RATE_HZ).items()}


def write_pickle(path: Path, data: Mapping[str, object], protocol: int = pickle.HIGHEST_PROTOCOL) -> Path:
    """Pickle ``data`` (normally a :func:`recording`) to ``path``; returns path."""
    path.write_bytes(pickle.dumps(dict(data), protocol=protocol))
    return path


def body_twist(data: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The world-frame vel and ang_vel of a recording in its body frame, (T, 3) each, float64.

    Uses the float64-normalised orientation, as the readers do, so rotating back is exact to
    rounding. A recording may instead give the body-frame twist itself as ``body_vel`` and
    ``body_ang_vel`` (T, 3), for hand-computed cases.
    """
    if "body_vel" in data:
        return np.asarray(data["body_vel"], np.float64), np.asarray(data["body_ang_vel"], np.float64)
    ori = np.asarray(data["ori"], dtype=np.float64)
    ori = ori / np.linalg.norm(ori, axis=1, keepdims=True)
    vel = np.asarray(data["vel"], dtype=np.float64)
    ang_vel = np.asarray(data["ang_vel"], dtype=np.float64)
    return world_to_body(vel, ori), world_to_body(ang_vel, ori)


def bag_stamps(steps: int, start_s: int = BAG_START_S) -> np.ndarray:
    """Integer nanosecond stamps (steps,) every 20 ms from ``start_s``."""
    return start_s * 1_000_000_000 + np.arange(steps, dtype=np.int64) * 20_000_000


def write_ros1_bag(path: Path, data: Mapping[str, np.ndarray], **options: object) -> Path:
    """Write a recording as a ROS 1 bag at ``path`` (see :func:`_write_bag` for ``options``)."""
    typestore = get_typestore(Stores.ROS1_NOETIC)
    with Ros1Writer(path) as writer:
        _write_bag(
            lambda topic, msgtype: writer.add_connection(topic, msgtype, typestore=typestore),
            lambda conn, ns, msg: writer.write(conn, ns, typestore.serialize_ros1(msg, conn.msgtype)),
            typestore,
            data,
            ros1=True,
            **options,
        )
    return path


def write_ros2_bag(
    path: Path, data: Mapping[str, np.ndarray], storage: str = "sqlite3", **options: object
) -> Path:
    """Write a recording as a ROS 2 bag directory at ``path``, storage ``sqlite3`` or ``mcap``."""
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Ros2Writer(path, version=9, storage_plugin=plugin) as writer:
        _write_bag(
            lambda topic, msgtype: writer.add_connection(topic, msgtype, typestore=typestore),
            lambda conn, ns, msg: writer.write(conn, ns, typestore.serialize_cdr(msg, conn.msgtype)),
            typestore,
            data,
            ros1=False,
            **options,
        )
    return path


def _write_bag(
    add_connection,
    write,
    typestore,
    data: Mapping[str, np.ndarray],
    *,
    ros1: bool,
    stamps_ns: np.ndarray | None = None,
    odom_topics: tuple[str, ...] = ("/odom",),
    cmd_topic: str | None = "/cmd_vel",
    cmd_stamped: bool = False,
    cmd_rows: np.ndarray | None = None,
    other_topics: Mapping[str, str] | None = None,
    record_delay_ns: int = 0,
) -> None:
    """Write odometry (twist in the body frame) and optional commands.

    Options:
        stamps_ns: (T,) int odometry header stamps (default every 20 ms from BAG_START_S).
        odom_topics: odometry topics, each given the same messages.
        cmd_topic: the command topic (None: no commands), Twist or, with ``cmd_stamped``,
            TwistStamped stamped like the odometry row it comes from.
        cmd_rows: the rows that publish a command (default all).
        other_topics: topic -> message type, connections left without messages.
        record_delay_ns: how long after its header stamp the bag records each message.
    """
    types = typestore.types
    Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    Vector3, Point, Quaternion = (types[f"geometry_msgs/msg/{n}"] for n in ("Vector3", "Point", "Quaternion"))
    Pose, Twist = types["geometry_msgs/msg/Pose"], types[TWIST_TYPE]
    PoseCov, TwistCov = (
        types["geometry_msgs/msg/PoseWithCovariance"],
        types["geometry_msgs/msg/TwistWithCovariance"],
    )
    Odometry, TwistStamped = types[ODOM_TYPE], types[TWIST_STAMPED_TYPE]

    steps = len(data["pos"])
    stamps = bag_stamps(steps) if stamps_ns is None else np.asarray(stamps_ns, dtype=np.int64)
    pos, ori = np.asarray(data["pos"], np.float64), np.asarray(data["ori"], np.float64)
    lin, ang = body_twist(data)
    cmd_v, cmd_w = np.asarray(data["cmd_vel"], np.float64), np.asarray(data["cmd_ang_vel"], np.float64)

    def header(ns: int, frame: str, seq: int) -> object:
        stamp = Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))
        return Header(seq=seq, stamp=stamp, frame_id=frame) if ros1 else Header(stamp=stamp, frame_id=frame)

    odom_connections = [add_connection(topic, ODOM_TYPE) for topic in odom_topics]
    cmd_connection = (
        add_connection(cmd_topic, TWIST_STAMPED_TYPE if cmd_stamped else TWIST_TYPE) if cmd_topic else None
    )
    for topic, msgtype in (other_topics or {}).items():
        add_connection(topic, msgtype)
    publishes = np.zeros(steps, dtype=bool)
    publishes[np.arange(steps) if cmd_rows is None else cmd_rows] = True
    for i in range(steps):
        ns, recorded = int(stamps[i]), int(stamps[i]) + record_delay_ns
        msg = Odometry(
            header=header(ns, "odom", i),
            child_frame_id="base_link",
            pose=PoseCov(
                pose=Pose(
                    position=Point(x=pos[i, 0], y=pos[i, 1], z=pos[i, 2]), orientation=Quaternion(*ori[i])
                ),
                covariance=np.zeros(36),
            ),
            twist=TwistCov(
                twist=Twist(linear=Vector3(*lin[i]), angular=Vector3(*ang[i])), covariance=np.zeros(36)
            ),
        )
        for connection in odom_connections:
            write(connection, recorded, msg)
        if cmd_connection is not None and publishes[i]:
            twist = Twist(linear=Vector3(x=cmd_v[i], y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=cmd_w[i]))
            command = TwistStamped(header=header(ns, "base_link", i), twist=twist) if cmd_stamped else twist
            write(cmd_connection, recorded, command)


def assert_same_odometry(
    actual: Odometry, expected: Odometry, atol: float = 1e-12, relative_t: bool = False
) -> None:
    """Two recordings agree column by column; with relative_t, t is compared from its start (to 1 us)."""
    t_actual = actual.t - actual.t[0] if relative_t else actual.t
    t_expected = expected.t - expected.t[0] if relative_t else expected.t
    np.testing.assert_allclose(t_actual, t_expected, rtol=0, atol=1e-6 if relative_t else 0, err_msg="t")
    for name in ("pos", "ori", "vel", "ang_vel", "cmd_v", "cmd_w"):
        np.testing.assert_allclose(
            getattr(actual, name), getattr(expected, name), rtol=0, atol=atol, err_msg=name
        )
