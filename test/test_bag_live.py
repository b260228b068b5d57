"""``ccc-bag play`` and ``ccc-bag record`` against live rclpy endpoints (no planner node involved).

play: a small bag written here is played into probe subscriptions of this process: only the ``--topics``
chosen are published, with the bag's spacing divided by ``--rate``, with the QoS the bag offered (a
transient_local subscription only matches a transient_local publisher), and with ``/clock`` starting at
the bag's start time and ending at its last message. record: a latched (transient_local) message
published *before* the recorder starts is caught, a volatile one published after its ready line too, and
the bag's metadata carries the publishers' durabilities. Messages are compared by decoded fields.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import LATCHED_QOS, VOLATILE_QOS, RosEnv, unique_namespace, wait_for, wait_for_subscribers  # noqa: E402
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime  # noqa: E402
from rosbags.rosbag2 import Reader, StoragePlugin, Writer  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from ccc_planner import bag  # noqa: E402
from ccc_planner.bag.types import typestore  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import demo  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

START_NS = 1_600_000_000 * 1_000_000_000
SPACING_NS = 500_000_000  # bag time between the /a messages
RATE = 2.0
CLOCK_HZ = 20.0
FLOAT = "std_msgs/msg/Float64"
STRING = "std_msgs/msg/String"
_T = QosTime(sec=0, nsec=0)


def _offered(durability: QosDurability) -> Qos:
    return Qos(QosHistory.KEEP_LAST, 1 if durability == QosDurability.TRANSIENT_LOCAL else 10,
               QosReliability.RELIABLE, durability, _T, _T, QosLiveliness.AUTOMATIC, _T, False)


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


def _write_bag(path: Path) -> dict[str, list[tuple[int, float]]]:
    """/a: 4 messages SPACING_NS apart; /latched (transient_local): 1; /skipped: 1. Returns what was written."""
    store = typestore()
    events = {
        "/a": [(START_NS + i * SPACING_NS, float(i)) for i in range(4)],
        "/latched": [(START_NS + SPACING_NS // 2, 10.0)],
        "/skipped": [(START_NS + SPACING_NS, 20.0)],
    }
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {
            topic: writer.add_connection(
                topic, FLOAT, typestore=store,
                offered_qos_profiles=[_offered(QosDurability.TRANSIENT_LOCAL if topic == "/latched"
                                               else QosDurability.VOLATILE)],
            )
            for topic in events
        }
        for stamp, topic, value in sorted((s, t, v) for t, evs in events.items() for s, v in evs):
            writer.write(conns[topic], stamp, store.serialize_cdr(store.types[FLOAT](data=value), FLOAT))
    return events


class Timed:
    """A probe subscription storing (monotonic receive time [s], message)."""

    def __init__(self, ros: RosEnv, msg_type: type, topic: str, qos: QoSProfile) -> None:
        self.items: list[tuple[float, object]] = []
        self._lock = threading.Lock()
        self.sub = ros.probe.create_subscription(msg_type, topic, self._store, qos)

    def _store(self, msg: object) -> None:
        with self._lock:
            self.items.append((time.monotonic(), msg))

    def snapshot(self) -> list[tuple[float, object]]:
        with self._lock:
            return list(self.items)


def test_play_topics_rate_spacing_qos_and_clock(ros: RosEnv, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str], ros_env: None) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros.domain_id))
    events = _write_bag(tmp_path / "in")
    ns = unique_namespace("play")
    a = Timed(ros, Float64, f"{ns}/a", VOLATILE_QOS)
    latched = Timed(ros, Float64, f"{ns}/latched", LATCHED_QOS)  # matches only a transient_local publisher
    skipped = Timed(ros, Float64, f"{ns}/skipped", VOLATILE_QOS)
    clock_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
    clock = Timed(ros, Clock, f"{ns}/clock", clock_qos)
    args = ["play", str(tmp_path / "in"), "--rate", str(RATE), "--clock", str(CLOCK_HZ), "--topics", "/a", "/latched",
            "--ros-args", "-r", f"/a:={ns}/a", "-r", f"/latched:={ns}/latched", "-r", f"/skipped:={ns}/skipped",
            "-r", f"/clock:={ns}/clock"]
    try:
        assert bag.main(args) == 0, capsys.readouterr().out
        assert "played 5 messages on 2 topics" in capsys.readouterr().out
        assert wait_for(lambda: len(a.snapshot()) == 4 and latched.snapshot())
        time.sleep(0.2)
        got_a = a.snapshot()
        assert [m.data for _, m in got_a] == [v for _, v in events["/a"]]
        assert [m.data for _, m in latched.snapshot()] == [10.0]
        assert skipped.snapshot() == [], "--topics did not filter"
        # original spacing / rate: 3 gaps of 0.5 s bag time = 0.75 s wall at rate 2 (1.5 s at rate 1, ~0 unpaced)
        span = got_a[-1][0] - got_a[0][0]
        nominal = 3 * SPACING_NS / 1e9 / RATE
        assert 0.8 * nominal <= span <= nominal + 0.55, f"/a span {span:.3f} s, nominal {nominal:.3f} s"
        # /clock: from the bag start (sent before anything else), never backwards, ending at the last
        # message's stamp or one tick past it
        ticks = [m.clock.sec * 1_000_000_000 + m.clock.nanosec for _, m in clock.snapshot()]
        assert ticks and ticks[0] == START_NS
        assert all(x <= y for x, y in zip(ticks, ticks[1:])), " ".join(f"{(t - START_NS) / 1e6:.1f}" for t in ticks)
        assert events["/a"][-1][0] <= ticks[-1] < events["/a"][-1][0] + 2e9 / CLOCK_HZ * RATE
        first_a_wall = got_a[0][0]
        assert any(t <= first_a_wall for t, _ in clock.snapshot()), "no /clock before the first message"
        assert len(ticks) >= 0.5 * CLOCK_HZ * nominal, f"only {len(ticks)} /clock ticks"
    finally:
        for t in (a, latched, skipped, clock):
            ros.destroy_subscription(t.sub)


def test_record_catches_latched_and_matches_durability(ros: RosEnv, tmp_path: Path, ros_env: None) -> None:
    ns = unique_namespace("rec")
    latched_pub = ros.probe.create_publisher(Float64, f"{ns}/latched", LATCHED_QOS)
    vol_pub = ros.probe.create_publisher(Float64, f"{ns}/vol", VOLATILE_QOS)
    latched_pub.publish(Float64(data=42.0))  # before the recorder exists: only transient_local delivers it
    out = tmp_path / "rec"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_PYTHON_CHECK_FIELDS="1", PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "ccc_planner.bag", "record", str(out), "--storage", "sqlite3", "-v",
           "--topics", f"{ns}/latched", f"{ns}/vol"]
    rec = demo.Proc("ccc-bag record", cmd, env)
    try:
        rec.wait_until(lambda: rec.count(lambda line: "ready: recording all 2 topics" in line) > 0, "ready line")
        assert wait_for_subscribers(vol_pub)
        vol_pub.publish(Float64(data=7.0))
        rec.wait_until(lambda: rec.count(lambda line: line.endswith(f"on {ns}/vol")) > 0, "the volatile message")
        rec.wait_until(lambda: rec.count(lambda line: line.endswith(f"on {ns}/latched")) > 0, "the latched message")
    finally:
        status = rec.stop()
        ros.run_in_executor(lambda: (ros.probe.destroy_publisher(latched_pub), ros.probe.destroy_publisher(vol_pub)))
    assert status == 0, rec.output()
    lines = rec.output()
    assert f"recording {ns}/latched (std_msgs/msg/Float64, reliable, transient_local)" in lines, lines
    assert f"recording {ns}/vol (std_msgs/msg/Float64, reliable, volatile)" in lines, lines
    with Reader(out) as reader:
        durability = {c.topic: c.ext.offered_qos_profiles[0].durability for c in reader.connections}
        assert durability == {f"{ns}/latched": QosDurability.TRANSIENT_LOCAL, f"{ns}/vol": QosDurability.VOLATILE}
    assert list(out.glob("*.db3")), "--storage sqlite3 did not write a .db3 file"
    data = {t: [bag.message_fields(m)["data"] for tt, _, m in bag.read_messages(out) if tt == t]
            for t in (f"{ns}/latched", f"{ns}/vol")}
    assert data == {f"{ns}/latched": [42.0], f"{ns}/vol": [7.0]}


# --------------------------------------------------------------------------- ros2 bag behaviour (issue 14)


def _write_topics(path: Path, topics: dict[str, tuple[str, list[int]]], best_effort: Sequence[str] = ()) -> None:
    """A bag with ``topic -> (type, bag stamps [ns])``; Float64 data = the index, String data = "s<index>"."""
    store = typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for topic, (msgtype, _) in topics.items():
            offered = _offered(QosDurability.VOLATILE)
            if topic in best_effort:
                offered = offered._replace(reliability=QosReliability.BEST_EFFORT)
            conns[topic] = writer.add_connection(topic, msgtype, typestore=store, offered_qos_profiles=[offered])
        events = sorted((s, t, i) for t, (_, stamps) in topics.items() for i, s in enumerate(stamps))
        for stamp, topic, i in events:
            msgtype = topics[topic][0]
            fields = {"data": float(i)} if msgtype == FLOAT else {"data": f"s{i}"}
            writer.write(conns[topic], stamp, store.serialize_cdr(store.types[msgtype](**fields), msgtype))


def _play_in_thread(args: list[str]) -> tuple[threading.Thread, list[int]]:
    status: list[int] = []
    thread = threading.Thread(target=lambda: status.append(bag.main(args)), daemon=True)
    thread.start()
    return thread, status


def test_play_publishes_unheard_topics_and_waits_only_for_planner_inputs(
    ros: RosEnv, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], ros_env: None
) -> None:
    """An ``-a`` recording: /scan, /rosout-like topics nobody listens to are played, not waited for (was: no
    subscriber after --wait-timeout, exit 1); the planner input (remapped with -m) is waited for and delivered."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros.domain_id))
    ns = unique_namespace("unheard")
    stamps = [START_NS + i * 10_000_000 for i in range(3)]
    _write_topics(tmp_path / "in", {"/scan": (STRING, stamps), "/parameter_events_like": (FLOAT, stamps),
                                    "/desired_length": (FLOAT, stamps)})
    got = Timed(ros, Float64, f"{ns}/desired_length", VOLATILE_QOS)
    try:
        args = ["play", str(tmp_path / "in"), "--wait-timeout", "5", "-m", f"/desired_length:={ns}/desired_length",
                "/scan:=" + f"{ns}/scan", "/parameter_events_like:=" + f"{ns}/parameter_events_like"]
        t0 = time.monotonic()
        assert bag.main(args) == 0, capsys.readouterr()
        assert time.monotonic() - t0 < 4.0
        assert "played 9 messages on 3 topics" in capsys.readouterr().out
        assert wait_for(lambda: len(got.snapshot()) == 3)
        assert [m.data for _, m in got.snapshot()] == [0.0, 1.0, 2.0]
    finally:
        ros.destroy_subscription(got.sub)


