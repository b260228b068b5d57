"""``ccc_planner_node`` as a process under hostile and heavy use (issue 14, items 5-8, 10): bad ``/clock``
messages after ``use_sim_time`` is set remotely, 200 concurrent service calls, a slow request beside quick ones,
SIGTERM under load, two nodes of one name, a params file keyed by the executable's name.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from pathlib import Path as FsPath

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from ccc_planner_msgs.srv import ComputePath, GetReachableLengths  # noqa: E402
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from ros_helpers import (  # noqa: E402
    NodeProcess,
    RosEnv,
    TrajectoryView,
    check_sampled_path,
    pose_msg,
    stamp_ns,
    unique_namespace,
    wait_for,
)
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64, String  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402
from ccc_planner.ros.runtime import SERVICE_QOS  # noqa: E402

pytestmark = pytest.mark.ros

START = (0.0, 0.0, 0.0)
GOAL = (3.0, 2.0, math.pi / 2)
LENGTH = reachable_lengths(START, GOAL, 1.0).intervals[-1][0] + 2.0
STEP = 0.05
SLOW_LENGTH = 800.0  # m: 16 000 poses at STEP
STARTUP_TIMEOUT = 30.0
STOP_TIMEOUT = 15.0


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


class Proc(NodeProcess):
    """The installed node executable on the module's domain, with ``/clock`` and ``/diagnostics`` in its own
    namespace (so bad clocks and warnings stay in the test)."""

    def __init__(self, ros: RosEnv, log: FsPath, *ros_args: str, ns: str | None = None) -> None:
        ns = ns or unique_namespace("surv")
        super().__init__(ros.domain_id, log, "-r", f"/clock:={ns}/clock", "-r", f"/diagnostics:={ns}/diagnostics",
                         *ros_args, ns=ns, stop_timeout=STOP_TIMEOUT)

    def wait_ready(self, ros: RosEnv) -> None:
        services = lambda: dict(ros.probe.get_service_names_and_types())  # noqa: E731
        assert wait_for(lambda: f"{self.fqn}/compute_path" in services(), STARTUP_TIMEOUT), self.text()


def request(length: float = LENGTH) -> ComputePath.Request:
    return ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=float(length))


def check_response(resp: ComputePath.Response, length: float = LENGTH) -> None:
    """A successful compute_path answer: its Path and, through the validator, its trajectory."""
    assert resp.error_code == ComputePath.Response.NONE, resp.error_msg
    check_sampled_path(resp.path, START, GOAL, length, 1.0, STEP, "map")
    assert_valid_path(TrajectoryView(resp.trajectory), START, GOAL, length, 1.0)


def test_bad_clock_messages_after_remote_use_sim_time_do_not_kill_the_node(ros: RosEnv, tmp_path: FsPath) -> None:
    """Item 5: use_sim_time set through the parameter service, then /clock with sec = -1 and other odd times:
    the node keeps running, and once a good /clock arrives it stamps its answers with it."""
    node = Proc(ros, tmp_path / "node.log")
    try:
        node.wait_ready(ros)
        sim = Parameter(name="use_sim_time", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True))
        set_request = SetParameters.Request(parameters=[sim])
        (result,) = ros.call(SetParameters, f"{node.fqn}/set_parameters", set_request).results
        assert result.successful, result.reason
        clock_pub = ros.publisher(Clock, f"{node.ns}/clock", QoSProfile(depth=10))
        for sec, nanosec in ((-1, 0), (-(2**31), 0), (-1, 999_999_999), (5, 4_294_967_295), (2**31 - 1, 999_999_999)):
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = sec, nanosec
            for _ in range(20):  # the node's /clock subscription is best effort, depth 1
                clock_pub.publish(msg)
                time.sleep(0.002)
        time.sleep(0.5)
        assert node.proc.poll() is None, node.text()
        good = Clock()
        good.clock.sec = 100
        answers: list[ComputePath.Response] = []

        def answered_at_sim_time() -> bool:
            clock_pub.publish(good)
            answers.append(ros.call(ComputePath, f"{node.fqn}/compute_path", request()))
            return stamp_ns(answers[-1].path.header.stamp) == 100_000_000_000

        assert wait_for(answered_at_sim_time, 20.0, poll=0.05), node.text()
        check_response(answers[-1])
        assert node.proc.poll() is None, node.text()
    finally:
        status = node.stop()
    assert status == 0, node.text()
    log = node.text()  # a refused /clock is a bad message, named in one warning, not a bug with a traceback
    assert f"refused a message on {node.ns}/clock: Seconds value must not be negative" in log, log
    assert "Traceback" not in log, log


def _call_many(ros: RosEnv, name: str, requests: list[ComputePath.Request], clients: int,
               timeout: float) -> list[ComputePath.Response | None]:
    """Send all requests at once, round robin over ``clients`` clients; the answers (None: none in time)."""
    made = [ros.probe.create_client(ComputePath, name, qos_profile=SERVICE_QOS) for _ in range(clients)]
    try:
        for c in made:
            assert c.wait_for_service(timeout_sec=STARTUP_TIMEOUT)
        futures = [made[i % clients].call_async(r) for i, r in enumerate(requests)]
        wait_for(lambda: all(f.done() for f in futures), timeout)
        return [f.result() if f.done() else None for f in futures]
    finally:
        for c in made:
            ros.run_in_executor(lambda c=c: ros.probe.destroy_client(c))


def test_200_concurrent_calls_from_4_clients_are_all_answered(ros: RosEnv, tmp_path: FsPath) -> None:
    """Item 6: 200 compute_path calls in flight from 4 clients: 200 answers, each valid."""
    node = Proc(ros, tmp_path / "node.log")
    try:
        node.wait_ready(ros)
        lengths = [LENGTH + 0.01 * i for i in range(200)]
        answers = _call_many(ros, f"{node.fqn}/compute_path", [request(L) for L in lengths], 4, 60.0)
        assert sum(a is not None for a in answers) == 200, f"{sum(a is not None for a in answers)}/200 answered"
        for resp, length in zip(answers, lengths):
            check_response(resp, length)
    finally:
        status = node.stop()
    assert status == 0, node.text()


def test_slow_request_does_not_starve_quick_ones(ros: RosEnv, tmp_path: FsPath) -> None:
    """Item 6: a request of L = 800 m (a 16 000-pose Path, most of a second to build and send) in flight: quick
    requests sent after it are all answered before it."""
    node = Proc(ros, tmp_path / "node.log")
    try:
        node.wait_ready(ros)
        name = f"{node.fqn}/compute_path"
        slow_client = ros.probe.create_client(ComputePath, name, qos_profile=SERVICE_QOS)
        try:
            assert slow_client.wait_for_service(timeout_sec=STARTUP_TIMEOUT)
            slow = slow_client.call_async(request(SLOW_LENGTH))
            time.sleep(0.2)  # the slow request is being worked on
            answers = _call_many(ros, name, [request(LENGTH + 0.01 * i) for i in range(10)], 2, 30.0)
            slow_done_after_quick = not slow.done()
            assert wait_for(slow.done, 60.0), node.text()
        finally:
            ros.run_in_executor(lambda: ros.probe.destroy_client(slow_client))
        assert all(a is not None for a in answers)
        for i, resp in enumerate(answers):
            check_response(resp, LENGTH + 0.01 * i)
        assert slow_done_after_quick, "the quick requests waited for the slow one"
        big = slow.result()
        assert big.error_code == ComputePath.Response.NONE, big.error_msg
        check_response(big, SLOW_LENGTH)
    finally:
        status = node.stop()
    assert status == 0, node.text()


@pytest.mark.parametrize("run", range(3))
def test_sigterm_under_load_exits_quietly(ros: RosEnv, tmp_path: FsPath, run: int) -> None:
    """Item 7: SIGTERM while topic inputs and service calls keep the node busy: rc 0, no traceback, no ERROR."""
    node = Proc(ros, tmp_path / "node.log")
    stop = threading.Event()
    try:
        node.wait_ready(ros)
        start_pub = ros.publisher(PoseStamped, f"{node.ns}/start_pose")
        goal_pub = ros.publisher(PoseStamped, f"{node.ns}/goal_pose")
        length_pub = ros.publisher(Float64, f"{node.ns}/desired_length")
        start_pub.publish(pose_msg(*START))
        goal_pub.publish(pose_msg(*GOAL))
        client = ros.probe.create_client(ComputePath, f"{node.fqn}/compute_path", qos_profile=SERVICE_QOS)
        assert client.wait_for_service(timeout_sec=STARTUP_TIMEOUT)

        def load() -> None:
            i = 0
            while not stop.is_set():
                length_pub.publish(Float64(data=LENGTH + 0.001 * i))
                if i % 5 == 0:
                    client.call_async(request(LENGTH + 0.001 * i))
                i += 1
                time.sleep(0.002)

        loader = threading.Thread(target=load, daemon=True)
        loader.start()
        time.sleep(0.5 + 0.1 * run)
        status = node.stop(signal.SIGTERM)
    finally:
        stop.set()
        status = node.stop(signal.SIGTERM)
    log = node.text()
    assert status == 0, log
    assert "Traceback" not in log and "ERROR" not in log, log
    assert "planned" in log, log  # it was under load
    ros.run_in_executor(lambda: ros.probe.destroy_client(client))
    for pub in (start_pub, goal_pub, length_pub):
        ros.run_in_executor(lambda pub=pub: ros.probe.destroy_publisher(pub))


@pytest.mark.parametrize("delay", [0.2, 0.35, 0.6, 1.0])
def test_signal_while_starting_exits_quietly(ros: RosEnv, tmp_path: FsPath, delay: float) -> None:
    """Item 7: SIGINT (or SIGTERM) while the executable still imports numpy, scipy and rclpy, or while
    rclpy starts: rc 0, no traceback (before: a KeyboardInterrupt traceback and rc -2 up to ~0.6 s)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        node = Proc(ros, tmp_path / f"node_{sig}.log")
        time.sleep(delay)
        status = node.stop(sig)
        log = node.text()
        assert status == 0, f"signal {sig} after {delay} s: rc {status}\n{log}"
        assert "Traceback" not in log, log


