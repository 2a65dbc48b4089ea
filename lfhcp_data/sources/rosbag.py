"""ROS 1 bags and ROS 2 bags (sqlite3 or mcap) read with ``rosbags``.

One ``nav_msgs/msg/Odometry`` topic gives the stamps (``header.stamp``), the pose and the
twist; its twist is in the child (body) frame and :func:`~lfhcp_data.sources.validate.validate`
rotates it into the world frame with the orientation. An optional ``geometry_msgs/msg/Twist``
or ``TwistStamped`` topic gives the commands: ``linear.x`` and ``angular.z``, stamped by the
header (TwistStamped) or by the time the bag recorded the message (Twist, which has no header).

Topics come from ``IngestConfig.odom_topic`` / ``cmd_topic``; left unset, the first present of
:data:`ODOM_DEFAULTS` / :data:`CMD_DEFAULTS` is taken, else the only topic of the type; several
candidates and no default is an error listing them. A bag with no command topic reads as
commands 0.

Accepted paths: a ``.bag`` file (ROS 1), a ROS 2 bag directory (with ``metadata.yaml``), or a
single ROS 2 storage file (``.db3`` or ``.mcap``). Bags without embedded message definitions
are decoded with the ROS 2 Humble types (Odometry and Twist are the same in every distribution).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.typesys import Stores, get_typestore

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.errors import InputError
from lfhcp_data.sources.formats import SourceFormat
from lfhcp_data.sources.odometry import Odometry
from lfhcp_data.sources.validate import Label, RawOdometry, check_file, validate

ODOM_TYPES: tuple[str, ...] = ("nav_msgs/msg/Odometry",)
CMD_TYPES: tuple[str, ...] = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")
ODOM_DEFAULTS: tuple[str, ...] = ("/odometry/filtered", "/odom", "/jackal_velocity_controller/odom")
CMD_DEFAULTS: tuple[str, ...] = ("/cmd_vel", "/jackal_velocity_controller/cmd_vel")
ROS1_SUFFIX = ".bag"
ROS2_SUFFIXES: tuple[str, ...] = (".db3", ".mcap")
ROS2_METADATA = "metadata.yaml"
_NO_COMMANDS: dict[str, np.ndarray] = {
    name: np.zeros(0, dtype=np.float64) for name in ("cmd_t", "cmd_v", "cmd_w")
}


def is_ros2_directory(path: Path) -> bool:
    """Whether ``path`` is a ROS 2 bag directory (it holds ``metadata.yaml``)."""
    return path.is_dir() and (path / ROS2_METADATA).is_file()


def read_rosbag(path: Path, config: IngestConfig) -> Odometry:
    """Read the odometry (and command) topic of a ROS 1 or ROS 2 bag onto the uniform clock."""
    file = str(path)
    if not path.is_dir():
        check_file(path)
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            types = {name: info.msgtype for name, info in reader.topics.items()}
            odom_topic = _choose_topic(
                types, config.odom_topic, ODOM_TYPES, ODOM_DEFAULTS, "odom_topic", file
            )
            if odom_topic is None:
                raise InputError(
                    file,
                    "ingest.odom_topic",
                    f"no nav_msgs/msg/Odometry topic in the bag (topics: {_listing(types)})",
                    "record the robot's odometry, or give another source",
                )
            cmd_topic = _choose_topic(types, config.cmd_topic, CMD_TYPES, CMD_DEFAULTS, "cmd_topic", file)
            odom = _odometry_arrays(_messages(reader, odom_topic))
            commands = _command_arrays(_messages(reader, cmd_topic)) if cmd_topic else _NO_COMMANDS
    except InputError:
        raise
    except (
        Exception
    ) as exc:  # rosbags raises many types on a corrupt bag, AssertionError and OverflowError too
        raise InputError(
            file,
            "bag",
            f"cannot be read ({type(exc).__name__}: {exc})",
            "the bag is truncated or corrupt: re-record or re-export it (ROS 1: `rosbag reindex`)",
        ) from None
    raw = RawOdometry(**odom, **commands, labels=_labels(odom_topic, cmd_topic, types), body_frame_twist=True)
    return validate(raw, file, config)


def _choose_topic(
    types: Mapping[str, str | None],
    wanted: str | None,
    accepted: tuple[str, ...],
    defaults: tuple[str, ...],
    key: str,
    file: str,
) -> str | None:
    """The topic to read: the configured one, else a default, else the only candidate, else None."""
    candidates = sorted(name for name, msgtype in types.items() if msgtype in accepted)
    kind = " or ".join(accepted)
    if wanted is not None:
        if wanted not in types:
            raise InputError(
                file,
                f"ingest.{key}",
                f"topic {wanted} is not in the bag; {kind} topics: {', '.join(candidates) or 'none'}",
                f"set ingest.{key} to one of the bag's topics",
            )
        if wanted not in candidates:
            raise InputError(
                file,
                f"ingest.{key}",
                f"topic {wanted} is {types[wanted]}, not {kind}",
                f"set ingest.{key} to a {kind} topic",
            )
        return wanted
    for name in defaults:
        if name in candidates:
            return name
    if len(candidates) > 1:
        raise InputError(
            file,
            f"ingest.{key}",
            f"{len(candidates)} {kind} topics and none of the defaults: {', '.join(candidates)}",
            f"choose one with --set ingest.{key}=TOPIC",
        )
    return candidates[0] if candidates else None


def _messages(reader: AnyReader, topic: str) -> Iterator[tuple[int, Any]]:
    """(record time ns, decoded message) of one topic, in record order."""
    connections: list[Connection] = [c for c in reader.connections if c.topic == topic]
    for connection, timestamp, data in reader.messages(connections=connections):
        yield timestamp, reader.deserialize(data, connection.msgtype)


def _odometry_arrays(messages: Iterator[tuple[int, Any]]) -> dict[str, np.ndarray]:
    """Odometry messages -> t (T,) s from header stamps, pos (T, 3), ori (T, 4), body twist (T, 3) x2."""
    t, pos, ori, vel, ang_vel = [], [], [], [], []
    for _, msg in messages:
        stamp, pose, twist = msg.header.stamp, msg.pose.pose, msg.twist.twist
        t.append(stamp.sec + stamp.nanosec * 1e-9)
        pos.append((pose.position.x, pose.position.y, pose.position.z))
        ori.append((pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))
        vel.append((twist.linear.x, twist.linear.y, twist.linear.z))
        ang_vel.append((twist.angular.x, twist.angular.y, twist.angular.z))
    return {
        "t": np.asarray(t, dtype=np.float64),
        "pos": np.asarray(pos, dtype=np.float64).reshape(-1, 3),
        "ori": np.asarray(ori, dtype=np.float64).reshape(-1, 4),
        "vel": np.asarray(vel, dtype=np.float64).reshape(-1, 3),
        "ang_vel": np.asarray(ang_vel, dtype=np.float64).reshape(-1, 3),
    }


def _command_arrays(messages: Iterator[tuple[int, Any]]) -> dict[str, np.ndarray]:
    """Twist or TwistStamped messages -> cmd_t (C,) s, cmd_v (C,) m/s, cmd_w (C,) rad/s."""
    t, v, w = [], [], []
    for timestamp, msg in messages:
        if hasattr(msg, "header"):  # TwistStamped
            t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            msg = msg.twist  # noqa: PLW2901 - the twist is the message from here on
        else:
            t.append(timestamp * 1e-9)
        v.append(msg.linear.x)
        w.append(msg.angular.z)
    return {
        "cmd_t": np.asarray(t, dtype=np.float64),
        "cmd_v": np.asarray(v, dtype=np.float64),
        "cmd_w": np.asarray(w, dtype=np.float64),
    }


def _labels(odom_topic: str, cmd_topic: str | None, types: Mapping[str, str | None]) -> dict[str, Label]:
    """How errors name each field: the topic and the message field path."""

    def vector(path: str, axes: str) -> Label:
        return Label(f"{odom_topic} {path}", tuple(f"{odom_topic} {path}.{axis}" for axis in axes))

    stamped = cmd_topic is not None and types[cmd_topic] == "geometry_msgs/msg/TwistStamped"
    cmd = f"{cmd_topic} twist." if stamped else f"{cmd_topic} "
    return {
        "t": Label.single(f"{odom_topic} header.stamp"),
        "pos": vector("pose.pose.position", "xyz"),
        "ori": vector("pose.pose.orientation", "xyzw"),
        "vel": vector("twist.twist.linear", "xyz"),
        "ang_vel": vector("twist.twist.angular", "xyz"),
        "cmd_t": Label.single(f"{cmd_topic} header.stamp" if stamped else f"{cmd_topic} record time"),
        "cmd_v": Label.single(f"{cmd}linear.x"),
        "cmd_w": Label.single(f"{cmd}angular.z"),
    }


def _listing(types: Mapping[str, str | None]) -> str:
    """``topic (type)`` for every topic of a bag, or 'none'."""
    return ", ".join(f"{name} ({msgtype})" for name, msgtype in sorted(types.items())) or "none"


def is_rosbag(path: Path) -> bool:
    """A ROS 1 bag, a ROS 2 bag directory or a ROS 2 storage file (rosbags matches the suffixes exactly)."""
    return is_ros2_directory(path) or (
        path.is_file() and (path.suffix == ROS1_SUFFIX or path.suffix in ROS2_SUFFIXES)
    )


ROSBAG = SourceFormat(
    read_rosbag,
    is_rosbag,
    "a ROS 1 bag, or a ROS 2 bag folder or storage file, with a nav_msgs/Odometry topic",
)
