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
from pathlib import Path

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import LATCHED_QOS, VOLATILE_QOS, RosEnv, unique_namespace, wait_for, wait_for_subscribers  # noqa: E402
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime  # noqa: E402
from rosbags.rosbag2 import Reader, StoragePlugin, Writer  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from ccc_planner.ros import bag  # noqa: E402
from ccc_planner.ros.bag_types import typestore  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import demo  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

START_NS = 1_600_000_000 * 1_000_000_000
SPACING_NS = 500_000_000  # bag time between the /a messages
RATE = 2.0
CLOCK_HZ = 20.0
FLOAT = "std_msgs/msg/Float64"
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
    cmd = [sys.executable, "-m", "ccc_planner.ros.bag", "record", str(out), "--storage", "sqlite3", "-v",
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
