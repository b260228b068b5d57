"""``ccc-bag play``: publish a bag's messages in bag-time order with their original spacing, QoS and ``/clock``.

Spacing is divided by ``rate``; each topic's QoS comes from the offered profiles stored in the bag
(:func:`ccc_planner.bag.qos.qos_from_offered`). Like ``ros2 bag play`` every selected topic is published
whether or not anyone listens, but before the first message it waits (up to ``wait_timeout`` s) for a
subscriber on the topics the planner node consumes (:data:`INPUT_TOPICS`; messages sent before matching
are lost) and says why one never matched: no subscriber, another message type, or incompatible QoS.
A topic whose message type is not installed is skipped with a warning (as rosbag2 does). With a
``/clock`` rate it publishes ``/clock`` from bag time, the start time first, so ``use_sim_time`` nodes
(whose clock reads 0 until the first /clock) follow the bag. Pause / resume: the services ``~/pause``,
``~/resume`` and ``~/toggle_paused`` (std_srvs/srv/Trigger) of the player node, as rosbag2's player
offers (there with rosbag2_interfaces types); ``start_paused`` waits for one of them.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import Reader

from ccc_planner.bag.messages import DECODE_ERRORS, cannot_decode, decode_for_rclpy, message_class
from ccc_planner.bag.qos import DEFAULT_DEPTH, NS_PER_S, describe, qos_from_offered
from ccc_planner.bag.report import BagError, log, warn
from ccc_planner.bag.session import RosSession, ros_session, wait_until
from ccc_planner.bag.storage import open_reader, stored_messages

#: Input topics of ccc_planner_node (what the sample bags hold), in the node's namespace: play waits for
#: a subscriber on the bag topics with these last names.
INPUT_TOPICS = ("start_pose", "goal_pose", "desired_length", "desired_arrival_time")
#: Seconds waited after all subscribers matched (and after the first /clock) before the first message,
#: so that the subscribing side has matched the new publishers too.
SETTLE_TIME = 0.3
#: Longest wait (s) at the end of playback for reliable subscribers to acknowledge every message.
DELIVERY_TIMEOUT = 5.0
#: Seconds a subscriber may be in the ROS graph without matching before play reports a type / QoS mismatch.
MISMATCH_GRACE = 1.0
#: Longest sleep (s) of the playback loop (it re-reads the pause state this often).
POLL_PERIOD = 0.05
#: Exit status of playback stopped by SIGINT (0 with ``loop``, where SIGINT is the normal end).
INTERRUPTED = 130


@dataclass
class PlayOptions:
    """Options of ``ccc-bag play`` (rate: bag s per wall s; clock_hz: 0 = no /clock; times in seconds)."""

    bag: Path
    rate: float = 1.0
    clock_hz: float = 0.0
    topics: list[str] = field(default_factory=list)
    exclude_topics: list[str] = field(default_factory=list)
    regex: str = ""
    exclude_regex: str = ""
    start_offset: float = 0.0
    delay: float = 0.0
    loop: bool = False
    start_paused: bool = False
    wait_timeout: float = 10.0
    raw_cdr: bool = False
    verbose: bool = False


def absolute_topic(name: str) -> str:
    """``name`` with a leading ``/`` (bag topics are stored absolute; ``start_pose`` means ``/start_pose``)."""
    return name if name.startswith("/") else "/" + name


def is_planner_input(topic: str) -> bool:
    """True for a topic the planner node subscribes (its last name is one of :data:`INPUT_TOPICS`)."""
    return topic.rsplit("/", 1)[-1] in INPUT_TOPICS


def check_options(opts: PlayOptions) -> None:
    """BagError naming the first option out of range."""
    if not (math.isfinite(opts.rate) and opts.rate > 0):
        raise BagError(f"--rate must be finite and > 0, got {opts.rate}")
    for name, value in (("--clock", opts.clock_hz), ("--start-offset", opts.start_offset), ("--delay", opts.delay),
                        ("--wait-timeout", opts.wait_timeout)):
        if not (math.isfinite(value) and value >= 0):
            raise BagError(f"{name} must be finite and >= 0, got {value}")
    for name, pattern in (("--regex", opts.regex), ("--exclude-regex", opts.exclude_regex)):
        try:
            re.compile(pattern)
        except re.error as exc:
            raise BagError(f"{name} {pattern!r} is not a regular expression: {exc}") from exc


def select_connections(connections: Sequence[Connection], opts: PlayOptions) -> list[Connection]:
    """The bag's connections chosen by ``--topics``, ``--exclude-topics``, ``--regex`` and ``--exclude-regex``."""
    wanted = {absolute_topic(t) for t in opts.topics}
    excluded = {absolute_topic(t) for t in opts.exclude_topics}
    in_bag = sorted({c.topic for c in connections})
    for name in sorted(wanted - set(in_bag)):
        warn(f"--topics {name}: not in the bag {opts.bag}")
    chosen = [
        c for c in connections
        if (not wanted or c.topic in wanted) and c.topic not in excluded
        and (not opts.regex or re.search(opts.regex, c.topic))
        and not (opts.exclude_regex and re.search(opts.exclude_regex, c.topic))
    ]
    if not chosen:
        raise BagError(f"{opts.bag}: no messages on the selected topics (the bag has {', '.join(in_bag) or 'none'})")
    return chosen


