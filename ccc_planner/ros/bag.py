"""``ccc-bag``: play and record rosbag2 bags with rclpy and the ``rosbags`` library (no ``ros2`` CLI needed).

Subcommands::

    ccc-bag play BAG [--rate R] [--clock HZ] [--topics T ...] [--wait-timeout S] [--raw-cdr]
    ccc-bag record OUT [--topics T ...] [--storage mcap|sqlite3] [--duration S] [--use-sim-time] [-v]
    ccc-bag info BAG

Anything after ``--ros-args`` goes to ``rclpy.init`` (e.g. ``-r /start_pose:=/ns/start_pose``).

play
    Publishes the bag's messages in bag-time order with their original spacing divided by ``--rate``.
    Each topic's QoS comes from the offered profiles stored in the bag (reliability, durability, history,
    depth; default reliable / volatile / keep-last 10). Before the first message it waits (up to
    ``--wait-timeout`` s) until every played topic has a subscriber, since messages sent before matching are
    lost. With ``--clock HZ`` it also publishes ``/clock`` (rosgraph_msgs/Clock) from bag time at HZ
    (wall-clock rate): it waits for a ``/clock`` subscriber, sends the bag start time first and only then
    plays, so ``use_sim_time`` nodes (whose clock reads 0 until the first /clock) follow the bag. Messages are
    decoded with rosbags and converted field by field into rclpy messages (``--raw-cdr``: rclpy deserializes
    the stored CDR bytes directly).

record
    Records topics (default: the planner node's outputs ``path``, ``changeover_markers``, ``trajectory`` —
    relative names, resolved under the recorder's namespace, e.g. ``--ros-args -r __ns:=/robot`` — and
    ``/diagnostics``) into a new bag. A topic is subscribed as soon as a publisher is discovered, with the
    publishers' reliability and durability (transient_local when every publisher is, so a latched ``path``
    is caught), and the publishers' offered QoS profiles are written into the bag's metadata. Messages are
    stored as received (serialized CDR) with the receive time of the recorder's clock (system time, or
    ``/clock`` with ``--use-sim-time``). Stops on SIGINT or after ``--duration`` seconds; exit status 0.
    Prints ``ccc-bag record: ready`` once every requested topic is subscribed and matched.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer, WriterError

from ccc_planner.ros.bag_types import typestore

PROG = "ccc-bag"
#: Default output topics of ccc_planner_node (relative ones resolve under the recorder's namespace).
DEFAULT_RECORD_TOPICS = ("path", "changeover_markers", "trajectory", "/diagnostics")
#: Input topics of ccc_planner_node (what the sample bags hold), in the node's namespace.
INPUT_TOPICS = ("start_pose", "goal_pose", "desired_length", "desired_arrival_time")
DEFAULT_DEPTH = 10
#: Depth of the recorder's subscriptions (keep-last): enough to buffer bursts between executor spins.
RECORD_DEPTH = 100
#: Seconds between graph queries for not yet subscribed topics while recording.
DISCOVERY_PERIOD = 0.1
#: Seconds waited after all subscribers matched (and after the first /clock) before the first message,
#: so that the subscribing side has matched the new publishers too.
SETTLE_TIME = 0.3
NS_PER_S = 1_000_000_000
_INFINITE_NS = 0x7FFFFFFFFFFFFFFF


def _log(text: str) -> None:
    print(f"{PROG}: {text}", flush=True)


# --------------------------------------------------------------------------- QoS


def qos_from_offered(profiles: Sequence[Qos]) -> Any:
    """An rclpy QoSProfile that matches every offered profile of a topic (from a bag's metadata).

    Reliable (resp. transient_local) only when all profiles are; depth is the largest keep-last depth.
    No profiles: reliable, volatile, keep-last ``DEFAULT_DEPTH``. Deadline, lifespan and liveliness are
    left at their defaults.
    """
    profiles = list(profiles)
    best_effort = any(p.reliability == QosReliability.BEST_EFFORT for p in profiles)
    latched = bool(profiles) and all(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)
    depth = max((p.depth for p in profiles if p.history == QosHistory.KEEP_LAST and p.depth > 0), default=DEFAULT_DEPTH)
    return _keep_last_qos(depth, reliable=not best_effort, latched=latched)


def _keep_last_qos(depth: int, reliable: bool, latched: bool) -> Any:
    """An rclpy keep-last QoSProfile: reliable or best effort, transient_local or volatile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _qos_time(duration: Any) -> QosTime:
    ns = min(int(duration.nanoseconds), _INFINITE_NS)
    sec, nsec = divmod(ns, NS_PER_S)
    return QosTime(sec=sec, nsec=nsec)


def _enum_by_name(enum_cls: Any, policy: Any) -> Any:
    return enum_cls.__members__.get(getattr(policy, "name", ""), enum_cls.UNKNOWN)


def qos_to_rosbags(profile: Any) -> Qos:
    """A rosbags ``Qos`` (for a bag's offered_qos_profiles) from an rclpy QoSProfile (durations in ns)."""
    return Qos(
        history=_enum_by_name(QosHistory, profile.history),
        depth=int(profile.depth),
        reliability=_enum_by_name(QosReliability, profile.reliability),
        durability=_enum_by_name(QosDurability, profile.durability),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=_enum_by_name(QosLiveliness, profile.liveliness),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def recording_qos(profiles: Sequence[Any]) -> Any:
    """Subscription QoS for recording a topic offered with the rclpy QoSProfiles ``profiles``."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    reliable = bool(profiles) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return _keep_last_qos(RECORD_DEPTH, reliable=reliable, latched=latched)


# --------------------------------------------------------------------------- messages


def message_class(msgtype: str) -> type:
    """The rclpy message class of a ROS type name such as ``nav_msgs/msg/Path``.

    Raises:
        ImportError: the interface package is not importable (not built / not sourced).
    """
    package, _, name = msgtype.replace("/msg/", "/").partition("/")
    module = importlib.import_module(f"{package}.msg")
    return getattr(module, name)


def _nested_class(ns_type: Any) -> type:
    return getattr(importlib.import_module(".".join(ns_type.namespaces)), ns_type.name)


def _convert_basic(value: Any, typename: str) -> Any:
    if typename == "octet":
        return bytes([int(value)]) if not isinstance(value, bytes) else value
    if typename in ("float", "double", "long double"):
        return float(value)
    if typename == "boolean":
        return bool(value)
    if typename == "char":
        return str(value) if isinstance(value, str) else chr(int(value))
    return int(value)


def _convert_value(value: Any, slot_type: Any) -> Any:
    """Convert one rosbags field value to what rclpy accepts for a field of rosidl type ``slot_type``."""
    from rosidl_parser.definition import AbstractGenericString, AbstractNestedType, BasicType, NamespacedType

    if isinstance(slot_type, NamespacedType):
        return to_rclpy(value, _nested_class(slot_type))
    if isinstance(slot_type, AbstractGenericString):
        return str(value)
    if isinstance(slot_type, BasicType):
        return _convert_basic(value, slot_type.typename)
    if isinstance(slot_type, AbstractNestedType):
        inner = slot_type.value_type
        if isinstance(inner, BasicType) and inner.typename == "octet":
            return bytes(bytearray(int(v) for v in value))
        return [_convert_value(v, inner) for v in value]
    raise TypeError(f"unsupported field type {slot_type!r}")


def to_rclpy(obj: Any, msg_cls: type) -> Any:
    """Field-by-field conversion of a rosbags-decoded message into an instance of rclpy class ``msg_cls``."""
    msg = msg_cls()
    names = list(msg_cls.get_fields_and_field_types())
    for name, slot_type in zip(names, msg_cls.SLOT_TYPES):
        setattr(msg, name, _convert_value(getattr(obj, name), slot_type))
    return msg


def decode_for_rclpy(raw: bytes, msgtype: str, msg_cls: type, raw_cdr: bool = False) -> Any:
    """An rclpy message from a bag's CDR bytes: via rosbags + field conversion, or rclpy's own CDR decoder."""
    if raw_cdr:
        from rclpy.serialization import deserialize_message

        return deserialize_message(bytes(raw), msg_cls)
    return to_rclpy(typestore().deserialize_cdr(raw, msgtype), msg_cls)


def message_fields(msg: Any) -> Any:
    """Plain-Python view of a message (rclpy or rosbags): nested dicts, lists, numbers, strings.

    Arrays (numpy, ``array.array``, ``bytes``) become lists; a one-byte ``bytes`` (an rclpy ``byte``
    field) becomes an int, as rosbags decodes it. Use it to compare decoded fields, never raw CDR bytes.
    """
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_fields(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if dataclasses.is_dataclass(msg):  # rosbags: the typestore knows the fields (constants are not fields)
        _, fields = typestore().fielddefs[msg.__msgtype__]
        return {name: message_fields(getattr(msg, name)) for name, _ in fields}
    if isinstance(msg, bytes | bytearray):
        return msg[0] if len(msg) == 1 else list(msg)
    if isinstance(msg, str):
        return msg
    if hasattr(msg, "tolist"):
        return msg.tolist()
    if isinstance(msg, list | tuple) or hasattr(msg, "typecode"):
        return [message_fields(v) for v in msg]
    return msg


def read_messages(bag: str | Path, topics: Sequence[str] = ()) -> Iterator[tuple[str, int, Any]]:
    """``(topic, bag timestamp [ns], rosbags message)`` of a bag in time order, optionally only ``topics``."""
    store = typestore()
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if not topics or c.topic in topics]
        for conn, stamp, raw in reader.messages(connections=conns):
            yield conn.topic, stamp, store.deserialize_cdr(raw, conn.msgtype)


# --------------------------------------------------------------------------- rclpy set-up


@dataclass
class RosSession:
    """An rclpy context and one node in it (created by :func:`ros_session`)."""

    context: Any
    node: Any
    executor: Any = None

    def close(self) -> None:
        """Destroy the node and shut the context down (idempotent)."""
        import rclpy

        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def ros_session(node_name: str, ros_args: Sequence[str], parameters: Sequence[Any] = ()) -> RosSession:
    """Initialise a fresh rclpy context (with ``ros_args``) and create ``node_name`` in it."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    # Python's own SIGINT handling (KeyboardInterrupt) or ours (record) stays in charge, not rclpy's
    rclpy.init(args=[PROG, *ros_args], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(f"{node_name}_{os.getpid()}", context=context, parameter_overrides=list(parameters))
    return RosSession(context=context, node=node)


def _wait(predicate: Any, timeout: float, context: Any, poll: float = 0.01) -> bool:
    deadline = time.monotonic() + timeout
    while context.ok():
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll)
    return False


# --------------------------------------------------------------------------- play


@dataclass
class PlayOptions:
    """Options of ``ccc-bag play`` (rate: bag seconds per wall second; clock_hz: 0 = no /clock)."""

    bag: Path
    rate: float = 1.0
    clock_hz: float = 0.0
    topics: list[str] = field(default_factory=list)
    wait_timeout: float = 10.0
    raw_cdr: bool = False
    verbose: bool = False


@dataclass
class _Topic:
    msgtype: str
    msg_cls: type
    publisher: Any


def _topic_profiles(connections: Sequence[Connection]) -> dict[str, list[Qos]]:
    profiles: dict[str, list[Qos]] = {}
    for conn in connections:
        profiles.setdefault(conn.topic, []).extend(getattr(conn.ext, "offered_qos_profiles", []))
    return profiles


def _make_publishers(node: Any, connections: Sequence[Connection]) -> dict[str, _Topic]:
    profiles = _topic_profiles(connections)
    topics: dict[str, _Topic] = {}
    for conn in connections:
        if conn.topic not in topics:
            cls = message_class(conn.msgtype)
            pub = node.create_publisher(cls, conn.topic, qos_from_offered(profiles[conn.topic]))
            topics[conn.topic] = _Topic(conn.msgtype, cls, pub)
    return topics


def _wait_for_subscribers(publishers: Sequence[Any], timeout: float, context: Any) -> list[str]:
    """Names of the publishers' topics that still have no subscriber after ``timeout`` s."""
    if timeout <= 0:
        return []
    _wait(lambda: all(p.get_subscription_count() > 0 for p in publishers), timeout, context)
    return [p.topic_name for p in publishers if p.get_subscription_count() == 0]


class _ClockPublisher:
    """Publishes ``/clock`` = bag start + elapsed wall time x rate, every 1 / hz wall seconds."""

    def __init__(self, node: Any, hz: float, bag_start_ns: int, rate: float) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        self._cls = Clock
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=DEFAULT_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.publisher = node.create_publisher(Clock, "/clock", qos)
        self.period = 1.0 / hz
        self.bag_start_ns = bag_start_ns
        self.rate = rate
        self.wall_start = time.monotonic()
        self.next_tick = self.wall_start
        self.last_ns = 0

    def start(self) -> None:
        """Restart wall time at the bag start and publish it."""
        self.wall_start = time.monotonic()
        self.next_tick = self.wall_start
        self.tick(self.wall_start)

    def bag_time(self, wall: float) -> int:
        """Bag time [ns] at monotonic wall time ``wall`` [s]."""
        return self.bag_start_ns + round((wall - self.wall_start) * self.rate * NS_PER_S)

    def publish(self, bag_ns: int) -> None:
        """Publish ``/clock`` = ``bag_ns`` [ns], never earlier than a value already published.

        Sim time must not jump backwards (nodes treat that as a reset): a tick may run slightly past a
        message's bag time, so the final "clock = last message" publication is clamped to what was sent.
        """
        bag_ns = max(int(bag_ns), self.last_ns)
        self.last_ns = bag_ns
        msg = self._cls()
        msg.clock.sec, msg.clock.nanosec = divmod(bag_ns, NS_PER_S)
        self.publisher.publish(msg)

    def tick(self, now: float) -> None:
        """Publish the clock if a tick is due at monotonic time ``now`` and schedule the next one."""
        if now >= self.next_tick:
            self.publish(self.bag_time(now))
            self.next_tick = max(self.next_tick + self.period, now)


def _sleep_until(due: float, clock: _ClockPublisher | None, context: Any) -> bool:
    """Sleep until monotonic time ``due`` [s], ticking the clock; False if the context was shut down."""
    while context.ok():
        now = time.monotonic()
        if clock is not None:
            clock.tick(now)
        if now >= due:
            return True
        wake = min(due, clock.next_tick) if clock is not None else due
        time.sleep(max(0.0, min(wake - now, 0.05)))
    return False


def _prepare_clock(session: RosSession, opts: PlayOptions, start_ns: int) -> _ClockPublisher | None:
    if opts.clock_hz <= 0:
        return None
    clock = _ClockPublisher(session.node, opts.clock_hz, start_ns, opts.rate)
    if _wait_for_subscribers([clock.publisher], opts.wait_timeout, session.context):
        _log(f"warning: no /clock subscriber after {opts.wait_timeout:g} s (is any node using use_sim_time?)")
    return clock


def _decoded(reader: Reader, conns: list[Connection], topics: dict[str, _Topic], raw_cdr: bool) -> Iterator[Any]:
    """``(topic, bag stamp [ns], rclpy message)`` in bag-time order, decoded ahead of publication."""
    for conn, stamp, raw in reader.messages(connections=conns):
        topic = topics[conn.topic]
        yield conn.topic, stamp, decode_for_rclpy(raw, topic.msgtype, topic.msg_cls, raw_cdr)


def _settle(clock: _ClockPublisher | None, start_ns: int) -> None:
    """Give the subscribing side SETTLE_TIME s to match; sim time stays at the bag start meanwhile."""
    for _ in range(3):
        if clock is not None:
            clock.publish(start_ns)
        time.sleep(SETTLE_TIME / 3)


def _play_messages(
    session: RosSession,
    reader: Reader,
    conns: list[Connection],
    topics: dict[str, _Topic],
    opts: PlayOptions,
    clock: _ClockPublisher | None,
) -> int:
    start_ns = reader.start_time
    messages = _decoded(reader, conns, topics, opts.raw_cdr)
    upcoming = next(messages, None)  # decoding the first message warms up rosbags' and rclpy's type support
    _settle(clock, start_ns)
    if clock is not None:
        clock.start()
    wall_start = clock.wall_start if clock is not None else time.monotonic()
    count, last_ns = 0, start_ns
    while upcoming is not None:
        name, stamp, msg = upcoming
        if not _sleep_until(wall_start + max(0, stamp - start_ns) / NS_PER_S / opts.rate, clock, session.context):
            _log("interrupted")
            return 130
        topics[name].publisher.publish(msg)
        count, last_ns = count + 1, max(last_ns, stamp)
        if opts.verbose:
            _log(f"{(stamp - start_ns) / NS_PER_S:+.3f} s (bag) {name}")
        upcoming = next(messages, None)
    if clock is not None:
        clock.publish(last_ns)
    _wait_for_delivery([t.publisher for t in topics.values()])
    _log(f"played {count} messages on {len(topics)} topics")
    return 0


#: Longest wait (s) at the end of playback for reliable subscribers to acknowledge every message.
DELIVERY_TIMEOUT = 5.0


def _wait_for_delivery(publishers: Sequence[Any]) -> None:
    """Block until reliable subscribers have acknowledged what was published: the process exits right
    after playing, and a reliable message still in flight when its publisher goes would be lost."""
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy

    for pub in publishers:
        if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE and not pub.wait_for_all_acked(
            Duration(seconds=DELIVERY_TIMEOUT)
        ):
            _log(f"warning: not every message on {pub.topic_name} was acknowledged within {DELIVERY_TIMEOUT:g} s")


def play(opts: PlayOptions, ros_args: Sequence[str] = ()) -> int:
    """Play a bag (see the module doc); returns the exit status (0 ok, 1 error, 130 interrupted)."""
    if opts.rate <= 0 or not math.isfinite(opts.rate):
        _log(f"--rate must be finite and > 0, got {opts.rate}")
        return 1
    with Reader(opts.bag) as reader:
        conns = [c for c in reader.connections if not opts.topics or c.topic in opts.topics]
        if not conns:
            _log(f"{opts.bag}: no messages on the selected topics {opts.topics or '(all)'}")
            return 1
        session = ros_session("ccc_bag_player", ros_args)
        try:
            topics = _make_publishers(session.node, conns)
            clock = _prepare_clock(session, opts, reader.start_time)
            missing = _wait_for_subscribers([t.publisher for t in topics.values()], opts.wait_timeout, session.context)
            if missing:
                _log(
                    f"no subscriber on {', '.join(missing)} after {opts.wait_timeout:g} s: its messages would be lost; "
                    "start the subscribing node first (or --wait-timeout 0 to play anyway)"
                )
                return 1
            return _play_messages(session, reader, conns, topics, opts, clock)
        except KeyboardInterrupt:
            _log("interrupted")
            return 130
        finally:
            session.close()


# --------------------------------------------------------------------------- record


@dataclass
class _Recorded:
    connection: Connection
    subscription: Any
    count: int = 0


class Recorder:
    """Subscribes requested topics once their publishers appear and writes every message into a Writer."""

    def __init__(self, session: RosSession, writer: Writer, topics: Sequence[str], verbose: bool = False) -> None:
        """``topics`` may be relative (resolved under the session node's namespace)."""
        self.session = session
        self.writer = writer
        self.verbose = verbose
        self.pending = [session.node.resolve_topic_name(t) for t in topics]
        self.recorded: dict[str, _Recorded] = {}

    def discover(self) -> None:
        """Subscribe every pending topic that now has a publisher (with matching reliability / durability)."""
        node = self.session.node
        for topic in list(self.pending):
            infos = node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = infos[0].topic_type
            if any(i.topic_type != msgtype for i in infos):
                _log(f"warning: {topic} is published with several types; recording {msgtype}")
            self.pending.remove(topic)
            try:
                self._subscribe(topic, msgtype, [i.qos_profile for i in infos if i.topic_type == msgtype])
            except (ImportError, AttributeError, KeyError) as exc:
                _log(f"warning: cannot record {topic} ({msgtype}): {exc}")

    def _subscribe(self, topic: str, msgtype: str, profiles: list[Any]) -> None:
        offered = [qos_to_rosbags(p) for p in profiles]
        conn = self.writer.add_connection(topic, msgtype, typestore=typestore(), offered_qos_profiles=offered)
        qos = recording_qos(profiles)
        sub = self.session.node.create_subscription(
            message_class(msgtype), topic, lambda raw, t=topic: self._store(t, raw), qos, raw=True
        )
        self.recorded[topic] = _Recorded(conn, sub)
        _log(f"recording {topic} ({msgtype}, {qos.reliability.name.lower()}, {qos.durability.name.lower()})")

    def _store(self, topic: str, raw: bytes) -> None:
        rec = self.recorded[topic]
        self.writer.write(rec.connection, self.session.node.get_clock().now().nanoseconds, raw)
        rec.count += 1
        if self.verbose:
            _log(f"message {rec.count} on {topic}")

    def ready(self) -> bool:
        """Every requested topic is subscribed and its subscription matched by a publisher."""
        return not self.pending and all(r.subscription.get_publisher_count() > 0 for r in self.recorded.values())

    def total(self) -> int:
        """Number of messages written so far."""
        return sum(r.count for r in self.recorded.values())


@dataclass
class RecordOptions:
    """Options of ``ccc-bag record`` (duration in seconds of wall time; 0 = until SIGINT)."""

    out: Path
    topics: list[str] = field(default_factory=lambda: list(DEFAULT_RECORD_TOPICS))
    storage: str = "mcap"
    duration: float = 0.0
    use_sim_time: bool = False
    verbose: bool = False


class _StopFlag:
    """Set by SIGINT / SIGTERM (handlers installed explicitly: a background job may inherit SIGINT ignored)."""

    def __init__(self) -> None:
        self.stopped = False
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._stop)

    def _stop(self, signum: int, frame: Any) -> None:
        self.stopped = True

    def restore(self) -> None:
        """Put the previous signal handlers back."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _record_loop(recorder: Recorder, duration: float) -> None:
    import rclpy.executors

    session = recorder.session
    executor = rclpy.executors.SingleThreadedExecutor(context=session.context)
    executor.add_node(session.node)
    session.executor = executor
    deadline = time.monotonic() + duration if duration > 0 else math.inf
    next_discovery = 0.0
    announced = False
    stop = _StopFlag()
    try:
        while session.context.ok() and not stop.stopped and time.monotonic() < deadline:
            if recorder.pending and time.monotonic() >= next_discovery:
                recorder.discover()
                next_discovery = time.monotonic() + DISCOVERY_PERIOD
            if not announced and recorder.ready():
                _log(f"ready: recording all {len(recorder.recorded)} topics")
                announced = True
            executor.spin_once(timeout_sec=0.02)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        stop.restore()


def record(opts: RecordOptions, ros_args: Sequence[str] = ()) -> int:
    """Record topics into a new bag at ``opts.out`` (see the module doc); returns the exit status."""
    from rclpy.parameter import Parameter

    storage = StoragePlugin.MCAP if opts.storage == "mcap" else StoragePlugin.SQLITE3
    try:
        writer = Writer(opts.out, version=9, storage_plugin=storage)
    except WriterError as exc:
        _log(str(exc))
        return 1
    params = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if opts.use_sim_time else []
    session = ros_session("ccc_bag_recorder", ros_args, params)
    writer.open()
    recorder = Recorder(session, writer, opts.topics, opts.verbose)
    try:
        _record_loop(recorder, opts.duration)
    finally:
        writer.close()
        session.close()
    if recorder.pending:
        _log(f"never saw a publisher on {', '.join(recorder.pending)}")
    _log(f"wrote {recorder.total()} messages on {len(recorder.recorded)} topics to {opts.out}")
    return 0


# --------------------------------------------------------------------------- info


def info(bag: Path) -> int:
    """Print a bag's storage, time range, topics, message counts and offered QoS; returns 0."""
    with Reader(bag) as reader:
        print(f"bag:      {bag}")
        print(f"duration: {reader.duration / NS_PER_S:.3f} s from {reader.start_time / NS_PER_S:.3f} s (bag time)")
        print(f"messages: {reader.message_count}")
        for conn in reader.connections:
            profiles = getattr(conn.ext, "offered_qos_profiles", [])
            qos = ", ".join(f"{p.reliability.name.lower()}/{p.durability.name.lower()}/{p.depth}" for p in profiles)
            print(f"  {conn.topic}  {conn.msgtype}  {conn.msgcount} msgs  qos [{qos or 'none'}]")
    return 0


# --------------------------------------------------------------------------- command line


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Play and record rosbag2 bags (rosbags + rclpy).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("play", help="publish a bag's messages")
    p.add_argument("bag", type=Path)
    p.add_argument("--rate", type=float, default=1.0, help="playback rate (bag s per wall s)")
    p.add_argument("--clock", type=float, default=0.0, metavar="HZ", help="publish /clock from bag time at HZ")
    p.add_argument("--topics", nargs="+", default=[], help="only these bag topics")
    p.add_argument("--wait-timeout", type=float, default=10.0, metavar="S", help="wait for subscribers (0: don't)")
    p.add_argument("--raw-cdr", action="store_true", help="decode with rclpy's CDR deserializer")
    p.add_argument("-v", "--verbose", action="store_true", help="print a line per published message")
    r = sub.add_parser("record", help="record topics into a new bag")
    r.add_argument("out", type=Path)
    r.add_argument("--topics", nargs="+", default=list(DEFAULT_RECORD_TOPICS))
    r.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    r.add_argument("--duration", type=float, default=0.0, metavar="S", help="stop after S s (0: at SIGINT)")
    r.add_argument("--use-sim-time", action="store_true", help="stamp with /clock time")
    r.add_argument("-v", "--verbose", action="store_true", help="print a line per recorded message")
    i = sub.add_parser("info", help="summarise a bag")
    i.add_argument("bag", type=Path)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ccc-bag``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        cut = argv.index("--ros-args")
        argv, ros_args = argv[:cut], argv[cut:]
    args = _parser().parse_args(argv)
    if args.command == "info":
        return info(args.bag)
    if args.command == "play":
        opts = PlayOptions(args.bag, args.rate, args.clock, args.topics, args.wait_timeout, args.raw_cdr, args.verbose)
        return play(opts, ros_args)
    ropts = RecordOptions(args.out, args.topics, args.storage, args.duration, args.use_sim_time, args.verbose)
    return record(ropts, ros_args)


if __name__ == "__main__":
    raise SystemExit(main())