def test_duplicate_name_and_params_file_for_another_node_are_reported(ros: RosEnv, tmp_path: FsPath) -> None:
    """Items 8 and 10: a second node of the same name warns; a params file keyed ``ccc_planner_node:`` (the
    executable, not the node) and an unknown parameter name are reported with the node's real name."""
    params = tmp_path / "params.yaml"
    params.write_text("ccc_planner_node:\n  ros__parameters:\n    minimum_turning_radius: 2.0\n"
                      "/**:\n  ros__parameters:\n    minimum_turning_raduis: 2.0\n")
    first = Proc(ros, tmp_path / "first.log", "--params-file", str(params))
    second = None
    try:
        first.wait_ready(ros)
        second = Proc(ros, tmp_path / "second.log", ns=first.ns)
        second.wait_ready(ros)
        named = f"another node is named {first.fqn}"
        assert wait_for(lambda: named in first.text() + second.text(), 15.0), first.text() + second.text()
        text = first.text()
        assert "'ccc_planner_node' matches no node here" in text and repr(first.fqn) in text, text
        assert "unknown parameter 'minimum_turning_raduis'" in text, text
        # item 19: the ready line says what the node waits for and what to run to make it plan
        ready = next(line for line in text.splitlines() if "ready:" in line)
        assert all(f"{first.ns}/{t}" in ready for t in ("start_pose", "goal_pose", "desired_length")), ready
        assert f"{first.fqn}/compute_path" in ready and "make feed" in ready, ready
    finally:
        statuses = [p.stop() for p in (first, second) if p is not None]
    assert statuses == [0, 0], first.text()


