"""Shared helpers for the ROS tests: an isolated rclpy Context per test module, an executor spinning in a
background thread, waiting helpers with timeouts (no fixed sleeps), message collectors and service calls.

Isolation: each module gets its own Context on its own domain id (``ROS_DOMAIN_ID`` if the environment
sets one, else derived from the pid and module name, within 1..101), and every planner node under test
gets a unique namespace, so concurrent test runs on one machine do not see each other's topics.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import signal
import subprocess
import threading
import time
import traceback
import zlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

import rclpy  # noqa: E402
from ament_index_python.packages import get_package_prefix  # noqa: E402
from geometry_msgs.msg import PoseStamped, PoseWithCovariance  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

#: Default timeout (s) of every wait: generous for a loaded 2-core machine, never reached when things work.
TIMEOUT = 10.0

VOLATILE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

_namespace_counter = itertools.count()


def domain_id_for(module: str) -> int:
    """Domain id for a test module: ``ROS_DOMAIN_ID`` if set, else a pid/module-derived id in 1..101."""
    env = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if env:
        return int(env)
    return 1 + (os.getpid() * 31 + zlib.crc32(module.encode())) % 101


def private_domain_id(module: str, salt: int) -> int:
    """A domain id (1..201) for ``module`` alone, different from the one the environment sets
    (for tests that start nodes of their own and must not see the rest of the suite)."""
    inherited = os.environ.get("ROS_DOMAIN_ID", "")
    d = 1 + (zlib.crc32(module.encode()) + salt * os.getpid()) % 200
    return d + 1 if str(d) == inherited else d


@contextlib.contextmanager
def domain_env(domain_id: int) -> Iterator[None]:
    """Set ``ROS_DOMAIN_ID`` (for child processes and new contexts) for the duration, then restore it."""
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old


def unique_namespace(prefix: str = "t") -> str:
    """A namespace unique to this process and call, e.g. ``/t1234_7``."""
    return f"/{prefix}{os.getpid()}_{next(_namespace_counter)}"


def wait_for(predicate: Callable[[], Any], timeout: float = TIMEOUT, poll: float = 0.005) -> bool:
    """Poll ``predicate`` until it is truthy or ``timeout`` seconds pass; returns whether it became true."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(poll)


def wait_for_subscribers(pub: Any, count: int = 1, timeout: float = TIMEOUT) -> bool:
    """Wait until publisher ``pub`` is matched by at least ``count`` subscriptions."""
    return wait_for(lambda: pub.get_subscription_count() >= count, timeout)


def wait_for_publishers(sub: Any, count: int = 1, timeout: float = TIMEOUT) -> bool:
    """Wait until subscription ``sub`` is matched by at least ``count`` publishers."""
    return wait_for(lambda: sub.get_publisher_count() >= count, timeout)


class Collector:
    """A subscription that stores every message it receives (callbacks run in the executor thread)."""

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        self.messages: list[Any] = []
        self._lock = threading.Lock()
        self.subscription = node.create_subscription(msg_type, topic, self._store, qos)

    def _store(self, msg: Any) -> None:
        with self._lock:
            self.messages.append(msg)

    def snapshot(self) -> list[Any]:
        """A copy of the messages received so far."""
        with self._lock:
            return list(self.messages)

    def wait_for(
        self, predicate: Callable[[Any], bool] = lambda m: True, timeout: float = TIMEOUT, after: int = 0
    ) -> Any:
        """The first message (from index ``after`` on) satisfying ``predicate``; AssertionError on timeout."""
        found: list[Any] = []

        def check() -> bool:
            for msg in self.snapshot()[after:]:
                if predicate(msg):
                    found.append(msg)
                    return True
            return False

        assert wait_for(check, timeout), f"no matching message on {self.subscription.topic_name} within {timeout} s"
        return found[0]

    def wait_for_count(self, count: int, timeout: float = TIMEOUT) -> list[Any]:
        """Wait until ``count`` messages arrived; returns them."""
        assert wait_for(lambda: len(self.snapshot()) >= count, timeout), (
            f"{len(self.snapshot())} < {count} messages on {self.subscription.topic_name} within {timeout} s"
        )
        return self.snapshot()


