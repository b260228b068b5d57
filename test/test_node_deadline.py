"""The node's ``arrival_deadline`` topic and ``start_source`` parameter, in process: an absolute deadline in
topic mode (one plan, Path poses stamped with when they are due), the start taken from odometry, and in
odometry mode a deadline followed by replanning on odometry (the test is the vehicle: it publishes odometry
along each Path by its stamps, then stalls)."""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from ros_helpers import (  # noqa: E402
    RosEnv,
    TrajectoryView,
    odometry_along,
    odometry_msg,
    pose_msg,
    stamp_ns,
    wait_for,
    yaw_of,
)
from test_node import Planner, check_plan, values  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402

pytestmark = pytest.mark.ros

START, GOAL = (0.0, 0.0, 0.0), (3.0, 2.0, math.pi / 2)
LENGTH = reachable_lengths(START, GOAL, 1.0).intervals[-1][0] + 3.0
NS = 1_000_000_000


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


def time_msg(ns: int) -> Time:
    return Time(sec=ns // NS, nanosec=ns % NS)


def test_deadline_in_topic_mode_plans_once_with_stamps_until_the_deadline(ros: RosEnv) -> None:
    speed = 2.0
    p = Planner(ros, {"speed": speed})
    try:
        t0 = 10 * NS
        deadline = t0 + round(LENGTH / speed * NS)
        p.pub("start_pose", pose_msg(*START, stamp_ns=t0))
        p.send(goal=pose_msg(*GOAL))
        p.pub("arrival_deadline", time_msg(deadline))
        p.sent_lengths.append(LENGTH)
        path, markers, traj = p.wait_plan(LENGTH)
        check_plan(path, markers, traj, START, GOAL, LENGTH)
        stamps = [stamp_ns(ps.header.stamp) for ps in path.poses]
        assert stamps[0] == t0 and abs(stamps[-1] - deadline) <= 2 and stamps == sorted(stamps)
        # a deadline before the departure (the start's stamp) is refused, naming the topic
        p.pub("arrival_deadline", time_msg(t0 - NS))
        st = p.status(lambda s: s.level == DiagnosticStatus.WARN)
        assert "arrival_deadline" in st.message and "after the departure" in st.message, st.message
    finally:
        p.close()


def test_deadline_without_start_stamp_departs_now(ros: RosEnv) -> None:
    p = Planner(ros)
    try:
        p.send(pose_msg(*START), pose_msg(*GOAL))
        deadline = p.node.get_clock().now().nanoseconds + 30 * NS
        p.pub("arrival_deadline", time_msg(deadline))
        p.sent_lengths.extend([])  # the length is the time to go, known only from the plan: checked below
        traj = p.traj.wait_for(lambda m: m.segments)
        path = p.path.wait_for(lambda m: m.poses)
        departure = stamp_ns(path.header.stamp)
        assert stamp_ns(path.poses[0].header.stamp) == departure, "departure = the plan's stamp (now)"
        assert traj.length == pytest.approx((deadline - departure) / NS, abs=1e-6)
        assert abs(stamp_ns(path.poses[-1].header.stamp) - deadline) <= 2
        assert_valid_path(TrajectoryView(traj), START, GOAL, traj.length, 1.0)
        p.sent_lengths.append(traj.desired_length)
    finally:
        p.close()


class OdometryPlanner(Planner):
    """A planner with ``start_source`` odometry and an odometry publisher (the test is the vehicle)."""

    def __init__(self, ros: RosEnv, params: dict | None = None) -> None:
        super().__init__(ros, {"start_source": "odometry", **(params or {})})
        self.odom = ros.publisher(Odometry, f"{self.ns}/odom", qos_profile_sensor_data)

    def at(self, pose: tuple, t_ns: int) -> None:
        """Publish an odometry at ``pose`` until the node has it."""
        self.sent_starts.append((*pose, "map"))
        self.deliver(odometry_msg(*pose, t_ns))

    def deliver(self, msg: Odometry) -> None:
        """Publish an odometry until the node has it (best effort: a message can be lost under load)."""
        t, node = stamp_ns(msg.header.stamp), self.node
        for _ in range(50):
            self.odom.publish(msg)
            if wait_for(lambda: node.latest_odometry is not None
                        and stamp_ns(node.latest_odometry.header.stamp) == t, 0.2, poll=2e-4):
                return
        raise AssertionError(f"the node never got the odometry stamped {t}")

    def close(self) -> None:
        self.ros.run_in_executor(lambda: self.ros.probe.destroy_publisher(self.odom))
        super().close()


def test_odometry_is_the_start(ros: RosEnv) -> None:
    p = OdometryPlanner(ros)
    try:
        p.send(pose_msg(5.0, 5.0, 1.0), pose_msg(*GOAL), LENGTH)  # start_pose is ignored in odometry mode
        st = p.status(lambda s: "waiting for odom" in s.message)
        assert st.level == DiagnosticStatus.OK
        odom_start = (0.5, -0.25, 0.3)
        p.at(odom_start, 5 * NS)
        length = reachable_lengths(odom_start, GOAL, 1.0).intervals[-1][0] + 3.0
        p.send(length=length)
        check_plan(*p.wait_plan(length), odom_start, GOAL, length)
        # odometry alone does not replan
        count = len(p.traj.snapshot())
        p.at((0.6, -0.25, 0.3), 6 * NS)
        p.send(length=length + 1.0)
        check_plan(*p.wait_plan(length + 1.0), (0.6, -0.25, 0.3), GOAL, length + 1.0)
        assert len(p.traj.snapshot()) == count + 1
    finally:
        p.close()


def test_deadline_in_odometry_mode_replans_after_a_stall(ros: RosEnv) -> None:
    p = OdometryPlanner(ros)
    try:
        t0 = 100 * NS
        p.at(START, t0)
        p.send(goal=pose_msg(*GOAL))
        deadline = t0 + 12 * NS
        p.pub("arrival_deadline", time_msg(deadline))
        first = p.traj.wait_for(lambda m: m.segments)
        assert first.length == pytest.approx(12.0, abs=1e-9)
        assert_valid_path(TrajectoryView(first), START, GOAL, 12.0, 1.0)
        p.sent_lengths.append(12.0)
        path = p.path.wait_for(lambda m: m.poses)
        assert abs(stamp_ns(path.poses[-1].header.stamp) - deadline) <= 2
        # drive the first half by the stamps: on schedule, no replan
        half = odometry_along(path)[: len(path.poses) // 2]
        for msg in half[::10]:
            p.odom.publish(msg)
        last = half[-1]
        p.deliver(last)
        stall = (last.pose.pose.position.x, last.pose.pose.position.y, yaw_of(last.pose.pose.orientation))
        t_stall = stamp_ns(last.header.stamp)
        assert len([m for m in p.traj.snapshot() if m.segments]) == 1
        # a stall of 1 s: the vehicle is behind its schedule, the node replans from where it stands
        count = len(p.traj.snapshot())
        p.at(stall, t_stall + NS)
        replan = p.traj.wait_for(lambda m: m.segments, after=count)
        assert_valid_path(TrajectoryView(replan), stall, GOAL, replan.length, 1.0)
        p.sent_lengths.append(replan.length)
        st = p.status(lambda s: "replanned" in s.message)
        lateness = float(values(st)["predicted_lateness"])
        assert lateness == pytest.approx((t_stall + NS - deadline) / NS + replan.length, abs=1e-6)
        assert (st.level == DiagnosticStatus.WARN) == (abs(lateness) > p.node.config.replan_time_tolerance)
        # drive the replan to the goal: the follower reports the arrival
        new_path = p.path.wait_for(lambda m: m.poses and stamp_ns(m.poses[0].header.stamp) == t_stall + NS)
        # a followed plan is stamped with its start (the odometry's time), not the clock's now: two plans made
        # in one tick of a simulated clock still have headers of their own (and their trajectories match them)
        assert stamp_ns(new_path.header.stamp) == t_stall + NS == stamp_ns(replan.header.stamp)
        for msg in odometry_along(new_path, 10):
            p.odom.publish(msg)
        end = odometry_along(new_path)[-1]
        end.header.stamp = time_msg(stamp_ns(end.header.stamp) + 300_000_000)
        p.deliver(end)
        arrived = p.status(lambda s: "arrival_deadline: arrived" in s.message)
        assert arrived.level == DiagnosticStatus.OK
    finally:
        p.close()