def test_hostile_pass_on_every_topic_and_service(ros: RosEnv, tmp_path: FsPath) -> None:
    """Item 5: every input topic and both services get hostile values (NaN, inf, 1e300, denormal, -0.0, huge
    frame ids, huge strings) and wrong-type publishers on the input names; the node stays up, refuses each
    service request with a code and a message, and then plans a good request (checked by the validator)."""
    node = Proc(ros, tmp_path / "node.log")
    try:
        node.wait_ready(ros)
        # wrong-type publishers on the input names: DDS does not match them; the node must not mind
        wrong = [ros.probe.create_publisher(String, f"{node.ns}/desired_length", 10),
                 ros.probe.create_publisher(Float64, f"{node.ns}/start_pose", 10)]
        for _ in range(20):
            wrong[0].publish(String(data="x" * 10_000))
            wrong[1].publish(Float64(data=math.nan))
        for pub in wrong:  # one process may not have two types on a topic name
            ros.run_in_executor(lambda pub=pub: ros.probe.destroy_publisher(pub))
        pubs = {t: ros.publisher(m, f"{node.ns}/{t}") for t, m in (
            ("start_pose", PoseStamped), ("initialpose", PoseWithCovarianceStamped), ("goal_pose", PoseStamped),
            ("desired_length", Float64), ("desired_arrival_time", Float64))}
        numbers = [math.nan, math.inf, -math.inf, 1e300, -1e300, 5e-324, -0.0, 0.0, -1.0, 1e10]
        frames = ["", "/map", "m" * 100_000, "odom"]
        for i, v in enumerate(numbers * 3):
            pose = pose_msg(*START, frame=frames[i % len(frames)] if i % 3 == 0 else "map")
            pose.pose.position.x = v if i % 2 else 0.0
            pose.pose.orientation.w = v if i % 5 == 0 else pose.pose.orientation.w
            estimate = PoseWithCovarianceStamped(header=pose.header)
            estimate.pose.pose = pose.pose
            estimate.pose.covariance = [v] * 36
            pubs["start_pose" if i % 2 else "initialpose"].publish(pose if i % 2 else estimate)
            pubs["goal_pose"].publish(pose_msg(*GOAL, frame=frames[(i + 1) % len(frames)]))
            pubs["desired_length" if i % 2 else "desired_arrival_time"].publish(Float64(data=v))
        bad_compute = [ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=v)
                       for v in numbers if not (v >= 1e10 and v < 1e12)]
        bad_compute.append(ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=LENGTH,
                                               objective="x" * 10_000))
        for req in bad_compute:
            resp = ros.call(ComputePath, f"{node.fqn}/compute_path", req)
            assert resp.error_code in (ComputePath.Response.INVALID_INPUT, ComputePath.Response.INFEASIBLE_LENGTH), (
                req.desired_length, resp.error_msg)
            assert resp.error_msg and not resp.path.poses
        for r_min in (math.nan, math.inf, -1.0, -0.0 - 1e-300, 1e300):
            req = GetReachableLengths.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), r_min=r_min)
            resp = ros.call(GetReachableLengths, f"{node.fqn}/get_reachable_lengths", req)
            assert resp.error_code == GetReachableLengths.Response.INVALID_INPUT and resp.error_msg, r_min
        huge = GetReachableLengths.Request(start=pose_msg(*START, frame="m" * 100_000),
                                           goal=pose_msg(*GOAL, frame="m" * 100_000))
        resp = ros.call(GetReachableLengths, f"{node.fqn}/get_reachable_lengths", huge)
        assert resp.error_code == GetReachableLengths.Response.INVALID_INPUT, resp.error_msg[:200]
        assert node.proc.poll() is None, node.text()
        check_response(ros.call(ComputePath, f"{node.fqn}/compute_path", request()))
        for pub in pubs.values():
            ros.run_in_executor(lambda pub=pub: ros.probe.destroy_publisher(pub))
    finally:
        status = node.stop()
    assert status == 0, node.text()
    assert "Traceback" not in node.text(), node.text()