class RosEnv:
    """An rclpy Context with a probe node, spun by a SingleThreadedExecutor in a daemon thread.

    Use as a context manager (one per test module). Nodes under test are added with :meth:`add_node`.
    """

    def __init__(self, module: str) -> None:
        self.domain_id = domain_id_for(module)
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.spin_error: BaseException | None = None
        self._closing = threading.Event()
        self.probe = Node(f"probe_{os.getpid()}", namespace=unique_namespace("probe"), context=self.context)
        self.executor.add_node(self.probe)
        self._thread = threading.Thread(target=self._spin, name="ros-test-executor", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception as exc:  # noqa: BLE001 - reported, then every later wait times out
            # rclpy's Executor.shutdown() from another thread can pull the executor's guard condition out
            # from under a running wait (AttributeError: 'NoneType' ... 'handle'): expected while closing
            if self.context.ok() and not self._closing.is_set():
                self.spin_error = exc
                traceback.print_exc()

    def __enter__(self) -> RosEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
        assert self.spin_error is None, f"the executor thread died: {self.spin_error!r}"

    def close(self) -> None:
        """Stop the executor, destroy the probe and shut the context down."""
        self._closing.set()
        self.executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        self.probe.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def add_node(self, node: Node) -> Node:
        """Spin ``node`` in this environment's executor; returns it."""
        self.executor.add_node(node)
        return node

    def run_in_executor(self, fn: Callable[[], Any], timeout: float = TIMEOUT) -> Any:
        """Run ``fn`` in the executor thread and return its result.

        Entities must not be destroyed from another thread while the executor waits on them (rclpy raises
        InvalidHandle in the executor), so every destruction goes through here.
        """
        task = self.executor.create_task(fn)
        assert wait_for(task.done, timeout), f"executor did not run {fn} within {timeout} s"
        return task.result()

    def remove_node(self, node: Node) -> None:
        """Stop spinning ``node`` and destroy it (in the executor thread)."""

        def remove() -> None:
            self.executor.remove_node(node)
            node.destroy_node()

        self.run_in_executor(remove)

    def destroy_subscription(self, sub: Any) -> None:
        """Destroy a probe subscription (in the executor thread)."""
        self.run_in_executor(lambda: self.probe.destroy_subscription(sub))

    def collect(self, msg_type: type, topic: str, qos: QoSProfile = LATCHED_QOS) -> Collector:
        """A Collector on ``topic`` (absolute names recommended) in the probe node."""
        return Collector(self.probe, msg_type, topic, qos)

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile = VOLATILE_QOS, subscribers: int = 1) -> Any:
        """A probe publisher, returned once matched by ``subscribers`` subscriptions."""
        pub = self.probe.create_publisher(msg_type, topic, qos)
        assert wait_for_subscribers(pub, subscribers), f"nobody subscribed to {pub.topic_name} within {TIMEOUT} s"
        return pub

    def call(self, srv_type: type, name: str, request: Any, timeout: float = TIMEOUT) -> Any:
        """Call service ``name`` and return its response (AssertionError on timeout)."""
        client = self.probe.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"service {name} not available within {timeout} s"
            future = client.call_async(request)
            assert wait_for(future.done, timeout), f"service {name} did not answer within {timeout} s"
            return future.result()
        finally:
            self.run_in_executor(lambda: self.probe.destroy_client(client))


def installed_executable(name: str, package: str = "ccc_planner") -> str:
    """``<prefix>/lib/<package>/<name>``, the prefix found through the ament index as ``ros2 run`` does."""
    exe = os.path.join(get_package_prefix(package), "lib", package, name)
    assert os.access(exe, os.X_OK), f"{exe} is not an executable: build the package (make setup / colcon build)"
    return exe


