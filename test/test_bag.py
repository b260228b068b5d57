"""ccc-bag's rosbags side: typestore, sample bags, QoS and message conversion, CLI errors.

Messages are always compared by decoded fields (``bag.message_fields``), never by raw CDR bytes: two
CDR writers may fill padding bytes differently.
"""

from __future__ import annotations

import json
import math
import os
import sys
import zlib
from pathlib import Path

import pytest
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from ruamel.yaml import YAML

from ccc_planner import Pose, reachable_lengths
from ccc_planner.ros import bag
from ccc_planner.ros.bag_types import ccc_msg_definitions, msg_dirs, typestore

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "examples" / "bags"
sys.path.insert(0, str(REPO / "scripts"))
import make_sample_bags  # noqa: E402

SAMPLES = sorted(make_sample_bags.SAMPLES)


def same(a: object, b: object, path: str = "") -> list[str]:
    """Differences between two plain-Python field trees (NaN equals NaN)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{path}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in same(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} != {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in same(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (a, b))
    if a == b and (type(a) is type(b) or numbers):
        return []
    return [f"{path}: {a!r} != {b!r}"]


def qos(reliability: QosReliability, durability: QosDurability, depth: int = 10) -> Qos:
    t = QosTime(sec=0, nsec=0)
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, t, t, QosLiveliness.AUTOMATIC, t, False)


# --------------------------------------------------------------------------- typestore


def test_typestore_registers_the_interface_package_with_ros_hashes() -> None:
    defs = ccc_msg_definitions()
    assert set(defs) == {f"ccc_planner_msgs/msg/{n}" for n in ("CCCSegment", "CCCTrajectory", "LengthInterval")}
    store = typestore()
    for name in defs:
        assert name in store.types
    installed = [d for d in msg_dirs() if (d / "CCCTrajectory.json").is_file()]
    assert installed, "ccc_planner_msgs not built (no type description json): run `make setup`"
    for name in defs:
        desc = json.loads((installed[0] / f"{name.rsplit('/', 1)[1]}.json").read_text())
        expected = next(h["hash_string"] for h in desc["type_hashes"] if h["type_name"] == name)
        assert store.hash_rihs01(name) == expected, name


def test_trajectory_round_trips_through_rosbags_cdr() -> None:
    t = typestore().types
    seg = t["ccc_planner_msgs/msg/CCCSegment"](
        signed_radius=-1.5, center=t["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.0), start_x=0.0, start_y=0.0,
        start_heading=0.1, end_x=1.0, end_y=1.0, end_heading=0.2, angle=0.3, length=0.45,
    )
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=3, nanosec=4), frame_id="map")
    msg = t["ccc_planner_msgs/msg/CCCTrajectory"](
        header=header, word="RSL", length=5.0, desired_length=5.0, r_min=1.0, r1=1.5, r2=math.nan, r3=1.0, k=0.5,
        segments=[seg], changeover_points=[t["geometry_msgs/msg/Point"](x=1.0, y=1.0, z=0.0)],
    )
    raw = typestore().serialize_cdr(msg, "ccc_planner_msgs/msg/CCCTrajectory")
    back = typestore().deserialize_cdr(raw, "ccc_planner_msgs/msg/CCCTrajectory")
    assert not same(bag.message_fields(back), bag.message_fields(msg))


# --------------------------------------------------------------------------- sample bags


@pytest.mark.parametrize("name", SAMPLES)
def test_sample_bags_are_committed_and_regenerate_identically(name: str, tmp_path: Path) -> None:
    committed = BAGS / name
    assert (committed / "metadata.yaml").is_file(), f"run python scripts/make_sample_bags.py ({committed} missing)"
    assert make_sample_bags.main(["--out", str(tmp_path)]) == 0
    new = list(bag.read_messages(tmp_path / name))
    old = list(bag.read_messages(committed))
    assert [(t, s) for t, s, _ in new] == [(t, s) for t, s, _ in old]
    for (_, _, a), (_, _, b) in zip(new, old):
        assert not same(bag.message_fields(a), bag.message_fields(b))
    size = sum(f.stat().st_size for f in committed.iterdir())
    assert size < 64 * 1024, f"sample bag {name} is {size} bytes"


def test_sample_bags_cover_both_storages() -> None:
    storages = set()
    for name in SAMPLES:
        meta = YAML(typ="safe").load((BAGS / name / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        storages.add(meta["storage_identifier"])
        assert meta["version"] == 9
    assert storages == {"mcap", "sqlite3"}


@pytest.mark.parametrize("name", SAMPLES)
def test_sample_bag_content(name: str) -> None:
    """Stamped in bag time, frame map (but for one odom goal), reliable/volatile/10, NaN and gap cases."""
    with Reader(BAGS / name) as reader:
        for conn in reader.connections:
            (offered,) = conn.ext.offered_qos_profiles
            assert (offered.reliability, offered.durability, offered.depth) == (
                QosReliability.RELIABLE, QosDurability.VOLATILE, 10,
            )
    frames, has_nan = [], False
    for _topic, stamp, msg in bag.read_messages(BAGS / name):
        if hasattr(msg, "header"):
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
            frames.append(msg.header.frame_id)
            p, q = msg.pose.position, msg.pose.orientation
            has_nan |= any(math.isnan(v) for v in (p.x, p.y, q.z, q.w))
    assert has_nan
    assert set(frames) <= {"map", "odom"} and frames.count("map") >= len(frames) - 1


def test_elongation_bag_has_lengths_in_both_intervals_and_in_the_gap() -> None:
    lengths = [m.data for t, _, m in bag.read_messages(BAGS / "elongation_mcap") if t == "/desired_length"]
    (lo1, hi1), (lo2, hi2) = reachable_lengths(Pose(-3.0, 1.0, math.pi / 4), Pose(0.0, 0.0, 0.0), 1.0).intervals
    assert (round(lo1, 4), round(hi1, 4), round(lo2, 4), hi2) == (3.4837, 4.1466, 6.849, math.inf)
    assert lo1 < lengths[0] < hi1 and hi1 < lengths[1] < lo2 and lengths[2] > lo2


# --------------------------------------------------------------------------- QoS


def test_qos_from_offered_profiles() -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    default = bag.qos_from_offered([])
    assert (default.reliability, default.durability, default.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10,
    )
    latched = bag.qos_from_offered([qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)])
    assert (latched.durability, latched.depth) == (DurabilityPolicy.TRANSIENT_LOCAL, 1)
    mixed = bag.qos_from_offered(
        [
            qos(QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL, 5),
            qos(QosReliability.RELIABLE, QosDurability.VOLATILE, 0),
        ]
    )
    assert (mixed.reliability, mixed.durability, mixed.depth) == (
        ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, 5,
    )


def test_qos_to_rosbags_and_recording_qos() -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    profile = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    q = bag.qos_to_rosbags(profile)
    assert (q.history, q.depth, q.reliability, q.durability) == (
        QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
    )
    assert bag.recording_qos([profile]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    volatile = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
    rec = bag.recording_qos([profile, volatile])
    assert (rec.reliability, rec.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)


# --------------------------------------------------------------------------- rclpy <-> rosbags messages


@pytest.mark.ros
@pytest.mark.parametrize("name", SAMPLES)
def test_field_conversion_matches_rclpy_cdr_decoding(name: str, ros_env: None) -> None:
    """rosbags decode + field conversion == rclpy's own CDR decoder on the same bytes (rosbags CDR is standard)."""
    with Reader(BAGS / name) as reader:
        for conn, _, raw in reader.messages():
            cls = bag.message_class(conn.msgtype)
            by_fields = bag.decode_for_rclpy(raw, conn.msgtype, cls)
            by_cdr = bag.decode_for_rclpy(raw, conn.msgtype, cls, raw_cdr=True)
            assert isinstance(by_fields, cls)
            assert not same(bag.message_fields(by_fields), bag.message_fields(by_cdr))
            by_rosbags = typestore().deserialize_cdr(raw, conn.msgtype)
            assert not same(bag.message_fields(by_fields), bag.message_fields(by_rosbags))


