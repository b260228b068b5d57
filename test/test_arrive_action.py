"""The ``~/arrive`` action of the planner node, in process: the test is the vehicle, publishing odometry along
each Path the node publishes exactly by the poses' stamps (so ROS time is what the odometry stamps say, no
sleeps), and checks every trajectory with the independent validator.

Covered: arrival on time (result, feedback, the Path's time stamps), an unreachable deadline (lateness and
DEADLINE_MISSED), bad goals (codes and messages naming the value; the node keeps serving), NO_ODOMETRY,
cancel (CANCELED, an empty Path), preemption (PREEMPTED), deactivation, and a long run of goals,
preemptions and cancels.
"""

from __future__ import annotations

import math
import os
import time

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from action_msgs.msg import GoalStatus  # noqa: E402
from builtin_interfaces.msg import Duration, Time  # noqa: E402
from ccc_planner_msgs.action import Arrive  # noqa: E402
from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from ccc_planner_msgs.srv import ComputePath  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from ros_helpers import (  # noqa: E402
    RosEnv,
    TrajectoryView,
    odometry_along,
    odometry_msg,
    pose_msg,
    stamp_ns,
    unique_namespace,
    wait_for,
)
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402
from ccc_planner.ros.node import CCCPlannerNode  # noqa: E402

pytestmark = pytest.mark.ros

R = Arrive.Result
START, GOAL = (0.0, 0.0, 0.0), (3.0, 2.0, math.pi / 2)
SHORTEST = reachable_lengths(START, GOAL, 1.0).intervals[0][0]
NS = 1_000_000_000
#: Odometry messages the test vehicle may send at once (the node's best-effort queue keeps the last 10).
BURST = 8


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


