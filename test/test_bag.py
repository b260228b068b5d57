"""ccc-bag's rosbags side: typestore, sample bags, QoS and message conversion, CLI errors.

Messages are always compared by decoded fields (``ccc_planner.bag.message_fields``), never by raw CDR bytes: two
CDR writers may fill padding bytes differently.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import zlib
from datetime import datetime
from pathlib import Path

import pytest
from ros_helpers import installed_executable
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

from ccc_planner import Pose, bag, reachable_lengths
from ccc_planner.bag import cli, play, record
from ccc_planner.bag import messages as bag_messages
from ccc_planner.bag import qos as bag_qos
from ccc_planner.bag.types import ccc_msg_definitions, msg_dirs, typestore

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
    assert set(defs) == {f"ccc_planner_msgs/msg/{n}" for n in (
        "CCCSegment", "CCCTrajectory", "FleetVehicle", "LengthInterval", "TimeInterval")}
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

    default = bag_qos.qos_from_offered([])
    assert (default.reliability, default.durability, default.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10,
    )
    latched = bag_qos.qos_from_offered([qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)])
    assert (latched.durability, latched.depth) == (DurabilityPolicy.TRANSIENT_LOCAL, 1)
    mixed = bag_qos.qos_from_offered(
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
    q = bag_qos.qos_to_rosbags(profile)
    assert (q.history, q.depth, q.reliability, q.durability) == (
        QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
    )
    assert bag_qos.recording_qos([profile]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    volatile = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
    rec = bag_qos.recording_qos([profile, volatile])
    assert (rec.reliability, rec.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)


# --------------------------------------------------------------------------- rclpy <-> rosbags messages


@pytest.mark.ros
@pytest.mark.parametrize("name", SAMPLES)
def test_field_conversion_matches_rclpy_cdr_decoding(name: str, ros_env: None) -> None:
    """rosbags decode + field conversion == rclpy's own CDR decoder on the same bytes (rosbags CDR is standard)."""
    with Reader(BAGS / name) as reader:
        for conn, _, raw in reader.messages():
            cls = bag_messages.message_class(conn.msgtype)
            by_fields = bag_messages.decode_for_rclpy(raw, conn.msgtype, cls)
            by_cdr = bag_messages.decode_for_rclpy(raw, conn.msgtype, cls, raw_cdr=True)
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
        back = bag_messages.to_rclpy(got, type(msg))
        assert not same(bag.message_fields(back), bag.message_fields(msg)), msgtype


# --------------------------------------------------------------------------- command line

CUSTOM_STATUS = "my_robot_msgs/msg/Status"


