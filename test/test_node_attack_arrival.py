"""Attacks on the node's arrival features (issue 13 hardening), in process unless said: odometry the node must
refuse one message at a time (NaN/inf poses, a zero quaternion, stamps going back) without ending the goal or
the following under way; an odometry in another frame (following stops, reported); deadlines and durations that
are not normalised ROS times or lie past its last second; 50 ``~/arrive`` goals from 5 clients at once and a
cancel storm; deactivate + cleanup/shutdown at once while a client waits for the result; SIGINT/SIGTERM while a
goal runs (a subprocess); a malformed ``compute_path`` reference; ``ccc-mission`` with a bad planner name or
duration. Every trajectory received is checked by the independent validator.
"""

from __future__ import annotations

import copy
import math
import os
import signal

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from action_msgs.msg import GoalStatus  # noqa: E402
from builtin_interfaces.msg import Duration, Time  # noqa: E402
from ccc_planner_msgs.action import Arrive  # noqa: E402
from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from ccc_planner_msgs.srv import ComputePath  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.lifecycle import TransitionCallbackReturn  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from ros_helpers import (  # noqa: E402
    VOLATILE_QOS,
    NodeProcess,
    RosEnv,
    TrajectoryView,
    odometry_msg,
    pose_msg,
    wait_for,
)
from test_arrive_action import GOAL, NS, START, R, Vehicle  # noqa: E402
from test_node_deadline import OdometryPlanner, Planner, time_msg  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner.ros.mission import main as mission_main  # noqa: E402

pytestmark = pytest.mark.ros

@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


@pytest.fixture
def vehicle(ros):
    v = Vehicle(ros, odometry_timeout=0.3)
    yield v
    v.close()


def bad_odometry(kind: str, t_ns: int) -> object:
    """An odometry message at START whose pose is refused (``kind``: nan, inf, zero_quaternion)."""
    msg = odometry_msg(*START, t_ns)
    if kind == "nan":
        msg.pose.pose.position.x = math.nan
    elif kind == "inf":
        msg.pose.pose.position.y = math.inf
    else:
        msg.pose.pose.orientation.w = 0.0
        msg.pose.pose.orientation.z = 0.0
    return msg


def send_refused(v: Vehicle, msg: object, handle: object = None) -> None:
    """Publish ``msg`` until the node has refused it (or the goal ``handle`` ended on it)."""
    before = getattr(v.node, "refused_odometry", 0)
    for _ in range(5):
        v.odom.publish(msg)
        if wait_for(lambda: getattr(v.node, "refused_odometry", 0) > before
                    or (handle is not None and handle.status != GoalStatus.STATUS_EXECUTING), 0.5):
            return


