#!/usr/bin/env python3
"""Write the small sample rosbag2 bags in ``examples/bags/`` (deterministic; needs rosbags, not ROS).

Each bag holds a sequence of planning inputs for ``ccc_planner_node`` on its (absolute) input topics
``/start_pose``, ``/goal_pose`` (geometry_msgs/PoseStamped, frame "map"), ``/desired_length`` and
``/desired_arrival_time`` (std_msgs/Float64, metres / seconds), one message every ``SPACING_NS``,
stamped in bag time (header stamp = the message's bag timestamp). The sequences mix reachable
lengths, a length in a gap of the reachable set (O^c), a length below the shortest path, a goal in
another frame and NaN poses. Desired lengths are derived from ``ccc_planner.reachable_lengths``
(r_min = 1 m, the node's default), so they sit inside (or inside a gap of) the exact reachable set.

The expected outcome of every planning request ("plan" or "refuse") is stored in the bag's
``custom_data`` (key ``ccc_planner.expected``) for humans; tests re-derive it independently.

Usage: ``python scripts/make_sample_bags.py [--out DIR]`` (default: ``examples/bags`` of this repo).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402

from ccc_planner import Pose, reachable_lengths  # noqa: E402
from ccc_planner.bag.types import typestore  # noqa: E402

#: Bag time of the first message [ns since the epoch] (2023-11-14T22:13:20Z).
START_NS = 1_700_000_000 * 1_000_000_000
#: Bag-time spacing between consecutive messages [ns].
SPACING_NS = 250_000_000
FRAME = "map"
R_MIN = 1.0
#: What a ``ros2 topic pub`` / rclpy publisher with the node's input QoS offers (reliable, volatile, depth 10).
INFINITE = QosTime(sec=9223372036, nsec=854775807)
INPUT_QOS = Qos(
    history=QosHistory.KEEP_LAST,
    depth=10,
    reliability=QosReliability.RELIABLE,
    durability=QosDurability.VOLATILE,
    deadline=INFINITE,
    lifespan=INFINITE,
    liveliness=QosLiveliness.AUTOMATIC,
    liveliness_lease_duration=INFINITE,
    avoid_ros_namespace_conventions=False,
)
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
FLOAT_TYPE = "std_msgs/msg/Float64"
TOPIC_TYPES = {
    "/start_pose": POSE_TYPE,
    "/goal_pose": POSE_TYPE,
    "/desired_length": FLOAT_TYPE,
    "/desired_arrival_time": FLOAT_TYPE,
}


@dataclass(frozen=True)
class Event:
    """One input message: a pose (x, y [m], heading [rad], frame) or a float (metres / seconds)."""

    topic: str
    value: tuple[float, float, float, str] | float
    expect: str = ""  # "plan" / "refuse" when this message completes a planning request


def _pose(x: float, y: float, theta: float, frame: str = FRAME) -> tuple[float, float, float, str]:
    return (float(x), float(y), float(theta), frame)


def elongation_events() -> list[Event]:
    """Start (-3, 1, pi/4) to the origin (an O^c pair: a gap between two reachable intervals), then more."""
    s0, g0 = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0)
    (lo1, hi1), (lo2, _) = reachable_lengths(Pose(*s0), Pose(*g0), R_MIN).intervals
    g1 = (2.0, 3.0, math.pi / 2)
    s1 = (0.0, 0.0, 0.0)
    shortest_s1_g1 = reachable_lengths(Pose(*s1), Pose(*g1), R_MIN).intervals[0][0]
    return [
        Event("/start_pose", _pose(*s0)),
        Event("/goal_pose", _pose(*g0)),
        Event("/desired_length", 0.5 * (lo1 + hi1), "plan"),  # inside the first interval
        Event("/desired_length", 0.5 * (hi1 + lo2), "refuse"),  # inside the O^c gap
        Event("/desired_length", lo2 + 1.5, "plan"),  # inside the unbounded interval
        Event("/goal_pose", _pose(*g0, frame="odom"), "refuse"),  # start in map, goal in odom
        Event("/goal_pose", _pose(*g1), "plan"),
        Event("/start_pose", _pose(math.nan, 0.0, 0.0), "refuse"),  # NaN position
        Event("/start_pose", _pose(*s1), "plan"),
        Event("/desired_length", 0.5 * shortest_s1_g1, "refuse"),  # below the shortest path
        Event("/desired_length", 12.0, "plan"),
    ]


def arrival_events() -> list[Event]:
    """Straight-line pair (0, 0, 0) -> (4, 0, 0) with lengths, an arrival time (speed 1 m/s) and a NaN goal."""
    s0, g0, g1 = (0.0, 0.0, 0.0), (4.0, 0.0, 0.0), (1.0, -2.0, math.pi)
    shortest_g1 = reachable_lengths(Pose(*s0), Pose(*g1), R_MIN).intervals[0][0]
    return [
        Event("/start_pose", _pose(*s0)),
        Event("/goal_pose", _pose(*g0)),
        Event("/desired_length", 6.5, "plan"),
        Event("/desired_arrival_time", 9.0, "plan"),  # 9 m at the node's default speed 1 m/s
        Event("/goal_pose", _pose(4.0, 0.0, math.nan), "refuse"),  # NaN heading (quaternion)
        Event("/goal_pose", _pose(*g1), "plan"),
        Event("/desired_length", shortest_g1 - 0.25, "refuse"),
        Event("/desired_length", shortest_g1 + 3.0, "plan"),
    ]


#: Bag folder name -> (storage plugin, events, description).
SAMPLES: dict[str, tuple[StoragePlugin, list[Event], str]] = {
    "elongation_mcap": (
        StoragePlugin.MCAP,
        elongation_events(),
        "O^c start/goal pair: reachable lengths, a gap length, a goal in another frame, a NaN start",
    ),
    "arrival_sqlite3": (
        StoragePlugin.SQLITE3,
        arrival_events(),
        "straight pair: desired lengths and an arrival time, a NaN goal heading, a too-short length",
    ),
}


def _stamp(ns: int):  # noqa: ANN202 - rosbags dataclass
    time_cls = typestore().types["builtin_interfaces/msg/Time"]
    return time_cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def pose_message(value: tuple[float, float, float, str], stamp_ns: int) -> object:
    """A rosbags geometry_msgs/PoseStamped at (x, y) [m] with yaw ``theta`` [rad] in ``frame``."""
    t = typestore().types
    x, y, theta, frame = value
    header = t["std_msgs/msg/Header"](stamp=_stamp(stamp_ns), frame_id=frame)
    quat = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(0.5 * theta), w=math.cos(0.5 * theta))
    pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=quat)
    return t[POSE_TYPE](header=header, pose=pose)


def event_message(event: Event, stamp_ns: int) -> object:
    """The rosbags message of an event, stamped ``stamp_ns`` [ns] (bag time)."""
    if TOPIC_TYPES[event.topic] == POSE_TYPE:
        assert isinstance(event.value, tuple)
        return pose_message(event.value, stamp_ns)
    assert isinstance(event.value, float)
    return typestore().types[FLOAT_TYPE](data=event.value)


def write_bag(path: Path, storage: StoragePlugin, events: list[Event], description: str) -> None:
    """Write ``events`` (one every SPACING_NS from START_NS) as a new rosbag2 bag at ``path`` (replaced)."""
    if path.exists():
        shutil.rmtree(path)
    store = typestore()
    with Writer(path, version=9, storage_plugin=storage) as writer:
        writer.set_custom_data("ccc_planner.description", description)
        writer.set_custom_data("ccc_planner.expected", json.dumps([e.expect for e in events if e.expect]))
        connections = {
            topic: writer.add_connection(topic, msgtype, typestore=store, offered_qos_profiles=[INPUT_QOS])
            for topic, msgtype in TOPIC_TYPES.items()
            if any(e.topic == topic for e in events)
        }
        for i, event in enumerate(events):
            stamp = START_NS + i * SPACING_NS
            raw = store.serialize_cdr(event_message(event, stamp), TOPIC_TYPES[event.topic])
            writer.write(connections[event.topic], stamp, raw)


def main(argv: list[str] | None = None) -> int:
    """Write every sample bag into ``--out``; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "examples" / "bags", help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, (storage, events, description) in SAMPLES.items():
        write_bag(args.out / name, storage, events, description)
        size = sum(f.stat().st_size for f in (args.out / name).iterdir())
        print(f"{args.out / name}: {len(events)} messages, {storage.name.lower()}, {size} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