class NodeProcess:
    """The installed ``ccc_planner_node`` in a subprocess, in namespace ``ns`` (a fresh one by default), its
    output going to ``log``.

    Use as a context manager: leaving it stops the process with SIGINT (killed after ``stop_timeout`` s).
    """

    def __init__(self, domain_id: int, log: str | os.PathLike, *ros_args: str, ns: str | None = None,
                 stop_timeout: float = 15.0) -> None:
        self.ns = ns or unique_namespace("proc")
        self.fqn = f"{self.ns}/ccc_planner"
        self.log = log
        self.stop_timeout = stop_timeout
        env = dict(os.environ, ROS_PYTHON_CHECK_FIELDS="1", ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
        cmd = [installed_executable("ccc_planner_node"), "--ros-args", "-r", f"__ns:={self.ns}", *ros_args]
        with open(log, "wb") as out:
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)

    def text(self) -> str:
        """What the process printed so far."""
        with open(self.log, errors="replace") as f:
            return f.read()

    def stop(self, sig: int = signal.SIGINT) -> int:
        """Send ``sig``, then the exit status (AssertionError, after a kill, if it does not stop in time)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=self.stop_timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"node did not stop within {self.stop_timeout} s of signal {sig}:\n{self.text()}"
                                 ) from None

    def __enter__(self) -> NodeProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


# --------------------------------------------------------------------------- messages and checks


def pose_msg(x: float, y: float, theta: float, frame: str = "map", stamp_ns: int = 0) -> PoseStamped:
    """A planar PoseStamped (metres, radians), always with float fields."""
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    msg.pose.orientation.z = math.sin(0.5 * theta)
    msg.pose.orientation.w = math.cos(0.5 * theta)
    return msg


def yaw_of(q: Any) -> float:
    """Yaw (radians) of a quaternion message."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def check_sampled_path(
    path: Any, start: tuple, goal: tuple, desired_length: float, r_min: float, step: float, frame: str
) -> None:
    """Assert a nav_msgs/Path runs from start to goal with the desired length and heading orientations.

    Chords under-estimate an arc of length s and radius r >= r_min by at most s^3 / (24 r^2), so the
    sum of chords must lie in [L - n step^3 / (24 r_min^2) - eps, L + eps] for n chords of at most ``step``.
    """
    poses = path.poses
    assert path.header.frame_id == frame
    assert len(poses) >= 2, "a path of positive length has at least two poses"
    xs = [p.pose.position.x for p in poses]
    ys = [p.pose.position.y for p in poses]
    ths = [yaw_of(p.pose.orientation) for p in poses]
    scale = max(1.0, desired_length)
    assert math.dist((xs[0], ys[0]), start[:2]) < 1e-9 * scale and abs(wrap(ths[0] - start[2])) < 1e-9
    assert math.dist((xs[-1], ys[-1]), goal[:2]) < 1e-7 * scale, "path does not end at the goal"
    assert abs(wrap(ths[-1] - goal[2])) < 1e-7, "path does not end with the goal heading"
    chords = [math.dist((xs[i], ys[i]), (xs[i + 1], ys[i + 1])) for i in range(len(xs) - 1)]
    assert max(chords) <= step * (1 + 1e-8) + 1e-12, "a chord is longer than the path resolution"
    bound = len(chords) * step**3 / (24 * r_min**2)
    total = sum(chords)
    eps = 1e-7 * scale
    assert desired_length - bound - eps <= total <= desired_length + eps, (
        f"sum of chords {total} vs desired {desired_length} (bound {bound})"
    )
    for i, c in enumerate(chords):
        if c < 1e-12:
            continue
        chord_dir = math.atan2(ys[i + 1] - ys[i], xs[i + 1] - xs[i])
        mean_heading = ths[i] + 0.5 * wrap(ths[i + 1] - ths[i])
        # a chord of 1e-10 m (a grid point next to a join) has a direction only to round-off / length
        tol = 1e-6 + 1e-14 * scale / c
        assert abs(wrap(chord_dir - mean_heading)) < tol, f"pose {i} orientation is not the path heading"
    for p in poses:
        assert p.header.frame_id == frame