@pytest.mark.parametrize("kind", ["nan", "inf", "zero_quaternion"])
def test_a_bad_odometry_pose_is_refused_and_the_goal_goes_on(vehicle: Vehicle, kind: str) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    good = vehicle.node.latest_odometry
    handle = vehicle.send(deadline_ns=vehicle.t_ns + 9 * NS)
    vehicle.path.wait_for(lambda m: m.poses)
    bad = bad_odometry(kind, vehicle.t_ns + NS // 10)
    send_refused(vehicle, bad, handle)
    assert handle.status == GoalStatus.STATUS_EXECUTING, "one bad odometry must not end the goal"
    assert vehicle.node.latest_odometry == good, "a refused odometry is not the vehicle's pose"
    vehicle.drive(1)
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg


def test_an_odometry_stamped_before_the_last_one_is_refused_and_the_goal_goes_on(vehicle: Vehicle) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    t0 = vehicle.t_ns
    handle = vehicle.send(deadline_ns=t0 + 9 * NS)
    vehicle.path.wait_for(lambda m: m.poses)
    vehicle.at(START, t0 + NS // 10)
    vehicle.wait_odometry()
    stale = odometry_msg(*START, t0 + NS // 20)  # reordered on the way (best effort)
    send_refused(vehicle, stale, handle)
    assert handle.status == GoalStatus.STATUS_EXECUTING, "a reordered odometry must not end the goal"
    handle.cancel_goal_async()  # (driving the plan would send odometry stamped before the one at t0 + 0.1 s)
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_CANCELED and result.error_code == R.CANCELED, result.error_msg


def test_a_refused_odometry_is_reported_naming_the_value(ros: RosEnv, vehicle: Vehicle) -> None:
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", VOLATILE_QOS)
    try:
        bad = bad_odometry("nan", vehicle.t_ns)
        send_refused(vehicle, bad)
        status = diagnostics.wait_for(lambda m: any("odom" in s.message and "nan" in s.message for s in m.status
                                                    if s.level == DiagnosticStatus.WARN))
        assert status is not None, vehicle.node.refused_odometry
        assert vehicle.node.latest_odometry is None
    finally:
        ros.run_in_executor(lambda: ros.probe.destroy_subscription(diagnostics.subscription))


@pytest.mark.parametrize(("deadline", "named"), [
    (Time(sec=5, nanosec=1_000_000_000), "nanosec"),
    (Time(sec=5, nanosec=4_294_967_295), "nanosec"),
])
def test_a_goal_whose_deadline_is_not_a_normalised_time_is_refused(vehicle: Vehicle, deadline: Time,
                                                                   named: str) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    future = vehicle.client.send_goal_async(Arrive.Goal(goal=pose_msg(*GOAL), deadline=deadline))
    assert wait_for(future.done)
    status, result = vehicle.result(future.result())
    assert status == GoalStatus.STATUS_ABORTED and result.error_code == R.INVALID_INPUT, result
    assert named in result.error_msg and str(deadline.nanosec) in result.error_msg, result.error_msg
    assert not vehicle.plans(), "no path for a refused deadline"


def test_an_arrival_deadline_that_is_not_a_normalised_time_is_refused(ros: RosEnv) -> None:
    p = Planner(ros)
    try:
        t0 = 10 * NS
        p.pub("start_pose", pose_msg(*START, stamp_ns=t0))
        p.send(goal=pose_msg(*GOAL))
        p.pub("arrival_deadline", Time(sec=19, nanosec=1_500_000_000))  # would be 20.5 s, silently
        st = p.status(lambda s: s.level == DiagnosticStatus.WARN)
        assert "arrival_deadline.nanosec" in st.message and "1500000000" in st.message, st.message
        assert not [m for m in p.traj.snapshot() if m.segments], "no path for a refused deadline"
        p.pub("arrival_deadline", time_msg(t0 + 9 * NS))  # the node keeps serving
        p.sent_lengths.append(9.0)
        p.wait_plan(9.0)
    finally:
        p.close()


def test_fifty_goals_from_five_clients_at_once_are_all_answered(ros: RosEnv, vehicle: Vehicle) -> None:
    """rclpy's default action QoS keeps 10 requests: 38 of these 50 goals went unanswered before."""
    vehicle.at(START)
    vehicle.wait_odometry()
    clients = [vehicle.client] + [ActionClient(ros.probe, Arrive, f"{vehicle.fqn}/arrive") for _ in range(4)]
    try:
        assert all(c.wait_for_server(timeout_sec=5.0) for c in clients)
        deadline = Time(sec=vehicle.t_ns // NS + 20)
        futures = [c.send_goal_async(Arrive.Goal(goal=pose_msg(*GOAL), deadline=deadline))
                   for _ in range(10) for c in clients]
        assert wait_for(lambda: all(f.done() for f in futures), 10.0), sum(f.done() for f in futures)
        handles = [f.result() for f in futures]
        assert all(h.accepted for h in handles)
        results = [h.get_result_async() for h in handles]
        for h in handles:  # a cancel storm: every goal, the finished ones too
            h.cancel_goal_async()
        assert wait_for(lambda: all(f.done() for f in results), 10.0), sum(f.done() for f in results)
        codes = [f.result().result.error_code for f in results]
        assert codes.count(R.PREEMPTED) == 49 and codes.count(R.CANCELED) == 1, codes
        assert vehicle.node.arrive.mission is None
    finally:
        ros.run_in_executor(lambda: [c.destroy() for c in clients[1:]])


def test_a_time_to_arrive_beyond_the_last_ros_time_is_refused_naming_it(vehicle: Vehicle) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    request = Arrive.Goal(goal=pose_msg(*GOAL), time_to_arrive=Duration(sec=2**31 - 1, nanosec=999_999_999))
    future = vehicle.client.send_goal_async(request)
    assert wait_for(future.done)
    status, result = vehicle.result(future.result())
    assert status == GoalStatus.STATUS_ABORTED and result.error_code == R.INVALID_INPUT, result
    assert "time_to_arrive" in result.error_msg and "2147483647" in result.error_msg, result.error_msg
    assert not vehicle.plans()


def _reference_attacks() -> list:
    def nan_radius(t: CCCTrajectory) -> None:
        t.segments[0].signed_radius = math.nan

    def apart(t: CCCTrajectory) -> None:
        t.segments[1].start_x += 5.0

    def repeated(t: CCCTrajectory) -> None:  # 102 segments, each run of three back at the start
        t.segments = list(t.segments) * 34

    def other_frame(t: CCCTrajectory) -> None:
        t.header.frame_id = "odom"

    return [
        pytest.param(nan_radius, ComputePath.Response.INVALID_INPUT, "reference.segments[0].signed_radius = nan",
                     id="nan_radius"),
        pytest.param(apart, ComputePath.Response.INVALID_INPUT, "reference.segments[1].start",
                     id="not_joining"),
        pytest.param(repeated, ComputePath.Response.INVALID_INPUT, "reference.segments = ",
                     id="102_segments"),
        pytest.param(other_frame, ComputePath.Response.FRAME_MISMATCH, "reference.header.frame_id = 'odom'",
                     id="other_frame"),
    ]


@pytest.mark.parametrize(("spoil", "code", "named"), _reference_attacks())
def test_compute_path_refuses_a_malformed_reference_naming_it(ros: RosEnv, vehicle: Vehicle, spoil, code: int,
                                                              named: str) -> None:
    name = f"{vehicle.fqn}/compute_path"
    request = ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=9.0)
    reference = ros.call(ComputePath, name, request).trajectory
    assert_valid_path(TrajectoryView(reference), START, GOAL, 9.0, 1.0)
    request.objective, request.desired_length, request.reference = "nearest", 9.5, copy.deepcopy(reference)
    good = ros.call(ComputePath, name, request)  # the unspoilt reference is taken
    assert good.error_code == ComputePath.Response.NONE, good.error_msg
    assert_valid_path(TrajectoryView(good.trajectory), START, GOAL, 9.5, 1.0)
    spoil(request.reference)
    response = ros.call(ComputePath, name, request)
    assert response.error_code == code and named in response.error_msg, (response.error_code, response.error_msg)
    assert not response.trajectory.segments and not response.path.poses


@pytest.mark.parametrize("transition", ["cleanup", "shutdown"])
def test_a_goal_ended_by_deactivate_and_cleanup_at_once_still_gets_its_result(ros: RosEnv, transition: str) -> None:
    """As Nav2's lifecycle manager does on reset/shutdown: deactivate, then at once cleanup (or shutdown). The
    action server was destroyed before the result of the goal that deactivate ended went out."""
    v = Vehicle(ros, odometry_timeout=0.3)
    try:
        node = v.node
        v.at(START, node.get_clock().now().nanoseconds)
        v.wait_odometry()
        handle = v.send(time_to_arrive=9.0)
        result = handle.get_result_async()  # (a client asks for the result at once)
        v.traj.wait_for(lambda m: m.segments)
        assert wait_for(lambda: bool(node.arrive.mission and node.arrive.mission.follower))
        second = node.trigger_cleanup if transition == "cleanup" else node.trigger_shutdown
        states = ros.run_in_executor(lambda: [node.trigger_deactivate(), second()])
        assert all(s == TransitionCallbackReturn.SUCCESS for s in states), states
        assert wait_for(result.done, 3.0), "the client never got the result"
        assert result.result().status == GoalStatus.STATUS_ABORTED
        assert result.result().result.error_code == R.UNKNOWN and "deactivated" in result.result().result.error_msg
        if transition == "cleanup":  # configure again: one server, goals accepted again
            states = ros.run_in_executor(lambda: [node.trigger_configure(), node.trigger_activate()])
            assert all(s == TransitionCallbackReturn.SUCCESS for s in states), states
            assert v.client.wait_for_server(timeout_sec=5.0)
            v.at(START, node.get_clock().now().nanoseconds)
            v.wait_odometry()
            again = v.send(time_to_arrive=9.0)
            again.cancel_goal_async()
            assert v.result(again)[1].error_code == R.CANCELED
    finally:
        v.close()


def test_ccc_mission_refuses_a_bad_planner_name_and_a_huge_time_to_arrive(capsys) -> None:
    """Before: a space in --planner raised a ValueError traceback; --time-to-arrive 1e300 failed only when the
    goal was built (Duration overflow), after waiting for the server."""
    assert mission_main(["--goal", "1", "2", "0", "--planner", "a b", "--timeout", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "invalid --planner = 'a b'" in err and "Traceback" not in err, err
    with pytest.raises(SystemExit) as exit_info:
        mission_main(["--goal", "1", "2", "0", "--time-to-arrive", "1e300", "--relative", "--timeout", "0.5"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "--time-to-arrive must be at most 2147483647 s" in err and "1e+300" in err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_a_goal_runs_stops_the_node_cleanly(ros: RosEnv, tmp_path, sig: int) -> None:
    """Before: destroy_node ended the goal through the shut-down executor: exit 1 with a traceback."""
    with NodeProcess(ros.domain_id, tmp_path / "node.log", "-p", "odometry_timeout:=30.0") as proc:
        odom = ros.publisher(Odometry, f"{proc.ns}/odom", qos_profile_sensor_data, subscribers=0)
        client = ActionClient(ros.probe, Arrive, f"{proc.fqn}/arrive")
        try:
            assert client.wait_for_server(timeout_sec=15.0), proc.text()
            assert wait_for(lambda: odom.get_subscription_count() > 0)
            now = ros.probe.get_clock().now().nanoseconds
            sent = 0

            def odometry_until(done: object, seconds: float) -> bool:
                """Odometry every 10 ms (stamps increasing) until ``done()`` or ``seconds`` passed."""
                nonlocal sent
                for _ in range(round(seconds / 0.01)):
                    odom.publish(odometry_msg(*START, now + sent))
                    sent += 1
                    if wait_for(done, 0.01):
                        return True
                return False

            odometry_until(lambda: False, 0.2)
            for _ in range(5):  # (a goal request of a new client to another process can go unanswered: again)
                future = client.send_goal_async(Arrive.Goal(goal=pose_msg(*GOAL), time_to_arrive=Duration(sec=9)))
                if odometry_until(future.done, 2.0):
                    break
            assert future.done() and future.result().accepted
            assert odometry_until(lambda: "~/arrive: planned" in proc.text(), 10.0), proc.text()
            code = proc.stop(sig)
        finally:
            ros.run_in_executor(lambda: (client.destroy(), ros.probe.destroy_publisher(odom)))
        text = proc.text()
        assert code == 0 and "Traceback" not in text, text


def test_following_stopped_by_an_odometry_in_another_frame_is_reported(ros: RosEnv) -> None:
    """Before: only logged; /diagnostics still said the last plan was fine."""
    p = OdometryPlanner(ros)
    try:
        p.send(goal=pose_msg(*GOAL))
        now = p.node.get_clock().now().nanoseconds
        p.at(START, now)
        p.pub("arrival_deadline", time_msg(now + 9 * NS))
        plan = p.traj.wait_for(lambda m: m.segments)
        assert_valid_path(TrajectoryView(plan), START, GOAL, 9.0, 1.0)
        p.sent_lengths.append(9.0)
        assert wait_for(lambda: p.node.topics.follower is not None)
        p.deliver(odometry_msg(0.1, 0.0, 0.0, now + NS // 10, "odom"))
        st = p.status(lambda s: s.level == DiagnosticStatus.WARN)
        assert "stopped following" in st.message and "'odom'" in st.message, st.message
        assert p.node.topics.follower is None
    finally:
        p.close()