@pytest.mark.parametrize("mismatch", ["type", "qos"])
def test_play_reports_type_and_qos_mismatch(
    mismatch: str, ros: RosEnv, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    ros_env: None,
) -> None:
    """desired_length as std_msgs/String, or offered best effort to a reliable subscriber: said so, not
    "no subscriber"."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros.domain_id))
    ns = unique_namespace("mismatch")
    msgtype = STRING if mismatch == "type" else FLOAT
    _write_topics(tmp_path / "in", {"/desired_length": (msgtype, [START_NS])},
                  best_effort=["/desired_length"] if mismatch == "qos" else [])
    sub = Timed(ros, Float64, f"{ns}/desired_length", VOLATILE_QOS)  # reliable
    try:
        t0 = time.monotonic()
        assert bag.main(["play", str(tmp_path / "in"), "--wait-timeout", "20",
                         "-m", f"/desired_length:={ns}/desired_length"]) == 1
        assert time.monotonic() - t0 < 15, "a mismatch is reported once seen, not after --wait-timeout"
        err = capsys.readouterr().err
        (line,) = [e for e in err.splitlines() if e.startswith("ccc-bag: error:")]
        assert "Traceback" not in err and "no subscriber" not in line, err
        if mismatch == "type":
            assert "type mismatch: the bag has std_msgs/msg/String, its subscriber expects std_msgs/msg/Float64" in line
        else:
            assert "QoS mismatch: the bag's publisher offers best_effort/volatile" in line
            assert "requests reliable/volatile" in line
    finally:
        ros.destroy_subscription(sub.sub)


def test_play_start_offset_loop_and_sigint(ros: RosEnv, tmp_path: Path, ros_env: None) -> None:
    """--start-offset skips the bag's first second; --loop replays until SIGINT, which then exits 0."""
    ns = unique_namespace("loop")
    _write_topics(tmp_path / "in", {"/a": (FLOAT, [START_NS + i * 500_000_000 for i in range(4)])})
    got = Timed(ros, Float64, f"{ns}/a", VOLATILE_QOS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_PYTHON_CHECK_FIELDS="1", PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "ccc_planner.bag", "play", str(tmp_path / "in"), "-l", "--start-offset", "1",
           "-r", "10", "--remap", f"/a:={ns}/a"]
    proc = demo.Proc("ccc-bag play", cmd, env)
    try:
        assert wait_for(lambda: len(got.snapshot()) >= 7, timeout=20), proc.output()
    finally:
        status = proc.stop()
        ros.destroy_subscription(got.sub)
    assert status == 0, proc.output()
    data = [m.data for _, m in got.snapshot()]  # /a is not waited for: the first pass may be cut short
    first = data.index(2.0)
    assert data[first:first + 6] == [2.0, 3.0] * 3, data  # stamps 1.0 s and 1.5 s in; 0 s and 0.5 s skipped
    assert set(data) == {2.0, 3.0}, data
    assert "interrupted after" in proc.output()