@pytest.mark.parametrize("context_ok", [False, True])
def test_a_shutdown_racing_the_signal_handlers_is_quiet(monkeypatch: pytest.MonkeyPatch, context_ok: bool) -> None:
    """rclpy.try_shutdown checks ok() and then shuts down; a SIGTERM's shutdown in between raised RCLError
    "rcl_shutdown already called" out of main() (exit 1, a traceback: seen once in a CI run). The node, the
    simulator, ccc-feed and ccc-mission end through runtime.try_shutdown_quietly, which lets that pass only
    when the context is indeed down."""
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation

    from ccc_planner.ros import runtime

    def racing_shutdown() -> None:
        raise rclpy_implementation.RCLError("failed to shutdown: rcl_shutdown already called on the given context")

    monkeypatch.setattr(rclpy, "try_shutdown", racing_shutdown)
    monkeypatch.setattr(rclpy, "ok", lambda: context_ok)
    if context_ok:
        with pytest.raises(rclpy_implementation.RCLError):
            runtime.try_shutdown_quietly()
    else:
        runtime.try_shutdown_quietly()


#: A SIGINT while the node is built, replayed in its order: rclpy's handler shuts the context down (the node's
#: construction fails on it), then Python's handler raises KeyboardInterrupt at the next bytecode, here the check
#: of the context in the handling of that failure.
SIGINT_DURING_CONSTRUCTION = """
import sys
import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation
import {module} as entry

class Failing:
    def __init__(self, *args, **kwargs):
        rclpy.shutdown()
        raise rclpy_implementation.RCLError("Failed to create lifecycle state machine: rcl node's context is invalid")

setattr(entry, "{node_class}", Failing)
real_ok, raised = rclpy.ok, []

def ok(**kwargs):
    if not raised:
        raised.append(True)
        raise KeyboardInterrupt
    return real_ok(**kwargs)

rclpy.ok = ok
sys.exit(entry.main([]))
"""


@pytest.mark.parametrize("module, node_class", [("ccc_planner.ros.node", "CCCPlannerNode"),
                                                ("ccc_planner.ros.vehicle_sim", "VehicleSimNode")])
def test_sigint_landing_in_the_handling_of_a_failed_start_exits_quietly(ros: RosEnv, module: str,
                                                                        node_class: str) -> None:
    """The order of a SIGINT during the node's construction (seen in a workspace run at 1.0 s after start, rc -2
    and a KeyboardInterrupt traceback): exit status 0, no traceback."""
    import subprocess
    import sys

    code = SIGINT_DURING_CONSTRUCTION.format(module=module, node_class=node_class)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