def _custom_store():  # noqa: ANN202 - a rosbags Typestore
    """Jazzy's types plus a message the planner's environment does not have (as another robot's tools wrote it)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg("string text\nint32 level\n", CUSTOM_STATUS))
    return store


def write_foreign_bag(path: Path, storage: StoragePlugin) -> Path:
    """/status (custom type), /tf (tf2_msgs, not installed here) and /x (std_msgs/Float64): 3 messages each."""
    store = _custom_store()
    values = {
        "/status": (CUSTOM_STATUS, lambda i: store.types[CUSTOM_STATUS](text=f"s{i}", level=i)),
        "/tf": ("tf2_msgs/msg/TFMessage", lambda i: store.types["tf2_msgs/msg/TFMessage"](transforms=[])),
        "/x": ("std_msgs/msg/Float64", lambda i: store.types["std_msgs/msg/Float64"](data=float(i))),
    }
    with Writer(path, version=9, storage_plugin=storage) as writer:
        conns = {t: writer.add_connection(t, msgtype, typestore=store) for t, (msgtype, _) in values.items()}
        for i in range(3):
            for topic, (msgtype, make) in values.items():
                writer.write(conns[topic], 10**18 + i * 10**8, store.serialize_cdr(make(i), msgtype))
    return path


def _damaged(tmp_path: Path, kind: str) -> Path:
    """A copy of a sample bag broken in one way (or a path that is no bag)."""
    if kind == "missing":
        return tmp_path / "no_such_bag"
    if kind == "no-metadata":
        (tmp_path / "bare").mkdir()
        shutil.copy(next((BAGS / "arrival_sqlite3").glob("*.db3")), tmp_path / "bare")
        return tmp_path / "bare"
    source = BAGS / ("arrival_sqlite3" if kind == "garbage-db3" else "elongation_mcap")
    out = tmp_path / kind
    shutil.copytree(source, out)
    (data,) = [p for p in out.iterdir() if p.suffix in (".mcap", ".db3")]
    raw = bytearray(data.read_bytes())
    if kind == "truncated-mcap":
        raw = raw[: len(raw) // 2]
    elif kind == "garbage-db3":
        raw = bytearray(zlib.compress(b"not a database") * 300)
    elif kind == "overwritten-mcap":  # 200 bytes over the first records: a length field too large (OverflowError)
        raw[97:297] = bytes((i * 37 + 97) % 256 for i in range(200))
    data.write_bytes(bytes(raw))
    return out


DAMAGED = {  # kind -> words the one-line error must hold
    "missing": "no such bag",
    "no-metadata": "no metadata.yaml",
    "truncated-mcap": "cannot read the bag",
    "garbage-db3": "not a database",
}


def one_error_line(err: str, *words: str) -> str:
    """The single ``ccc-bag: error:`` line of ``err`` (no traceback), holding every word."""
    lines = err.strip().splitlines()
    assert len(lines) >= 1 and "Traceback" not in err, err
    errors = [line for line in lines if line.startswith("ccc-bag: error: ")]
    assert len(errors) == 1 and errors[0] == lines[-1], err
    for word in words:
        assert word in errors[0], (word, errors[0])
    return errors[0]


def test_info(capsys: pytest.CaptureFixture[str]) -> None:
    assert bag.main(["info", str(BAGS / "elongation_mcap")]) == 0
    out = capsys.readouterr().out
    assert "/desired_length  std_msgs/msg/Float64  5 msgs  qos [reliable/volatile/10]" in out
    assert "storage:     mcap" in out and "compression: none" in out and "elongation_mcap.mcap  11 msgs" in out


def test_info_lists_the_files_of_a_split_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Two rosbags-written sqlite3 bags joined into one split bag (rosbag2's metadata for --max-bag-size)."""
    store = typestore()
    parts = []
    for i in range(2):
        with Writer(tmp_path / f"part{i}", version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
            conn = writer.add_connection("/x", "std_msgs/msg/Float64", typestore=store)
            for j in range(2 + i):
                writer.write(conn, 10**18 + (10 * i + j) * 10**8,
                             store.serialize_cdr(store.types["std_msgs/msg/Float64"](data=1.0), "std_msgs/msg/Float64"))
        parts.append(tmp_path / f"part{i}")
    split = tmp_path / "split"
    shutil.copytree(parts[0], split)
    shutil.copy(parts[1] / "part1.db3", split / "split_1.db3")
    (split / "part0.db3").rename(split / "split_0.db3")
    yaml = YAML(typ="safe")
    meta = [yaml.load((p / "metadata.yaml").read_text())["rosbag2_bagfile_information"] for p in parts]
    joined = meta[0]
    joined["relative_file_paths"] = ["split_0.db3", "split_1.db3"]
    joined["files"] = [dict(m["files"][0], path=f"split_{i}.db3") for i, m in enumerate(meta)]
    joined["message_count"] = 5
    joined["topics_with_message_count"][0]["message_count"] = 5
    joined["duration"]["nanoseconds"] = 11 * 10**8
    with (split / "metadata.yaml").open("w") as f:
        yaml.dump({"rosbag2_bagfile_information": joined}, f)
    assert bag.main(["info", str(split)]) == 0
    out = capsys.readouterr().out
    assert "storage:     sqlite3" in out and "files:       2" in out
    assert "  split_0.db3  2 msgs" in out and "  split_1.db3  3 msgs" in out and "messages:    5" in out
    assert [s for _, s, _ in bag.read_messages(split)] == [10**18 + k * 10**8 for k in (0, 1, 10, 11, 12)]


@pytest.mark.parametrize("kind", sorted(DAMAGED))
@pytest.mark.parametrize("command", ["info", "play"])
def test_missing_or_damaged_bags_are_one_line_errors(
    kind: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _damaged(tmp_path, kind)
    assert bag.main([command, str(path)]) == 1
    one_error_line(capsys.readouterr().err, str(path), DAMAGED[kind])


def test_damaged_messages_in_any_sample_are_bag_errors(tmp_path: Path) -> None:
    """200 bytes overwritten anywhere in a sample mcap: reading stops with a BagError naming the bag, or the
    (CDR payload) damage is not detectable: never another exception."""
    data = next((BAGS / "elongation_mcap").glob("*.mcap")).read_bytes()
    kinds = set()
    for offset in range(0, len(data) - 200, 397):
        out = tmp_path / f"at{offset}"
        shutil.copytree(BAGS / "elongation_mcap", out)
        raw = bytearray(data)
        raw[offset:offset + 200] = bytes((i * 37 + offset) % 256 for i in range(200))
        (out / "elongation_mcap.mcap").write_bytes(bytes(raw))
        try:
            for _ in bag.read_messages(out):
                pass
            kinds.add("undetected")
        except bag.BagError as exc:
            assert str(out) in str(exc)
            kinds.add("error")
    assert kinds == {"error", "undetected"}


def test_record_refuses_an_existing_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert bag.main(["record", str(tmp_path)]) == 1
    one_error_line(capsys.readouterr().err, str(tmp_path), "exists already")


def test_record_into_an_unwritable_path_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "bag"
    assert bag.main(["record", "-o", str(out), "--duration", "0.1"]) == 1
    one_error_line(capsys.readouterr().err, str(out), "cannot create the bag", "Not a directory")


# --------------------------------------------------------------------------- options (argparse)


def test_every_option_and_positional_has_help() -> None:
    top = cli.parser()
    (sub,) = [a for a in top._actions if isinstance(a, argparse._SubParsersAction)]
    assert set(sub.choices) == {"play", "record", "info"}
    for name, parser in sub.choices.items():
        for action in parser._actions:
            assert action.help and action.help != argparse.SUPPRESS, (name, action.dest)


def test_ros2_bag_option_names_parse() -> None:
    top = cli.parser()
    play = top.parse_args(["play", "b", "-l", "--start-offset", "1.5", "-r", "2", "-m", "/a:=/b", "/c:=/d", "--clock",
                           "-p", "--exclude-topics", "/tf", "-x", "scan", "-e", "pose", "-d", "0.5"])
    assert (play.loop, play.start_offset, play.rate, play.remap, play.clock, play.start_paused) == (
        True, 1.5, 2.0, ["/a:=/b", "/c:=/d"], 40.0, True,
    )
    assert (play.exclude_topics, play.exclude_regex, play.regex, play.delay) == (["/tf"], "scan", "pose", 0.5)
    assert top.parse_args(["play", "b", "--clock", "25"]).clock == 25.0
    assert top.parse_args(["play", "b"]).clock == 0.0
    rec = top.parse_args(["record", "-a", "-o", "out", "-s", "sqlite3", "--exclude-topics", "/rosout"])
    assert (rec.all_topics, rec.output, rec.storage, rec.exclude_topics) == (True, Path("out"), "sqlite3", ["/rosout"])


@pytest.mark.parametrize("argv", [
    ["play", "b", "-r", "0"], ["play", "b", "--clock", "nan"], ["play", "b", "--clock", "-1"],
    ["play", "b", "--start-offset", "-1"],
    ["play", "b", "-m", "nonsense"], ["record", "x", "-o", "y"], ["record", "-s", "rosbag1"], ["frobnicate"],
])
def test_usage_errors_are_one_line_with_status_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        bag.main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "error:" in err, err


def test_default_record_output_is_timestamped() -> None:
    assert record.default_output(datetime(2026, 1, 2, 3, 4, 5)) == Path("rosbag2_2026_01_02-03_04_05")


def test_topics_without_a_leading_slash_select_bag_topics(capsys: pytest.CaptureFixture[str]) -> None:
    with Reader(BAGS / "elongation_mcap") as reader:
        opts = bag.PlayOptions(BAGS / "elongation_mcap", topics=["start_pose", "/goal_pose"])
        assert sorted(c.topic for c in play.select_connections(reader.connections, opts)) == ["/goal_pose",
                                                                                              "/start_pose"]
        opts = bag.PlayOptions(BAGS / "elongation_mcap", exclude_topics=["start_pose"], exclude_regex="goal")
        assert [c.topic for c in play.select_connections(reader.connections, opts)] == ["/desired_length"]
        opts = bag.PlayOptions(BAGS / "elongation_mcap", topics=["nope"])
        with pytest.raises(bag.BagError, match="no messages on the selected topics"):
            play.select_connections(reader.connections, opts)
    assert "--topics /nope: not in the bag" in capsys.readouterr().err


# --------------------------------------------------------------------------- play / record with ROS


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
    one_error_line(capsys.readouterr().err, "/start_pose: no subscriber", "of --wait-timeout 0.5",
                   "start the subscribing node")


@pytest.mark.ros
def test_play_rejects_unknown_topics_and_bad_rate(capsys: pytest.CaptureFixture[str], ros_env: None) -> None:
    assert bag.main(["play", str(BAGS / "arrival_sqlite3"), "--topics", "/nope"]) == 1
    one_error_line(capsys.readouterr().err, "no messages on the selected topics", "/start_pose")
    assert bag.main(["play", str(BAGS / "arrival_sqlite3"), "--start-offset", "99"]) == 1
    one_error_line(capsys.readouterr().err, "--start-offset 99 s is past the end")
    # /start_pose has one message at 0 s: nothing left from 1 s on (with --loop this would spin forever)
    assert bag.main(["play", str(BAGS / "arrival_sqlite3"), "--topics", "start_pose", "--start-offset", "1", "-l",
                     "--wait-timeout", "0"]) == 1
    one_error_line(capsys.readouterr().err, "no message on /start_pose from --start-offset 1 s on")
    with pytest.raises(bag.BagError, match="--rate must be"):
        play.play(bag.PlayOptions(BAGS / "arrival_sqlite3", rate=0.0))


@pytest.mark.ros
def test_play_overwritten_mcap_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], ros_env: None
) -> None:
    _own_domain(monkeypatch, "play-overwritten")
    path = _damaged(tmp_path, "overwritten-mcap")
    assert bag.main(["play", str(path), "--wait-timeout", "0"]) == 1
    one_error_line(capsys.readouterr().err, str(path), "damaged bag", "too large")