def _rclpy_outputs() -> list[tuple[str, object]]:
    """One of each node output, built with rclpy (byte fields, nested arrays, NaN, strings)."""
    from builtin_interfaces.msg import Time
    from ccc_planner_msgs.msg import CCCSegment, CCCTrajectory
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Point, PoseStamped
    from nav_msgs.msg import Path as PathMsg
    from std_msgs.msg import Header
    from visualization_msgs.msg import Marker, MarkerArray

    header = Header(stamp=Time(sec=7, nanosec=9), frame_id="map")
    path = PathMsg(header=header, poses=[PoseStamped(header=header) for _ in range(3)])
    path.poses[1].pose.position.x = 1.25
    marker = Marker(header=header, ns="circles", id=2, type=Marker.LINE_STRIP, points=[Point(x=1.0), Point(y=2.0)])
    traj = CCCTrajectory(header=header, word="LSL", length=3.0, r1=math.nan, segments=[CCCSegment(signed_radius=1.0)],
                         changeover_points=[Point(x=0.5)])
    diag = DiagnosticArray(header=header, status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="n", message="m",
                                                                   values=[KeyValue(key="k", value="v")])])
    return [
        ("nav_msgs/msg/Path", path),
        ("visualization_msgs/msg/MarkerArray", MarkerArray(markers=[marker])),
        ("ccc_planner_msgs/msg/CCCTrajectory", traj),
        ("diagnostic_msgs/msg/DiagnosticArray", diag),
    ]