def test_play_start_paused_resumes_by_service(ros: RosEnv, tmp_path: Path, ros_env: None) -> None:
    from std_srvs.srv import Trigger

    ns = unique_namespace("paused")
    _write_topics(tmp_path / "in", {"/a": (FLOAT, [START_NS, START_NS + 100_000_000])})
    got = Timed(ros, Float64, f"{ns}/a", VOLATILE_QOS)
    node_name = f"player{os.getpid()}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_PYTHON_CHECK_FIELDS="1", PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "ccc_planner.bag", "play", str(tmp_path / "in"), "-p", "-m", f"/a:={ns}/a",
           "--ros-args", "-r", f"__node:={node_name}"]
    proc = demo.Proc("ccc-bag play", cmd, env)
    try:
        proc.wait_until(lambda: proc.count(lambda line: f"paused: call /{node_name}/resume" in line) > 0, "paused")
        assert wait_for(lambda: got.sub.get_publisher_count() > 0), "the player's /a publisher never matched"
        time.sleep(0.3)
        assert got.snapshot() == [], "played while paused"
        response = ros.call(Trigger, f"/{node_name}/resume", Trigger.Request())
        assert response.success and response.message == "playing"
        assert wait_for(lambda: len(got.snapshot()) == 2), proc.output()
        assert proc.popen.wait(timeout=20) == 0, proc.output()
    finally:
        proc.stop()
        ros.destroy_subscription(got.sub)