@pytest.mark.ros
def test_undecodable_message_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], ros_env: None
) -> None:
    """A Float64 connection holding 3 bytes (another tool's broken writer): play and read_messages say so."""
    _own_domain(monkeypatch, "play-undecodable")
    path = tmp_path / "short"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/x", "std_msgs/msg/Float64", typestore=typestore())
        writer.write(conn, 10**18, b"\x00\x01\x00")
    for raw_cdr in ([], ["--raw-cdr"]):
        assert bag.main(["play", str(path), "--wait-timeout", "0", *raw_cdr]) == 1
        one_error_line(capsys.readouterr().err, str(path), "cannot decode the std_msgs/msg/Float64 message on /x")
    with pytest.raises(bag.BagError, match="cannot decode"):
        list(bag.read_messages(path))
    foreign = write_foreign_bag(tmp_path / "foreign", StoragePlugin.MCAP)
    with pytest.raises(bag.BagError, match=f"unknown to the rosbags typestore: {CUSTOM_STATUS}"):
        list(bag.read_messages(foreign))


@pytest.mark.ros
@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3], ids=["mcap", "sqlite3"])
def test_play_skips_topics_of_types_not_installed(
    storage: StoragePlugin, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    ros_env: None,
) -> None:
    """As rosbag2: a warning per skipped topic, the rest played; only unplayable topics: a one-line error."""
    _own_domain(monkeypatch, f"play-foreign-{storage.name}")
    path = write_foreign_bag(tmp_path / "foreign", storage)
    assert bag.main(["info", str(path)]) == 0
    assert f"/status  {CUSTOM_STATUS}  3 msgs" in capsys.readouterr().out
    assert bag.main(["play", str(path), "--rate", "50"]) == 0
    out, err = capsys.readouterr()
    assert "played 3 messages on 1 topics" in out and "Traceback" not in err
    assert f"skipping /status: its message type {CUSTOM_STATUS} is not installed" in err
    assert "skipping /tf: its message type tf2_msgs/msg/TFMessage is not installed" in err
    assert bag.main(["play", str(path), "--raw-cdr", "--topics", "status", "tf"]) == 1
    one_error_line(capsys.readouterr().err, "nothing to play", "/status", "/tf", "not installed")


