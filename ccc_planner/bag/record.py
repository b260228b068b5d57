"""``ccc-bag record``: subscribe topics as their publishers appear and store every message in a new bag.

Default topics: the planner node's outputs ``path``, ``changeover_markers``, ``trajectory`` (relative
names, resolved under the recorder's namespace, e.g. ``--ros-args -r __ns:=/robot``) and
``/diagnostics``; ``all_topics`` records every published topic but hidden ones (as ``ros2 bag record -a``).
A topic is subscribed as soon as a publisher is discovered, with the publishers' reliability and
durability (transient_local when every publisher is, so a latched ``path`` is caught), and the
publishers' offered QoS profiles go into the bag's metadata. Messages are stored as received
(serialized CDR) with the receive time of the recorder's clock (system time, or ``/clock`` with
``use_sim_time``). Under sim time nothing is stamped 0: messages received before the first ``/clock``
are written with the first ``/clock`` time (``ros2 bag`` drops them), and dropped with a warning when
no ``/clock`` ever arrives. Stops on SIGINT / SIGTERM or after ``duration`` s; exit status 0.
"""

from __future__ import annotations

import math
import re
import signal
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection
from rosbags.rosbag2 import Writer

from ccc_planner.bag.messages import message_class
from ccc_planner.bag.qos import qos_to_rosbags, recording_qos
from ccc_planner.bag.report import BagError, log, warn
from ccc_planner.bag.session import RosSession, ros_session
from ccc_planner.bag.storage import STORAGES, open_writer
from ccc_planner.bag.types import typestore

#: Default output topics of ccc_planner_node (relative ones resolve under the recorder's namespace).
DEFAULT_RECORD_TOPICS = ("path", "changeover_markers", "trajectory", "/diagnostics")
#: Seconds between graph queries for not yet subscribed topics while recording.
DISCOVERY_PERIOD = 0.1


def default_output(now: datetime | None = None) -> Path:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the working directory, as ``ros2 bag record`` names a bag."""
    return Path((now or datetime.now()).strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))


def is_hidden(topic: str) -> bool:
    """A hidden topic: one name part starts with ``_`` (``ros2 bag record -a`` leaves them out)."""
    return any(part.startswith("_") for part in topic.split("/"))


@dataclass
class RecordedTopic:
    """One recorded topic: its bag connection, subscription and message count."""

    connection: Connection
    subscription: Any
    count: int = 0


class Recorder:
    """Subscribes requested topics once their publishers appear and writes every message into a Writer."""

    def __init__(
        self,
        session: RosSession,
        writer: Writer,
        topics: Sequence[str],
        verbose: bool = False,
        all_topics: bool = False,
        exclude_topics: Sequence[str] = (),
        exclude_regex: str = "",
    ) -> None:
        """``topics`` and ``exclude_topics`` may be relative (resolved under the session node's namespace)."""
        self.session = session
        self.writer = writer
        self.verbose = verbose
        self.all_topics = all_topics
        node = session.node
        self.excluded = {node.resolve_topic_name(t) for t in exclude_topics}
        self.exclude_regex = exclude_regex
        self.pending = [t for t in dict.fromkeys(node.resolve_topic_name(t) for t in topics) if not self.is_excluded(t)]
        self.recorded: dict[str, RecordedTopic] = {}
        #: (topic, CDR bytes) received under sim time before the first /clock (stamped when it comes)
        self.early: list[tuple[str, bytes]] = []

    def is_excluded(self, topic: str) -> bool:
        """True for a topic of ``--exclude-topics`` or matching ``--exclude-regex``."""
        return topic in self.excluded or bool(self.exclude_regex and re.search(self.exclude_regex, topic))

    def discover(self) -> None:
        """Subscribe every pending topic that now has a publisher (with matching reliability / durability)."""
        node = self.session.node
        if self.all_topics:
            for name, _ in node.get_topic_names_and_types():
                if (name not in self.recorded and name not in self.pending and not is_hidden(name)
                        and not self.is_excluded(name) and node.count_publishers(name) > 0):
                    self.pending.append(name)
        for topic in list(self.pending):
            infos = node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = infos[0].topic_type
            if any(i.topic_type != msgtype for i in infos):
                warn(f"{topic} is published with several types; recording {msgtype}")
            self.pending.remove(topic)
            try:
                self._subscribe(topic, msgtype, [i.qos_profile for i in infos if i.topic_type == msgtype])
            except (ImportError, AttributeError, KeyError, ValueError) as exc:
                warn(f"cannot record {topic}: its message type {msgtype} is not installed ({exc})")

    def _subscribe(self, topic: str, msgtype: str, profiles: list[Any]) -> None:
        cls = message_class(msgtype)
        offered = [qos_to_rosbags(p) for p in profiles]
        conn = self.writer.add_connection(topic, msgtype, typestore=typestore(), offered_qos_profiles=offered)
        qos = recording_qos(profiles)
        sub = self.session.node.create_subscription(cls, topic, lambda raw, t=topic: self._store(t, raw), qos, raw=True)
        self.recorded[topic] = RecordedTopic(conn, sub)
        log(f"recording {topic} ({msgtype}, {qos.reliability.name.lower()}, {qos.durability.name.lower()})")

    def _write(self, topic: str, stamp_ns: int, raw: bytes) -> None:
        rec = self.recorded[topic]
        self.writer.write(rec.connection, stamp_ns, raw)
        rec.count += 1
        if self.verbose:
            log(f"message {rec.count} on {topic}")

    def _store(self, topic: str, raw: bytes) -> None:
        now_ns = self.session.node.get_clock().now().nanoseconds
        if now_ns <= 0:  # sim time before the first /clock: no time to stamp with yet
            self.early.append((topic, raw))
            return
        self.flush_early(now_ns)
        self._write(topic, now_ns, raw)

    def flush_early(self, now_ns: int | None = None) -> None:
        """Write the messages that arrived before the first /clock, stamped ``now_ns`` (the clock's time)."""
        if not self.early:
            return
        now_ns = self.session.node.get_clock().now().nanoseconds if now_ns is None else now_ns
        if now_ns <= 0:
            return
        early, self.early = self.early, []
        for topic, raw in early:
            self._write(topic, now_ns, raw)

    def ready(self) -> bool:
        """Every requested topic is subscribed and its subscription matched by a publisher."""
        return not self.pending and all(r.subscription.get_publisher_count() > 0 for r in self.recorded.values())

    def total(self) -> int:
        """Number of messages written so far."""
        return sum(r.count for r in self.recorded.values())


@dataclass
class RecordOptions:
    """Options of ``ccc-bag record`` (duration in seconds of wall time; 0 = until SIGINT; out None = default)."""

    out: Path | None = None
    topics: list[str] = field(default_factory=lambda: list(DEFAULT_RECORD_TOPICS))
    storage: str = "mcap"
    duration: float = 0.0
    use_sim_time: bool = False
    verbose: bool = False
    all_topics: bool = False
    exclude_topics: list[str] = field(default_factory=list)
    exclude_regex: str = ""


class StopFlag:
    """Set by SIGINT / SIGTERM (handlers installed explicitly: a background job may inherit SIGINT ignored)."""

    def __init__(self) -> None:
        self.stopped = False
        self._previous: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._stop)

    def _stop(self, signum: int, frame: Any) -> None:
        self.stopped = True

    def restore(self) -> None:
        """Put the previous signal handlers back."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def record_loop(recorder: Recorder, duration: float) -> None:
    """Spin the recorder's node, discovering pending topics, until SIGINT / SIGTERM or ``duration`` s."""
    import rclpy.executors

    session = recorder.session
    executor = rclpy.executors.SingleThreadedExecutor(context=session.context)
    executor.add_node(session.node)
    session.executor = executor
    deadline = time.monotonic() + duration if duration > 0 else math.inf
    next_discovery = 0.0
    announced = False
    stop = StopFlag()
    try:
        while session.context.ok() and not stop.stopped and time.monotonic() < deadline:
            if (recorder.pending or recorder.all_topics) and time.monotonic() >= next_discovery:
                recorder.discover()
                next_discovery = time.monotonic() + DISCOVERY_PERIOD
            if not announced and recorder.ready():
                log(f"ready: recording all {len(recorder.recorded)} topics")
                announced = True
            executor.spin_once(timeout_sec=0.02)
            recorder.flush_early()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        stop.restore()