def test_record_sim_time_never_writes_time_zero(ros: RosEnv, tmp_path: Path, ros_env: None) -> None:
    """--use-sim-time: a message received before the first /clock is stamped with that /clock (was: 0, a bag
    of 54 years); -a with --exclude-topics and -o."""
    ns = unique_namespace("simrec")
    clock_pub = ros.probe.create_publisher(Clock, f"{ns}/clock", VOLATILE_QOS)
    diag = ros.probe.create_publisher(Float64, f"{ns}/diag", VOLATILE_QOS)
    other = ros.probe.create_publisher(Float64, f"{ns}/other", VOLATILE_QOS)
    out = tmp_path / "rec"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_PYTHON_CHECK_FIELDS="1", PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "ccc_planner.bag", "record", "-o", str(out), "-a", "--use-sim-time", "-v",
           "--exclude-topics", f"{ns}/other", "--exclude-regex", "rosout|parameter_events|clock",
           "--ros-args", "-r", f"/clock:={ns}/clock"]
    rec = demo.Proc("ccc-bag record", cmd, env)
    try:
        rec.wait_until(lambda: rec.count(lambda line: line.startswith(f"ccc-bag: recording {ns}/diag")) > 0, "diag")
        assert wait_for_subscribers(diag) and wait_for_subscribers(clock_pub)
        diag.publish(Float64(data=1.0))  # before any /clock
        other.publish(Float64(data=5.0))
        time.sleep(0.3)
        clock = Clock()
        clock.clock.sec = 1000
        clock_pub.publish(clock)
        rec.wait_until(lambda: rec.count(lambda line: line.endswith(f"on {ns}/diag")) > 0, "the early message")
        diag.publish(Float64(data=2.0))
        rec.wait_until(lambda: rec.count(lambda line: line == f"ccc-bag: message 2 on {ns}/diag") > 0, "2nd message")
    finally:
        status = rec.stop()
        ros.run_in_executor(lambda: [ros.probe.destroy_publisher(p) for p in (clock_pub, diag, other)])
    assert status == 0, rec.output()
    with Reader(out) as reader:
        assert {c.topic for c in reader.connections} == {f"{ns}/diag"}, rec.output()
        assert reader.start_time >= 1000 * 10**9 and reader.duration < 10**9
    stamps = [(s, bag.message_fields(m)["data"]) for _, s, m in bag.read_messages(out)]
    assert [d for _, d in stamps] == [1.0, 2.0] and all(s >= 1000 * 10**9 for s, _ in stamps), stamps