@pytest.mark.ros
def test_record_for_a_duration_writes_an_empty_bag(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ros_env: None
) -> None:
    _own_domain(monkeypatch, "record-duration")
    out = tmp_path / "empty"
    assert bag.main(["record", str(out), "--duration", "0.3", "--storage", "sqlite3", "--topics", "/nothing"]) == 0
    with Reader(out) as reader:
        assert reader.message_count == 0


def test_console_script_reports_one_line(tmp_path: Path) -> None:
    """The installed ``ccc-bag`` (entry point ccc_planner.bag.cli:main): status 1, one stderr line, no traceback."""
    exe = installed_executable("ccc-bag")
    done = subprocess.run([exe, "info", str(tmp_path / "missing")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    one_error_line(done.stderr, "no such bag")


def test_info_into_a_closed_pipe_exits_141_quietly() -> None:
    """``ccc-bag info BAG | head -0``: the reader is gone before the first write; status 141, no traceback."""
    exe = installed_executable("ccc-bag")
    read_end, write_end = os.pipe()
    os.close(read_end)  # closed before ccc-bag starts, so its first write (or final flush) meets EPIPE
    try:
        done = subprocess.run([exe, "info", str(BAGS / "elongation_mcap")], stdout=write_end,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write_end)
    assert done.returncode == 141, done.stderr
    assert done.stderr == ""