@pytest.mark.ros
@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3], ids=["mcap", "sqlite3"])
def test_rclpy_serialized_outputs_read_back_with_rosbags(storage: StoragePlugin, tmp_path: Path, ros_env: None) -> None:
    """What the recorder stores (rclpy CDR bytes) decodes with rosbags to the same fields; offered QoS kept."""
    from rclpy.serialization import serialize_message

    offered = [qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)]
    out = tmp_path / "bag"
    messages = _rclpy_outputs()
    with Writer(out, version=9, storage_plugin=storage) as writer:
        for i, (msgtype, msg) in enumerate(messages):
            conn = writer.add_connection(f"/t{i}", msgtype, typestore=typestore(), offered_qos_profiles=offered)
            writer.write(conn, 1000 + i, serialize_message(msg))
    with Reader(out) as reader:
        assert [c.ext.offered_qos_profiles for c in reader.connections] == [offered] * len(messages)
    decoded = list(bag.read_messages(out))
    assert len(decoded) == len(messages)
    for (_, _, got), (msgtype, msg) in zip(decoded, messages):
        assert not same(bag.message_fields(got), bag.message_fields(msg)), msgtype
        back = bag.to_rclpy(got, type(msg))
        assert not same(bag.message_fields(back), bag.message_fields(msg)), msgtype


# --------------------------------------------------------------------------- command line


def test_info(capsys: pytest.CaptureFixture[str]) -> None:
    assert bag.main(["info", str(BAGS / "elongation_mcap")]) == 0
    out = capsys.readouterr().out
    assert "/desired_length  std_msgs/msg/Float64  5 msgs  qos [reliable/volatile/10]" in out


def test_record_refuses_an_existing_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert bag.main(["record", str(tmp_path)]) == 1
    assert "exists already" in capsys.readouterr().out


def _own_domain(monkeypatch: pytest.MonkeyPatch, salt: str) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", str(150 + (os.getpid() + zlib.crc32(salt.encode())) % 60))
    monkeypatch.setenv("ROS_PYTHON_CHECK_FIELDS", "1")


@pytest.mark.ros
def test_play_without_subscribers_fails_clearly(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], ros_env: None
) -> None:
    _own_domain(monkeypatch, "play-no-subscriber")
    args = ["play", str(BAGS / "arrival_sqlite3"), "--wait-timeout", "0.5", "--ros-args", "-r", "__ns:=/nobody_here"]
    assert bag.main(args) == 1
    out = capsys.readouterr().out
    assert "no subscriber on" in out and "/start_pose" in out and "would be lost" in out


@pytest.mark.ros
def test_play_rejects_unknown_topics_and_bad_rate(capsys: pytest.CaptureFixture[str], ros_env: None) -> None:
    assert bag.main(["play", str(BAGS / "arrival_sqlite3"), "--topics", "/nope"]) == 1
    assert bag.main(["play", str(BAGS / "arrival_sqlite3"), "--rate", "0"]) == 1
    out = capsys.readouterr().out
    assert "no messages on the selected topics" in out and "--rate must be" in out


@pytest.mark.ros
def test_record_for_a_duration_writes_an_empty_bag(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ros_env: None
) -> None:
    _own_domain(monkeypatch, "record-duration")
    out = tmp_path / "empty"
    assert bag.main(["record", str(out), "--duration", "0.3", "--storage", "sqlite3", "--topics", "/nothing"]) == 0
    with Reader(out) as reader:
        assert reader.message_count == 0