def pose_tuple(msg: Any) -> tuple[float, float, float, str] | None:
    """(x [m], y [m], yaw [rad], frame) of a PoseStamped as the node reads it; ``None`` if not finite.

    The yaw formula is invariant under scaling of the quaternion, like the node's normalisation.
    """
    p, q = msg.pose.position, msg.pose.orientation
    values = (p.x, p.y, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return None
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)
    return (float(p.x), float(p.y), yaw, msg.header.frame_id)


def check_path_from_inputs(
    path: Any,
    starts: Sequence[tuple[float, float, float, str]],
    goals: Sequence[tuple[float, float, float, str]],
    lengths: Sequence[float],
    r_min: float,
    step: float,
) -> tuple[tuple, tuple, float]:
    """Assert ``path`` passes :func:`check_sampled_path` for some start, goal (same frame) and length sent.

    For harnesses that cannot tell which of their inputs a received Path answers (every new input
    replans); returns the matching ``(start, goal, length)``.
    """
    failures: list[str] = []
    for start in dict.fromkeys(starts):
        for goal in dict.fromkeys(goals):
            if goal[3] != start[3]:
                continue
            for length in dict.fromkeys(lengths):
                if not (math.isfinite(length) and length > 0):
                    continue
                try:
                    check_sampled_path(path, start[:3], goal[:3], length, r_min, step, start[3])
                except AssertionError as exc:
                    failures.append(f"{start} -> {goal}, L={length}: {(str(exc) or repr(exc)).splitlines()[0]}")
                else:
                    return start, goal, length
    raise AssertionError(
        f"a received Path ({len(path.poses)} poses, frame {path.header.frame_id!r}) matches none of the inputs sent: "
        + "; ".join(failures[:6])
    )


class _Seg:
    def __init__(self, msg: Any) -> None:
        self.signed_radius = None if msg.signed_radius == 0.0 else msg.signed_radius
        self.angle = msg.angle
        self.length = msg.length
        self.start = (msg.start_x, msg.start_y, msg.start_heading)
        self.end = (msg.end_x, msg.end_y, msg.end_heading)


class TrajectoryView:
    """A light view of a CCCTrajectory message in the shape ``test/validator.py`` expects."""

    def __init__(self, msg: Any) -> None:
        self.segments = [_Seg(s) for s in msg.segments]
        self.word = msg.word
        self.length = msg.length
        self.changeover_points = [(p.x, p.y) for p in msg.changeover_points]


def odometry_msg(x: float, y: float, theta: float, stamp_ns: int, frame: str = "map") -> Any:
    """A nav_msgs/Odometry at a planar pose (metres, radians), stamped ``stamp_ns``."""
    from nav_msgs.msg import Odometry

    pose = pose_msg(x, y, theta, frame, stamp_ns)
    return Odometry(header=pose.header, child_frame_id="base_link", pose=PoseWithCovariance(pose=pose.pose))


def odometry_along(path: Any, every: int = 1) -> list[Any]:
    """Odometry of a vehicle that passes every ``every``-th pose of a time-stamped nav_msgs/Path (and its
    last) exactly when the pose's stamp says."""
    poses = list(path.poses[::every])
    if path.poses and poses[-1] is not path.poses[-1]:
        poses.append(path.poses[-1])
    return [odometry_msg(p.pose.position.x, p.pose.position.y, yaw_of(p.pose.orientation), stamp_ns(p.header.stamp),
                         p.header.frame_id) for p in poses]