@dataclass
class PlayedTopic:
    """One played topic: its ROS type name, rclpy class, publisher and whether play waits for a subscriber."""

    msgtype: str
    msg_cls: type
    publisher: Any
    waited: bool


def _topic_profiles(connections: Sequence[Connection]) -> dict[str, list[Qos]]:
    profiles: dict[str, list[Qos]] = {}
    for conn in connections:
        profiles.setdefault(conn.topic, []).extend(getattr(conn.ext, "offered_qos_profiles", []))
    return profiles


def make_publishers(node: Any, connections: Sequence[Connection]) -> dict[str, PlayedTopic]:
    """A publisher per bag topic whose message type is installed (the others skipped with a warning)."""
    profiles = _topic_profiles(connections)
    topics: dict[str, PlayedTopic] = {}
    skipped: set[str] = set()
    for conn in connections:
        if conn.topic in topics or conn.topic in skipped:
            continue
        try:
            cls = message_class(conn.msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            warn(f"skipping {conn.topic}: its message type {conn.msgtype} is not installed ({exc})")
            skipped.add(conn.topic)
            continue
        pub = node.create_publisher(cls, conn.topic, qos_from_offered(profiles[conn.topic]))
        topics[conn.topic] = PlayedTopic(conn.msgtype, cls, pub, is_planner_input(conn.topic))
    if not topics:
        raise BagError(f"nothing to play: the message types of {', '.join(sorted(skipped))} are not installed")
    return topics


def why_unmatched(node: Any, topic: PlayedTopic) -> str:
    """Why ``topic``'s publisher has no subscriber: none, one of another type, or one with incompatible QoS."""
    from rclpy.qos import qos_check_compatible

    name = topic.publisher.topic_name
    infos = node.get_subscriptions_info_by_topic(name)
    other_types = sorted({i.topic_type for i in infos if i.topic_type != topic.msgtype})
    if other_types:
        return f"{name}: type mismatch: the bag has {topic.msgtype}, its subscriber expects {', '.join(other_types)}"
    offered = topic.publisher.qos_profile
    for info in infos:
        _, reason = qos_check_compatible(offered, info.qos_profile)
        return (f"{name}: QoS mismatch: the bag's publisher offers {describe(offered)}, the subscriber "
                f"{info.node_namespace.rstrip('/')}/{info.node_name} requests {describe(info.qos_profile)}"
                + (f" ({reason.strip()})" if reason.strip() else ""))
    return f"{name}: no subscriber"


def wait_for_subscribers(node: Any, topics: Sequence[PlayedTopic], timeout: float, context: Any) -> list[str]:
    """Reasons (:func:`why_unmatched`) for the topics still without a matched subscriber after ``timeout`` s.

    Stops early once every unmatched topic has had a subscriber in the ROS graph for MISMATCH_GRACE s: the
    graph and the endpoint matching come from the same discovery, so that subscriber does not match.
    """
    if timeout <= 0 or not topics:
        return []
    seen_since: dict[str, float] = {}

    def settled() -> bool:
        now = time.monotonic()
        unmatched = [t for t in topics if t.publisher.get_subscription_count() == 0]
        for t in unmatched:
            if node.count_subscribers(t.publisher.topic_name) > 0:
                seen_since.setdefault(t.publisher.topic_name, now)
        return all(now - seen_since.get(t.publisher.topic_name, math.inf) >= MISMATCH_GRACE for t in unmatched)

    wait_until(settled, timeout, context)
    return [why_unmatched(node, t) for t in topics if t.publisher.get_subscription_count() == 0]


class Timeline:
    """Bag time <-> monotonic wall time [s] of one playback pass; frozen while paused (thread-safe)."""

    def __init__(self, start_ns: int, rate: float, paused: bool = False) -> None:
        self._lock = threading.Lock()
        self.start_ns = start_ns
        self.rate = rate
        self.wall_start = time.monotonic()
        self._paused_at: float | None = self.wall_start if paused else None

    def restart(self) -> None:
        """Bag time ``start_ns`` now (the pause state is kept)."""
        with self._lock:
            self.wall_start = time.monotonic()
            if self._paused_at is not None:
                self._paused_at = self.wall_start

    @property
    def paused(self) -> bool:
        """True while paused."""
        return self._paused_at is not None

    def bag_ns(self, wall: float) -> int:
        """Bag time [ns] at monotonic time ``wall`` [s] (the pause time while paused)."""
        with self._lock:
            at = wall if self._paused_at is None else self._paused_at
            return self.start_ns + round((at - self.wall_start) * self.rate * NS_PER_S)

    def due(self, stamp_ns: int) -> float | None:
        """Monotonic time [s] at which bag time ``stamp_ns`` is reached; None while paused."""
        with self._lock:
            if self._paused_at is not None:
                return None
            return self.wall_start + (stamp_ns - self.start_ns) / NS_PER_S / self.rate

    def pause(self) -> None:
        """Stop bag time (no-op when paused)."""
        with self._lock:
            if self._paused_at is None:
                self._paused_at = time.monotonic()

    def resume(self) -> None:
        """Let bag time run on from where it stopped (no-op when playing)."""
        with self._lock:
            if self._paused_at is not None:
                self.wall_start += time.monotonic() - self._paused_at
                self._paused_at = None

    def toggle(self) -> None:
        """Pause when playing, resume when paused."""
        if self.paused:
            self.resume()
        else:
            self.pause()


def add_pause_services(node: Any, timeline: Timeline) -> list[str]:
    """The services ``~/pause``, ``~/resume``, ``~/toggle_paused`` (std_srvs/srv/Trigger); their full names."""
    from std_srvs.srv import Trigger

    def handler(action: Callable[[], None]) -> Callable[[Any, Any], Any]:
        def serve(request: Any, response: Any) -> Any:
            action()
            response.success = True
            response.message = "paused" if timeline.paused else "playing"
            log(response.message)
            return response

        return serve

    names = []
    for name, action in (("~/pause", timeline.pause), ("~/resume", timeline.resume),
                         ("~/toggle_paused", timeline.toggle)):
        node.create_service(Trigger, name, handler(action))
        names.append(node.resolve_service_name(name))
    return names


class ClockPublisher:
    """Publishes ``/clock`` = the timeline's bag time every 1 / hz wall seconds, never backwards within a pass."""

    def __init__(self, node: Any, hz: float, timeline: Timeline) -> None:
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
        self.timeline = timeline
        self.next_tick = time.monotonic()
        self.last_ns = 0

    def start(self) -> None:
        """Start a pass: the clock may go back to the timeline's start (a loop); publish it."""
        self.last_ns = 0
        self.next_tick = time.monotonic()
        self.tick(self.next_tick)

    def publish(self, bag_ns: int) -> None:
        """Publish ``/clock`` = ``bag_ns`` [ns], never earlier than a value already published in this pass.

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
            self.publish(self.timeline.bag_ns(now))
            self.next_tick = max(self.next_tick + self.period, now)


def sleep_until(stamp_ns: int, timeline: Timeline, clock: ClockPublisher | None, context: Any) -> bool:
    """Sleep until bag time ``stamp_ns`` [ns] (longer while paused), ticking the clock; False at shutdown."""
    while context.ok():
        now = time.monotonic()
        if clock is not None:
            clock.tick(now)
        due = timeline.due(stamp_ns)
        if due is not None and now >= due:
            return True
        wake = POLL_PERIOD if due is None else due - now
        if clock is not None:
            wake = min(wake, clock.next_tick - now)
        time.sleep(max(0.0, min(wake, POLL_PERIOD)))
    return False


def decoded(
    reader: Reader, conns: list[Connection], topics: dict[str, PlayedTopic], raw_cdr: bool, start_ns: int
) -> Iterator[tuple[str, int, Any]]:
    """``(topic, bag stamp [ns], rclpy message)`` from ``start_ns`` on in bag-time order, decoded ahead."""
    for conn, stamp, raw in stored_messages(reader, conns):
        if stamp < start_ns:
            continue
        topic = topics[conn.topic]
        try:
            msg = decode_for_rclpy(raw, topic.msgtype, topic.msg_cls, raw_cdr)
        except DECODE_ERRORS as exc:
            raise BagError(f"{reader.path}: {cannot_decode(conn.topic, topic.msgtype, stamp, exc)}") from exc
        yield conn.topic, stamp, msg


@dataclass
class Playback:
    """A player: its session, open bag, publishers, timeline and optional /clock; counts what it published."""

    session: RosSession
    reader: Reader
    conns: list[Connection]
    topics: dict[str, PlayedTopic]
    opts: PlayOptions
    timeline: Timeline
    clock: ClockPublisher | None
    count: int = 0

    def settle(self) -> None:
        """Give the subscribing side SETTLE_TIME s to match; sim time stays at the start meanwhile."""
        for _ in range(3):
            if self.clock is not None:
                self.clock.publish(self.timeline.start_ns)
            time.sleep(SETTLE_TIME / 3)

    def run_pass(self, first: bool) -> bool:
        """Publish every selected message from the start offset on; False if the context was shut down."""
        messages = decoded(self.reader, self.conns, self.topics, self.opts.raw_cdr, self.timeline.start_ns)
        upcoming = next(messages, None)  # decoding the first message warms up rosbags' and rclpy's type support
        if upcoming is None:
            raise BagError(f"{self.opts.bag}: no message on {', '.join(self.topics)} from --start-offset "
                           f"{self.opts.start_offset:g} s on")
        if first:
            self.settle()
        if self.opts.delay > 0:
            time.sleep(self.opts.delay)
        self.timeline.restart()
        if self.clock is not None:
            self.clock.start()
        last_ns = self.timeline.start_ns
        while upcoming is not None:
            name, stamp, msg = upcoming
            if not sleep_until(stamp, self.timeline, self.clock, self.session.context):
                return False
            self.topics[name].publisher.publish(msg)
            self.count, last_ns = self.count + 1, max(last_ns, stamp)
            if self.opts.verbose:
                log(f"{(stamp - self.reader.start_time) / NS_PER_S:+.3f} s (bag) {name}")
            upcoming = next(messages, None)
        if self.clock is not None:
            self.clock.publish(last_ns)
        return True

    def wait_for_delivery(self) -> None:
        """Block until reliable subscribers have acknowledged what was published: the process exits right
        after playing, and a reliable message still in flight when its publisher goes would be lost."""
        from rclpy.duration import Duration
        from rclpy.qos import ReliabilityPolicy

        for topic in self.topics.values():
            pub = topic.publisher
            if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE and not pub.wait_for_all_acked(
                Duration(seconds=DELIVERY_TIMEOUT)
            ):
                warn(f"not every message on {pub.topic_name} was acknowledged within {DELIVERY_TIMEOUT:g} s")


def start_time(reader: Reader, opts: PlayOptions) -> int:
    """Bag time [ns] play starts at: the bag start plus ``--start-offset``; BagError past the bag's end."""
    offset_ns = round(opts.start_offset * NS_PER_S)
    if offset_ns and reader.start_time + offset_ns >= reader.end_time:
        raise BagError(f"--start-offset {opts.start_offset:g} s is past the end of {opts.bag} "
                       f"(its messages span {reader.duration / NS_PER_S:.3f} s)")
    return reader.start_time + offset_ns


def _prepare_clock(session: RosSession, opts: PlayOptions, timeline: Timeline) -> ClockPublisher | None:
    if opts.clock_hz <= 0:
        return None
    clock = ClockPublisher(session.node, opts.clock_hz, timeline)
    if opts.wait_timeout > 0 and not wait_until(
        lambda: clock.publisher.get_subscription_count() > 0, opts.wait_timeout, session.context
    ):
        warn(f"no /clock subscriber after {opts.wait_timeout:g} s (is any node using use_sim_time?)")
    return clock


def play(opts: PlayOptions, ros_args: Sequence[str] = ()) -> int:
    """Play a bag (see the module doc); returns the exit status (0 ok, 130 interrupted).

    Raises:
        BagError: a missing or damaged bag, no playable topic, an option out of range, or a planner input
            topic without a matching subscriber after ``wait_timeout`` s.
    """
    check_options(opts)
    with open_reader(Path(opts.bag)) as reader:
        conns = select_connections(reader.connections, opts)
        timeline = Timeline(start_time(reader, opts), opts.rate, paused=opts.start_paused)
        session = ros_session("ccc_bag_player", ros_args)
        player = None
        try:
            topics = make_publishers(session.node, conns)
            conns = [c for c in conns if c.topic in topics]
            services = add_pause_services(session.node, timeline)
            session.spin_in_background()
            clock = _prepare_clock(session, opts, timeline)
            waited = [t for t in topics.values() if t.waited]
            wait_start = time.monotonic()
            reasons = wait_for_subscribers(session.node, waited, opts.wait_timeout, session.context)
            if reasons:
                hint = ("start the subscribing node first (or --wait-timeout 0 to play anyway)"
                        if all(r.endswith("no subscriber") for r in reasons) else "its messages would not arrive")
                waited_s = time.monotonic() - wait_start
                raise BagError(f"not playing {opts.bag}: {'; '.join(reasons)} (waited {waited_s:.1f} s of "
                               f"--wait-timeout {opts.wait_timeout:g}); {hint}")
            if opts.start_paused:
                log(f"paused: call {services[1]} (std_srvs/srv/Trigger) to start")
            player = Playback(session, reader, conns, topics, opts, timeline, clock)
            first = True
            while True:
                if not player.run_pass(first):
                    log(f"interrupted (ROS shut down) after {player.count} messages")
                    return INTERRUPTED
                if not opts.loop:
                    break
                first = False
            player.wait_for_delivery()
            log(f"played {player.count} messages on {len(topics)} topics")
            return 0
        except KeyboardInterrupt:
            log(f"interrupted after {player.count if player else 0} messages")
            return 0 if opts.loop else INTERRUPTED
        finally:
            session.close()