class Vehicle:
    """A planner node in its own namespace, an ``~/arrive`` client, and the test as the vehicle (odometry)."""

    def __init__(self, ros: RosEnv, **params: object) -> None:
        self.ros, self.ns = ros, unique_namespace("arr")
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = CCCPlannerNode(context=ros.context, namespace=self.ns, parameter_overrides=overrides)
        ros.add_node(self.node)
        self.fqn = self.node.get_fully_qualified_name()
        self.client = ActionClient(ros.probe, Arrive, f"{self.fqn}/arrive")
        assert self.client.wait_for_server(timeout_sec=10.0)
        self.odom = ros.publisher(Odometry, f"{self.ns}/odom", qos_profile_sensor_data)
        self.path = ros.collect(Path, f"{self.ns}/path")
        self.traj = ros.collect(CCCTrajectory, f"{self.ns}/trajectory")
        self.feedback: list = []
        self.t_ns = self.node.get_clock().now().nanoseconds  # the vehicle's time: its odometry stamps

    def at(self, pose: tuple, t_ns: int | None = None, frame: str = "map") -> None:
        """Publish one odometry at ``pose`` (at the vehicle's time, or ``t_ns``)."""
        self.t_ns = self.t_ns if t_ns is None else t_ns
        self._last = odometry_msg(*pose, self.t_ns, frame)
        self.odom.publish(self._last)

    def wait_odometry(self) -> None:
        """Wait until the node has the last odometry of :meth:`at` (sent again if it was lost)."""
        if self.node.latest_odometry is None or stamp_ns(self.node.latest_odometry.header.stamp) != self.t_ns:
            self.deliver(self._last)

    def send(self, goal: tuple = GOAL, time_to_arrive: float | None = None, deadline_ns: int | None = None,
             frame: str = "map", objective: str = "") -> object:
        """Send a goal; returns its (accepted) ClientGoalHandle."""
        request = Arrive.Goal(goal=pose_msg(*goal, frame=frame), objective=objective)
        if deadline_ns is not None:
            request.deadline = Time(sec=deadline_ns // NS, nanosec=deadline_ns % NS)
        if time_to_arrive is not None:
            request.time_to_arrive = Duration(sec=int(time_to_arrive), nanosec=round(time_to_arrive % 1 * NS))
        future = self.client.send_goal_async(request, feedback_callback=lambda m: self.feedback.append(m.feedback))
        assert wait_for(future.done), "no goal response"
        handle = future.result()
        assert handle.accepted
        return handle

    def result(self, handle: object) -> tuple[int, object]:
        future = handle.get_result_async()
        assert wait_for(future.done), "no result"
        return future.result().status, future.result().result

    def plans(self, after: int = 0) -> list[CCCTrajectory]:
        return [m for m in self.traj.snapshot()[after:] if m.segments]

    def drive(self, count: int, every: int = 25) -> None:
        """Drive the newest Path (of ``count`` received) by its stamps (every ``every``-th pose), then stay at its
        end 0.3 s longer. Up to ``BURST`` odometry messages go at once (the node's queue holds 10), more are
        sent one at a time, each taken by the node before the next."""
        path = self.path.wait_for(lambda m: m.poses, after=count - 1)
        odometry = odometry_along(path, every)
        end = odometry_along(path)[-1]
        self.t_ns = stamp_ns(path.poses[-1].header.stamp) + 300_000_000
        end.header.stamp = Time(sec=self.t_ns // NS, nanosec=self.t_ns % NS)
        messages = [*odometry, end]
        for i, msg in enumerate(messages):
            if len(messages) > BURST or i == len(messages) - 1:
                self.deliver(msg)
            else:
                self.odom.publish(msg)

    def deliver(self, msg: Odometry) -> None:
        """Publish an odometry until the node has it (best effort: a message can be lost under load)."""
        t = stamp_ns(msg.header.stamp)
        for _ in range(50):
            self.odom.publish(msg)
            if wait_for(lambda: self.node.latest_odometry is not None
                        and stamp_ns(self.node.latest_odometry.header.stamp) == t, 0.2, poll=2e-4):
                return
        raise AssertionError(f"the node never got the odometry stamped {t}")

    def check_paths(self) -> int:
        """Every trajectory received is a valid path to the goal; every Path is stamped at ``speed`` 1 m/s from
        its start. Returns how many plans were checked."""
        for traj in self.plans():
            start = (traj.segments[0].start_x, traj.segments[0].start_y, traj.segments[0].start_heading)
            end = traj.segments[-1]
            assert_valid_path(TrajectoryView(traj), start, (end.end_x, end.end_y, end.end_heading), traj.length, 1.0)
        for path in self.path.snapshot():
            stamps = [stamp_ns(p.header.stamp) for p in path.poses]
            assert stamps == sorted(stamps)
            if len(path.poses) > 1:
                chord = math.dist((path.poses[0].pose.position.x, path.poses[0].pose.position.y),
                                  (path.poses[1].pose.position.x, path.poses[1].pose.position.y))
                assert (stamps[1] - stamps[0]) / NS == pytest.approx(chord, rel=1e-3, abs=1e-6)
        return len(self.plans())

    def close(self) -> None:
        try:
            self.check_paths()
        finally:
            def destroy() -> None:
                self.client.destroy()
                for c in (self.path, self.traj):
                    self.ros.probe.destroy_subscription(c.subscription)
                self.ros.probe.destroy_publisher(self.odom)

            self.ros.run_in_executor(destroy)
            self.ros.remove_node(self.node)


@pytest.fixture
def vehicle(ros):
    v = Vehicle(ros, odometry_timeout=0.3)
    yield v
    v.close()


def test_a_duration_under_sim_time_before_the_first_clock_counts_from_the_odometry(ros: RosEnv) -> None:
    """use_sim_time and no /clock yet (the node's clock reads 0), odometry stamped 50 s: a goal with time_to_arrive
    9 s is due at 59 s (was refused: "needs a running clock", seen in a colcon workspace run of ccc-mission)."""
    v = Vehicle(ros, use_sim_time=True, odometry_timeout=2.0)
    try:
        assert v.node.get_clock().now().nanoseconds == 0
        v.at(START, 50 * NS)
        v.wait_odometry()
        handle = v.send(time_to_arrive=9.0)
        v.drive(1, every=1)
        status, result = v.result(handle)
        assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg
        assert stamp_ns(result.arrival_time) == pytest.approx(59 * NS, abs=1e6) and abs(result.arrival_error) < 1e-3
        assert v.plans()[0].length == pytest.approx(9.0, abs=1e-9)
    finally:
        v.close()


def test_a_goal_arrives_on_time(vehicle: Vehicle) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    deadline = vehicle.t_ns + 9 * NS
    handle = vehicle.send(deadline_ns=deadline)
    vehicle.drive(1, every=1)
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg
    assert abs(result.arrival_error) < 1e-3 and stamp_ns(result.arrival_time) == pytest.approx(deadline, abs=1e6)
    assert result.position_error < 1e-6 and result.heading_error < 1e-6 and result.replans == 0
    plan = vehicle.plans()[0]
    assert plan.length == pytest.approx(9.0, abs=1e-9), "length = speed x (deadline - departure)"
    path = vehicle.path.snapshot()[0]
    assert stamp_ns(path.poses[0].header.stamp) == vehicle.t_ns - 9 * NS - 300_000_000
    assert stamp_ns(path.poses[-1].header.stamp) == pytest.approx(deadline, abs=1e3), "the goal is due at the deadline"
    assert vehicle.feedback and vehicle.feedback[0].predicted_lateness == pytest.approx(0.0, abs=1e-9)
    assert stamp_ns(vehicle.feedback[0].predicted_arrival_time) == pytest.approx(deadline, abs=1e3)


def test_time_to_arrive_counts_from_acceptance(vehicle: Vehicle) -> None:
    vehicle.at(START, vehicle.node.get_clock().now().nanoseconds)
    vehicle.wait_odometry()
    before = vehicle.node.get_clock().now().nanoseconds
    handle = vehicle.send(time_to_arrive=8.5)
    after = vehicle.node.get_clock().now().nanoseconds
    plan = vehicle.traj.wait_for(lambda m: m.segments)
    # departure = the odometry's stamp; the deadline = acceptance + 8.5 s, somewhere in [before, after]
    assert before + 8.5 * NS - vehicle.t_ns - 1e3 <= plan.length * NS <= after + 8.5 * NS - vehicle.t_ns + 1e3
    handle.cancel_goal_async()
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_CANCELED and result.error_code == R.CANCELED


def test_an_unreachable_deadline_reports_lateness_then_deadline_missed(ros: RosEnv) -> None:
    v = Vehicle(ros, arrival_grace_time=0.5)
    try:
        v.at(START)
        v.wait_odometry()
        handle = v.send(deadline_ns=v.t_ns + 2 * NS)  # shorter than the shortest path
        plan = v.traj.wait_for(lambda m: m.segments)
        assert plan.length == pytest.approx(SHORTEST, rel=1e-9), "the reachable length nearest to the deadline"
        assert wait_for(lambda: v.feedback)
        assert v.feedback[0].predicted_lateness == pytest.approx(SHORTEST - 2.0, abs=1e-6)
        v.at(START, v.t_ns + 3 * NS)  # the vehicle never moved: 1 s after the deadline, grace 0.5 s
        status, result = v.result(handle)
        assert status == GoalStatus.STATUS_ABORTED and result.error_code == R.DEADLINE_MISSED, result.error_msg
        assert math.isnan(result.arrival_error)
        assert result.position_error == pytest.approx(math.dist(START[:2], GOAL[:2]))
    finally:
        v.close()


@pytest.mark.parametrize(("goal", "kwargs", "code", "named"), [
    ((math.nan, 2.0, 0.0), {"time_to_arrive": 9.0}, R.INVALID_INPUT, "goal.pose.position.x"),
    (GOAL, {"time_to_arrive": 9.0, "objective": "fastest"}, R.INVALID_INPUT, "'fastest'"),
    (GOAL, {"time_to_arrive": 9.0, "objective": "nearest"}, R.INVALID_INPUT, "'nearest'"),
    (GOAL, {}, R.INVALID_INPUT, "time_to_arrive"),
    (GOAL, {"time_to_arrive": 9.0, "frame": "odom"}, R.FRAME_MISMATCH, "'odom'"),
    (GOAL, {"time_to_arrive": 9.0, "frame": ""}, R.INVALID_INPUT, "frame_id is empty"),
])
def test_bad_goals_end_with_their_code_and_the_node_keeps_serving(vehicle: Vehicle, goal, kwargs, code,
                                                                  named) -> None:
    vehicle.at(START, vehicle.node.get_clock().now().nanoseconds)
    vehicle.wait_odometry()
    good = vehicle.send(time_to_arrive=9.0)
    vehicle.traj.wait_for(lambda m: m.segments)
    status, result = vehicle.result(vehicle.send(goal, **kwargs))
    assert status == GoalStatus.STATUS_ABORTED and result.error_code == code and named in result.error_msg, result
    # the goal under way goes on (a bad goal preempts nothing) and can still arrive
    assert good.status == GoalStatus.STATUS_EXECUTING
    vehicle.drive(1)
    status, result = vehicle.result(good)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg


def test_no_odometry(vehicle: Vehicle) -> None:
    started = time.monotonic()
    status, result = vehicle.result(vehicle.send(time_to_arrive=9.0))
    assert status == GoalStatus.STATUS_ABORTED and result.error_code == R.NO_ODOMETRY
    assert f"{vehicle.ns}/odom" in result.error_msg and time.monotonic() - started >= 0.3


def test_odometry_arriving_within_the_wait_starts_the_goal(ros: RosEnv) -> None:
    v = Vehicle(ros, odometry_timeout=10.0)
    try:
        handle = v.send(deadline_ns=v.t_ns + 9 * NS)
        v.at(START)
        v.wait_odometry()
        v.drive(1)
        status, result = v.result(handle)
        assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg
    finally:
        v.close()


def test_each_odometry_is_validated_once_while_following(vehicle: Vehicle, monkeypatch) -> None:
    """The node converts and checks an odometry's pose once, when it takes the message in (before: the follower
    converted it again, and the goal's acceptance once more)."""
    from ccc_planner.ros import convert

    vehicle.at(START)
    vehicle.wait_odometry()
    counts = {"accepted": 0, "converted": 0}
    accept, pose_from_msg = vehicle.node.odometry.accept, convert.pose_from_msg

    def counting_accept(msg, following):
        counts["accepted"] += 1
        return accept(msg, following)

    def counting_pose_from_msg(msg, name):
        counts["converted"] += name == "odom.pose.pose"
        return pose_from_msg(msg, name)

    monkeypatch.setattr(vehicle.node.odometry, "accept", counting_accept)
    monkeypatch.setattr(convert, "pose_from_msg", counting_pose_from_msg)
    handle = vehicle.send(deadline_ns=vehicle.t_ns + 9 * NS)
    vehicle.drive(1, every=10)
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg
    assert counts["accepted"] > 10 and counts["converted"] == counts["accepted"], counts


def test_cancel_stops_and_clears_the_path(vehicle: Vehicle) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    handle = vehicle.send(deadline_ns=vehicle.t_ns + 9 * NS)
    vehicle.path.wait_for(lambda m: m.poses)
    cancel = handle.cancel_goal_async()
    assert wait_for(cancel.done) and cancel.result().goals_canceling
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_CANCELED and result.error_code == R.CANCELED
    assert vehicle.path.wait_for(lambda m: not m.poses).header.frame_id == "map"
    count = len(vehicle.path.snapshot())
    vehicle.at((1.0, 0.5, 0.3), vehicle.t_ns + NS)  # off the old plan: nobody replans
    vehicle.wait_odometry()
    assert len(vehicle.path.snapshot()) == count


def test_a_new_goal_preempts_the_running_one(vehicle: Vehicle) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    first = vehicle.send(deadline_ns=vehicle.t_ns + 9 * NS)
    vehicle.traj.wait_for(lambda m: m.segments)
    second = vehicle.send((4.0, 1.0, 0.0), deadline_ns=vehicle.t_ns + 10 * NS)
    status, result = vehicle.result(first)
    assert status == GoalStatus.STATUS_ABORTED and result.error_code == R.PREEMPTED
    vehicle.drive(2)
    status, result = vehicle.result(second)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == R.NONE, result.error_msg


def test_deactivation_ends_the_goal(vehicle: Vehicle) -> None:
    vehicle.at(START)
    vehicle.wait_odometry()
    handle = vehicle.send(deadline_ns=vehicle.t_ns + 9 * NS)
    vehicle.traj.wait_for(lambda m: m.segments)
    assert vehicle.ros.run_in_executor(vehicle.node.trigger_deactivate) is not None
    status, result = vehicle.result(handle)
    assert status == GoalStatus.STATUS_ABORTED and result.error_code == R.UNKNOWN and "deactivated" in result.error_msg
    assert vehicle.ros.run_in_executor(vehicle.node.trigger_activate) is not None


@pytest.mark.parametrize(("goals", "preemptions", "cancels"), [
    (20, 3, 3),  # the suite's fast variant
    pytest.param(100, 10, 10, marks=pytest.mark.slow),  # the count (about 20 s)
])
def test_many_goals_preemptions_and_cancels_are_all_answered(ros: RosEnv, goals: int, preemptions: int,
                                                             cancels: int) -> None:
    v = Vehicle(ros)
    try:
        v.at(START)
        v.wait_odometry()
        codes: list[int] = []
        for i in range(goals):
            count = len(v.path.snapshot()) + 1  # counted before the goal: its Path may arrive before send() returns
            handle = v.send(deadline_ns=v.t_ns + 9 * NS)
            if i < preemptions:
                preempted = handle
                handle = v.send(deadline_ns=v.t_ns + 10 * NS)
                codes.append(v.result(preempted)[1].error_code)
                count += 1
            if i >= goals - cancels:
                v.path.wait_for_count(count)
                handle.cancel_goal_async()
                codes.append(v.result(handle)[1].error_code)
                v.at(START, v.t_ns + NS)  # the cancelled vehicle is put back at the start
                v.wait_odometry()
                continue
            v.drive(count, every=60)
            status, result = v.result(handle)
            assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
            codes.append(result.error_code)
            v.at(START, v.t_ns + NS)  # the next mission starts at the start again
            v.wait_odometry()
        assert codes.count(R.PREEMPTED) == preemptions and codes.count(R.CANCELED) == cancels
        assert codes.count(R.NONE) == goals - cancels and len(codes) == goals + preemptions
        req = ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=9.0)
        assert ros.call(ComputePath, f"{v.fqn}/compute_path", req).error_code == ComputePath.Response.NONE
        assert v.node.arrive.mission is None
    finally:
        v.close()


def test_feedback_rate_is_bounded(ros: RosEnv) -> None:
    """Odometry at about 100 Hz for 1 s of wall time: at most ``feedback_rate`` (4 Hz) feedback messages a second
    (steady clock), plus the first one."""
    v = Vehicle(ros, feedback_rate=4.0)
    try:
        v.at(START)
        v.wait_odometry()
        handle = v.send(deadline_ns=v.t_ns + 30 * NS)
        path = v.path.wait_for(lambda m: m.poses)
        started, sent = time.monotonic(), 0
        for msg in odometry_along(path)[1:]:
            if time.monotonic() - started > 1.0:
                break
            v.odom.publish(msg)
            sent += 1
            time.sleep(0.01)
        elapsed = time.monotonic() - started
        v.deliver(msg)
        assert sent > 40 and 2 <= len(v.feedback) <= 1 + 4.0 * elapsed + 1, (sent, len(v.feedback), elapsed)
        assert all(f.remaining_length <= 30.0 + 1e-9 for f in v.feedback)
        handle.cancel_goal_async()
        assert v.result(handle)[1].error_code == R.CANCELED
    finally:
        v.close()