def check_options(opts: RecordOptions) -> None:
    """BagError naming the first option out of range."""
    if not (math.isfinite(opts.duration) and opts.duration >= 0):
        raise BagError(f"--duration must be finite and >= 0, got {opts.duration}")
    if opts.storage not in STORAGES:
        raise BagError(f"--storage {opts.storage!r}: choose {' or '.join(STORAGES)}")
    try:
        re.compile(opts.exclude_regex)
    except re.error as exc:
        raise BagError(f"--exclude-regex {opts.exclude_regex!r} is not a regular expression: {exc}") from exc
    if not opts.topics and not opts.all_topics:
        raise BagError("no topic to record: give --topics or -a / --all")


def record(opts: RecordOptions, ros_args: Sequence[str] = ()) -> int:
    """Record topics into a new bag at ``opts.out`` (see the module doc); returns the exit status 0.

    Raises:
        BagError: the bag cannot be created (exists, unwritable folder) or an option is out of range.
    """
    from rclpy.parameter import Parameter

    check_options(opts)
    out = opts.out if opts.out is not None else default_output()
    writer = open_writer(out, opts.storage)
    params = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if opts.use_sim_time else []
    session = None
    recorder = None
    try:
        session = ros_session("ccc_bag_recorder", ros_args, params)
        topics = [] if opts.all_topics else opts.topics
        recorder = Recorder(session, writer, topics, opts.verbose, opts.all_topics, opts.exclude_topics,
                            opts.exclude_regex)
        record_loop(recorder, opts.duration)
    finally:
        writer.close()
        if session is not None:
            session.close()
    if recorder.early:
        warn(f"{len(recorder.early)} messages arrived before any /clock and were not written (--use-sim-time)")
    if recorder.pending:
        warn(f"never saw a publisher on {', '.join(recorder.pending)}")
    log(f"wrote {recorder.total()} messages on {len(recorder.recorded)} topics to {out}")
    return 0
