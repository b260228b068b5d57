"""``ccc_vehicle_sim``: the kinematics (ccc_planner.tracking) without ROS, the node in-process, the installed
executable.

Every path is planned by ``ccc_planner.plan`` and checked by the independent validator first.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner import InvalidInputError, plan, reachable_lengths
from ccc_planner.geometry import Pose, Trajectory
from ccc_planner.sampling import sample_trajectory
from ccc_planner.tracking import NS_PER_S, Curve, Follower, Schedule, curve_from_trajectory

START, GOAL, LENGTH, R_MIN = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0), 11.152, 1.0
T0 = 100 * NS_PER_S  # first stamp of the paths, ns


def planned(start=START, goal=GOAL, length=LENGTH, r_min=R_MIN) -> Trajectory:
    traj = plan(start, goal, length, r_min)
    assert_valid_path(traj, start, goal, length, r_min)
    return traj


def stamped(traj: Trajectory, speed: float, t0_ns: int = T0, step: float = 0.05):
    """Samples, their interpolated curve and arrival-time stamps (ns) at ``speed`` m/s, as the planner node stamps."""
    samples = sample_trajectory(traj, step)
    stamps = t0_ns + np.round(samples.s / speed * NS_PER_S).astype(np.int64)
    return samples, Curve.from_poses(samples.x, samples.y, samples.theta), stamps


def follower_on(traj: Trajectory, speed: float = 1.0, now_ns: int = T0, **kwargs) -> tuple[Follower, Curve]:
    _, sampled, stamps = stamped(traj, speed)
    f = Follower(**kwargs)
    f.follow(curve_from_trajectory(traj), sampled.offsets, stamps, now_ns)
    return f, sampled


def at(f: Follower, seconds: float):
    return f.state_at(T0 + round(seconds * NS_PER_S))


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


PATHS = [(START, GOAL, LENGTH), (START, GOAL, 20.0), ((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), 14.0),
         ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 2 * math.pi + 3.0)]


# --------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("start, goal, length", PATHS)
def test_exact_curve_is_the_planned_arcs(start, goal, length):
    traj = planned(start, goal, length)
    curve = curve_from_trajectory(traj)
    offset, scale = 0.0, max(1.0, length)
    for seg in traj.segments:
        for u in np.linspace(0.0, seg.length, 41):
            want = seg.pose_at(float(u))
            got, kappa = curve.pose_at(offset + float(u))
            assert math.dist(got[:2], want[:2]) <= 1e-12 * scale
            assert abs(wrap(got.theta - want.theta)) <= 1e-12 * scale
            if u < seg.length:
                assert kappa == seg.curvature
        offset += seg.length
    assert curve.pose_at(traj.length)[0] == traj.end_pose


@pytest.mark.parametrize("start, goal, length", PATHS)
def test_interpolated_poses_follow_the_arcs_never_the_chords(start, goal, length):
    """Poses 0.5 m apart: the circular interpolation between them lies on the exact path; the chord does not."""
    traj = planned(start, goal, length)
    samples, sampled, _ = stamped(traj, 1.0, step=0.5)
    exact = curve_from_trajectory(traj)
    assert np.max(np.abs(sampled.offsets - samples.s)) <= 1e-12 * max(1.0, length)
    s = np.linspace(0.0, traj.length, 2001)
    ex, ey, eth, _ = exact.poses_at(s)
    px, py, pth, _ = sampled.poses_at(s)
    assert np.max(np.hypot(px - ex, py - ey)) <= 1e-9
    assert np.max(np.abs(np.mod(pth - eth + math.pi, 2 * math.pi) - math.pi)) <= 1e-9
    chord_x = np.interp(s, samples.s, samples.x)  # what linear interpolation would drive
    chord_y = np.interp(s, samples.s, samples.y)
    assert np.max(np.hypot(chord_x - ex, chord_y - ey)) > 1e-2


@settings(max_examples=50, deadline=None)
@given(st.floats(-1.0, LENGTH + 1.0))
def test_one_pose_is_the_vectorised_pose(s):
    traj = planned()
    for curve in (curve_from_trajectory(traj), stamped(traj, 1.0)[1]):
        pose, kappa = curve.pose_at(s)
        x, y, th, k = curve.poses_at(np.array([s]))
        assert math.dist(pose[:2], (x[0], y[0])) <= 1e-13 and abs(wrap(pose.theta - th[0])) <= 1e-13
        assert kappa == k[0]


@settings(max_examples=40, deadline=None)
@given(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0))
def test_nearest_point_is_nearest(x, y):
    traj = planned()
    curve = curve_from_trajectory(traj)
    s = curve.nearest(x, y)
    px, py, _, _ = curve.poses_at(np.linspace(0.0, traj.length, 20001))
    found, _ = curve.pose_at(s)
    assert math.dist(found[:2], (x, y)) <= np.min(np.hypot(px - x, py - y)) + 1e-9


@settings(max_examples=40, deadline=None)
@given(st.floats(-3.0, 9.0), st.floats(-3.0, 9.0))
@example(6.088, 7.151)  # beyond the centre of the last arc: the foot point's Newton steps once stopped at a grid point
@example(5.049, -0.22)
def test_nearest_point_is_nearest_beyond_a_centre_of_curvature(x, y):
    traj = planned((0.0, 0.0, 0.0), (6.0, 4.0, 0.0), 8.0)
    curve = curve_from_trajectory(traj)
    s = curve.nearest(x, y)
    px, py, _, _ = curve.poses_at(np.linspace(0.0, traj.length, 20001))
    found, _ = curve.pose_at(s)
    assert math.dist(found[:2], (x, y)) <= np.min(np.hypot(px - x, py - y)) + 1e-9


def test_foot_point_stays_in_its_bracket_and_is_a_foot():
    traj = planned()
    curve = curve_from_trajectory(traj)
    for s_true in np.linspace(0.5, traj.length - 0.5, 9):
        on, _ = curve.pose_at(s_true)
        x, y = on.x - 0.01 * math.sin(on.theta), on.y + 0.01 * math.cos(on.theta)  # 1 cm left of the path
        s = curve.foot_point(x, y, s_true + 0.2, s_true - 0.3, s_true + 0.3)
        assert abs(s - s_true) <= 1e-9
        clamped = curve.foot_point(x, y, s_true + 0.2, s_true + 0.1, s_true + 0.3)  # the foot lies below the bracket
        assert clamped == pytest.approx(s_true + 0.1, abs=1e-12)


# --------------------------------------------------------------------------- schedule and disturbances


def test_vehicle_is_at_each_pose_at_its_stamp():
    traj = planned()
    samples, sampled, stamps = stamped(traj, 2.0)
    f = Follower()
    f.follow(curve_from_trajectory(traj), sampled.offsets, stamps, T0 - NS_PER_S)
    for i in range(0, len(samples), 7):
        state = f.state_at(int(stamps[i]))
        assert abs(state.arc_length - samples.s[i]) <= 1e-9
        assert math.dist(state.pose[:2], (samples.x[i], samples.y[i])) <= 1e-9
    assert f.state_at(T0 - NS_PER_S // 2).phase == "waiting"  # stamped in the future: it waits at the start
    assert f.state_at(T0 - NS_PER_S // 2).pose == traj.start
    end = f.state_at(int(stamps[-1]))
    assert end.phase == "arrived" and end.pose == traj.end_pose and end.speed == 0.0 and end.yaw_rate == 0.0


def test_speed_and_yaw_rate_are_the_schedule_and_curvature():
    traj = planned()
    f, _ = follower_on(traj, speed=2.0)
    offset = 0.0
    for seg in traj.segments:
        state = at(f, (offset + 0.5 * seg.length) / 2.0)
        assert state.phase == "moving"
        assert abs(state.speed - 2.0) <= 1e-9
        assert abs(state.yaw_rate - 2.0 * seg.curvature) <= 1e-9
        offset += seg.length


def test_stall_stands_still_then_resumes_at_the_scheduled_speed_without_catching_up():
    traj = planned()
    f, _ = follower_on(traj, stall_at=2.0, stall_duration=1.5)
    assert abs(at(f, 1.0).arc_length - 1.0) <= 1e-9
    for t in (2.0, 2.5, 3.4999):
        state = at(f, t)
        assert abs(state.arc_length - 2.0) <= 1e-9 and state.speed == 0.0 and state.phase == "stalled"
    assert abs(at(f, 5.0).arc_length - 3.5) <= 1e-9 and abs(at(f, 5.0).speed - 1.0) <= 1e-9
    assert at(f, LENGTH + 1.5 - 1e-3).phase == "moving"
    assert at(f, LENGTH + 1.5).phase == "arrived"


def test_speed_scale_drives_slower_by_that_factor():
    traj = planned()
    f, _ = follower_on(traj, speed_scale=0.97)
    for t in (0.5, 3.0, 10.0):
        state = at(f, t)
        assert abs(state.arc_length - 0.97 * t) <= 1e-9 and abs(state.speed - 0.97) <= 1e-9
    assert at(f, LENGTH / 0.97 - 1e-3).phase == "moving"
    assert at(f, LENGTH / 0.97 + 1e-9).pose == traj.end_pose


def test_changing_a_disturbance_midway_keeps_what_was_driven():
    traj = planned()
    f, _ = follower_on(traj)
    f.set_speed_scale(0.5, T0 + 2 * NS_PER_S)
    assert abs(at(f, 4.0).arc_length - 3.0) <= 1e-9
    f.set_stall(5.0, 1.0, T0 + 4 * NS_PER_S)  # from the first stamp: [5 s, 6 s)
    assert abs(at(f, 5.5).arc_length - 3.5) <= 1e-9
    assert abs(at(f, 8.0).arc_length - 4.5) <= 1e-9


def test_path_without_stamps_is_driven_at_speed():
    traj = planned()
    _, sampled, _ = stamped(traj, 1.0)
    f = Follower(speed=4.0)
    f.follow(curve_from_trajectory(traj), sampled.offsets, None, T0)
    assert abs(at(f, 1.0).arc_length - 4.0) <= 1e-9
    f.set_speed(2.0, T0 + NS_PER_S)
    assert abs(at(f, 2.0).arc_length - 6.0) <= 1e-9
    assert at(f, 1.0 + (LENGTH - 4.0) / 2.0 + 1e-6).pose == traj.end_pose


def test_bad_stamps_are_refused_and_the_old_path_kept():
    traj = planned()
    _, sampled, stamps = stamped(traj, 1.0)
    f, _ = follower_on(traj)
    before = at(f, 3.0)
    back = stamps.copy()
    back[10] = back[9] - 1
    with pytest.raises(InvalidInputError, match=r"poses\[10\]\.header\.stamp.*must not decrease"):
        f.follow(curve_from_trajectory(traj), sampled.offsets, back, T0 + NS_PER_S)
    same = stamps.copy()
    same[10] = same[9]
    with pytest.raises(InvalidInputError, match=r"poses\[10\].*jump"):
        f.follow(curve_from_trajectory(traj), sampled.offsets, same, T0 + NS_PER_S)
    assert at(f, 3.0) == before


def replanned_from(state_pose: Pose, goal=GOAL, extra: float = 1.0) -> Trajectory:
    """A path from the vehicle's pose to the goal, 1 m longer than the shortest reachable."""
    reach = reachable_lengths(state_pose, goal, R_MIN)
    length = reach.intervals[-1][0] + extra
    return planned(tuple(state_pose), goal, length)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scale=st.floats(0.8, 1.2), stall_at=st.floats(0.0, 6.0), stall=st.floats(0.0, 2.0),
       replan_at=st.floats(0.5, 8.0))
@example(scale=0.875, stall_at=0.0, stall=0.0, replan_at=7.25)  # the schedule ended an ulp short
def test_odometry_never_jumps(scale, stall_at, stall, replan_at):
    """At 50 Hz, consecutive poses differ by at most speed x dt, through a stall and a replanned path taken
    from the vehicle's own pose (as the planner will) and stamped from then at 1.5 m/s."""
    traj = planned()
    f, _ = follower_on(traj, speed_scale=scale, stall_at=stall_at, stall_duration=stall)
    dt_ns = NS_PER_S // 50
    vmax = 1.5 * scale
    replan_ns = T0 + round(replan_at * NS_PER_S)
    t, end_ns = T0 - 10 * dt_ns, T0 + round((LENGTH / scale + stall_at + stall + 1.0) * NS_PER_S)
    prev, prev_t = None, t
    while t <= end_ns:
        if prev is not None and prev_t < replan_ns <= t:
            state = f.state_at(replan_ns)
            if state.phase != "arrived":
                new = replanned_from(state.pose)
                end_ns = replan_ns + round((new.length / (1.5 * scale) + stall + 1.0) * NS_PER_S)
                _, sampled, stamps = stamped(new, 1.5, t0_ns=replan_ns)
                join = f.follow(curve_from_trajectory(new), sampled.offsets, stamps, replan_ns)
                assert join.arc_length <= 1e-9 and join.distance <= 1e-9
        state = f.state_at(int(t))
        if prev is not None:
            assert math.dist(state.pose[:2], prev.pose[:2]) <= vmax * (t - prev_t) / NS_PER_S * (1 + 1e-9) + 1e-12
        prev, prev_t = state, t
        t += dt_ns
    assert prev.phase == "arrived" and math.dist(prev.pose[:2], GOAL[:2]) <= 1e-9


def test_a_path_coming_back_the_other_way_is_not_joined_there():
    start, goal = (0.0, 0.0, 0.0), (0.0, 0.5, math.pi)
    traj = planned(start, goal, 9.0)
    curve = curve_from_trajectory(traj)
    here = (0.02, 0.48, 0.0)  # next to the end, heading the other way
    s_any, s_ahead = curve.nearest(here[0], here[1]), curve.nearest(here[0], here[1], here[2])
    assert abs(wrap(curve.pose_at(s_any)[0].theta - here[2])) > math.pi / 2  # the nearest point runs backwards
    assert abs(wrap(curve.pose_at(s_ahead)[0].theta - here[2])) < math.pi / 2


def test_a_new_path_is_joined_at_its_nearest_point():
    traj = planned()
    _, sampled, stamps = stamped(traj, 1.0)
    f, _ = follower_on(traj)
    before = at(f, 4.0)
    join = f.follow(curve_from_trajectory(traj), sampled.offsets, stamps, T0 + 4 * NS_PER_S)  # the same path again
    assert abs(join.arc_length - 4.0) <= 1e-9 and join.distance <= 1e-9
    assert math.dist(at(f, 4.0).pose[:2], before.pose[:2]) <= 1e-9
    assert abs(at(f, 6.0).arc_length - 6.0) <= 1e-9
    # the path's second half shifted 0.3 m sideways: joined at most 0.3 m away, at the nearest point
    samples = sample_trajectory(traj, 0.05)
    half = len(samples) // 2
    shifted = Curve.from_poses(samples.x[half:], samples.y[half:] + 0.3, samples.theta[half:])
    here = at(f, 6.0).pose
    join = f.follow(shifted, shifted.offsets, None, T0 + 6 * NS_PER_S)
    there, _ = shifted.pose_at(join.arc_length)
    assert join.distance == pytest.approx(math.dist(here[:2], there[:2]))
    assert join.distance <= 0.3 + 1e-9
    px, py, _, _ = shifted.poses_at(np.linspace(0.0, shifted.length, 20001))
    assert join.distance <= np.min(np.hypot(px - here.x, py - here.y)) + 1e-9


def test_hold_stops_where_the_vehicle_is():
    traj = planned()
    f, _ = follower_on(traj)
    here = at(f, 3.0)
    f.hold(T0 + 3 * NS_PER_S)
    later = at(f, 6.0)
    assert later.pose == here.pose and later.speed == 0.0 and later.phase == "idle"


def test_schedule_rejects_sizes():
    with pytest.raises(InvalidInputError):
        Schedule.from_stamps([0.0, 1.0], [0])
    with pytest.raises(InvalidInputError):
        Curve.from_poses([0.0], [0.0], [0.0])
    with pytest.raises(InvalidInputError):
        Curve.from_poses([0.0, math.nan], [0.0, 0.0], [0.0, 0.0])


# --------------------------------------------------------------------------- ROS: the node in-process


@pytest.fixture(scope="module")
def env(ros_env):
    from ros_helpers import RosEnv

    with RosEnv(__name__) as e:
        yield e


def path_messages(traj: Trajectory, t0_ns: int, speed: float, frame: str = "map", stamp_ns: int = 1):
    """The planner's outputs for ``traj``: a Path stamped with arrival times from ``t0_ns`` and the trajectory."""
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Header

    from ccc_planner.ros import convert

    samples, _, stamps = stamped(traj, speed, t0_ns)
    header = Header(frame_id=frame, stamp=Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S))
    pose_stamps = [Time(sec=int(t) // NS_PER_S, nanosec=int(t) % NS_PER_S) for t in stamps]
    return convert.path_from_samples(samples, header, pose_stamps), convert.trajectory_to_msg(traj, header)


def received(env, topic: str):
    """(wall time received, Odometry) of every message on ``topic``; the subscription to destroy at the end."""
    from nav_msgs.msg import Odometry
    from ros_helpers import VOLATILE_QOS

    got: list = []
    sub = env.probe.create_subscription(Odometry, topic, lambda m: got.append((time.monotonic(), m)), VOLATILE_QOS)
    return got, sub


def odom_pose(msg) -> Pose:
    from ros_helpers import yaw_of

    return Pose(msg.pose.pose.position.x, msg.pose.pose.position.y, yaw_of(msg.pose.pose.orientation))


def arrived_at_goal(goal):
    return lambda item: (item[1].twist.twist.linear.x == 0.0 and math.dist(odom_pose(item[1])[:2], goal[:2]) <= 1e-6)


def check_drive(odoms, traj: Trajectory, speed: float, t0_ns: int, frame: str = "map") -> None:
    """Odometry from the start to the goal: on the path, at the scheduled speed (that of the stamps around it,
    rounded to the ns), never jumping, stopped at the goal."""
    from ros_helpers import stamp_ns

    samples, _, stamps = stamped(traj, speed, t0_ns)
    piece_speeds = np.diff(samples.s) / (np.diff(stamps) / NS_PER_S)
    curve = curve_from_trajectory(traj)
    msgs = [m for _, m in odoms]
    assert all(m.header.frame_id == frame and m.child_frame_id == "base_link" for m in msgs)
    for m in msgs:
        pose = odom_pose(m)
        on, kappa = curve.pose_at(curve.nearest(pose.x, pose.y))
        assert math.dist(on[:2], pose[:2]) <= 1e-9 and abs(wrap(on.theta - pose.theta)) <= 1e-9
        v = m.twist.twist.linear.x
        i = int(np.searchsorted(stamps, stamp_ns(m.header.stamp), side="right")) - 1
        assert v == 0.0 or min(abs(v - piece_speeds[j]) for j in (i - 1, i, i + 1)
                               if 0 <= j < piece_speeds.size) <= 1e-6 * speed  # a 1e-8 m piece next to a join
        assert v == 0.0 or abs(v - speed) <= 1e-3 * speed
        assert abs(m.twist.twist.angular.z - v * kappa) <= 1e-6 * max(1.0, speed)
        assert list(m.pose.covariance) == [0.0] * 36 and list(m.twist.covariance) == [0.0] * 36
    for a, b in zip(msgs, msgs[1:]):
        dt = (stamp_ns(b.header.stamp) - stamp_ns(a.header.stamp)) / NS_PER_S
        assert dt > 0.0
        assert math.dist(odom_pose(a)[:2], odom_pose(b)[:2]) <= speed * dt * (1 + 1e-6) + 1e-9
    assert any(m.twist.twist.linear.x > 0.0 for m in msgs), "it never moved"
    last = odom_pose(msgs[-1])
    assert math.dist(last[:2], traj.goal[:2]) <= 1e-6 and abs(wrap(last.theta - traj.goal[2])) <= 1e-6
    assert msgs[-1].twist.twist.linear.x == 0.0 and msgs[-1].twist.twist.angular.z == 0.0


def test_node_drives_the_path_by_its_stamps_and_stops_at_the_goal(env):
    from ros_helpers import LATCHED_QOS, TIMEOUT, unique_namespace, wait_for

    from ccc_planner.ros.vehicle_sim import VehicleSimNode

    ns = unique_namespace("vs")
    node = env.add_node(VehicleSimNode(context=env.context, namespace=ns))
    odoms, sub = received(env, f"{ns}/odom")
    try:
        traj = planned()
        speed = 10.0
        t0 = node.get_clock().now().nanoseconds + NS_PER_S // 2
        path, trajectory = path_messages(traj, t0, speed)
        env.publisher(type(path), f"{ns}/path", LATCHED_QOS).publish(path)
        env.publisher(type(trajectory), f"{ns}/trajectory", LATCHED_QOS).publish(trajectory)
        done = arrived_at_goal(traj.goal)
        assert wait_for(lambda: any(done(item) for item in odoms[5:]), TIMEOUT), "the vehicle did not arrive"
        moving = [item for item in odoms if item[1].twist.twist.linear.x > 0.0]
        first_move = min(stamp for stamp in (m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec
                                             for _, m in moving))
        assert first_move >= t0  # not before the first stamp
        end = next(i for i, item in enumerate(odoms) if done(item) and i >= 5)
        check_drive([item for item in odoms[: end + 1] if item[1].header.stamp.sec * NS_PER_S
                     + item[1].header.stamp.nanosec >= t0 - NS_PER_S // 4], traj, speed, t0)
    finally:
        env.run_in_executor(lambda: env.probe.destroy_subscription(sub))
        env.remove_node(node)


def test_node_under_sim_time_is_exact_at_each_clock_tick(env):
    """use_sim_time, /clock driven by the test: the path arrives before the first /clock (it waits for it),
    the vehicle waits for the first stamp, stalls, slows with speed_scale; a path with stamps going back is
    refused (the old one kept); an empty path stops it where it is."""
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Path
    from rclpy.parameter import Parameter
    from ros_helpers import LATCHED_QOS, TIMEOUT, stamp_ns, unique_namespace, wait_for
    from rosgraph_msgs.msg import Clock

    from ccc_planner.ros.vehicle_sim import VehicleSimNode

    ns = unique_namespace("vssim")
    node = env.add_node(VehicleSimNode(context=env.context, namespace=ns, parameter_overrides=[
        Parameter("use_sim_time", value=True)]))
    stall = [Parameter("stall_duration", value=0.5), Parameter("stall_at", value=1.0)]  # together: each sees the other
    assert node.set_parameters_atomically(stall).successful
    odoms, sub = received(env, f"{ns}/odom")
    try:
        traj = planned()
        curve = curve_from_trajectory(traj)
        t0, speed = 1000 * NS_PER_S, 2.0
        path, trajectory = path_messages(traj, t0, speed, stamp_ns=t0)
        path_pub = env.publisher(Path, f"{ns}/path", LATCHED_QOS)
        path_pub.publish(path)
        env.publisher(type(trajectory), f"{ns}/trajectory", LATCHED_QOS).publish(trajectory)
        clock = env.publisher(Clock, "/clock")

        def tick(seconds: float) -> Pose:
            ns_now = t0 + round(seconds * NS_PER_S)
            clock.publish(Clock(clock=Time(sec=ns_now // NS_PER_S, nanosec=ns_now % NS_PER_S)))
            assert wait_for(lambda: any(stamp_ns(m.header.stamp) == ns_now for _, m in odoms), TIMEOUT)
            msg = next(m for _, m in odoms if stamp_ns(m.header.stamp) == ns_now)
            return odom_pose(msg), msg.twist.twist.linear.x

        def on_path_at(pose: Pose, s: float) -> None:
            want, _ = curve.pose_at(s)
            assert math.dist(pose[:2], want[:2]) <= 1e-9 and abs(wrap(pose.theta - want.theta)) <= 1e-9

        pose, v = tick(-0.5)  # before the first stamp: at the start, waiting
        on_path_at(pose, 0.0)
        assert v == 0.0
        for seconds, s, v_want in ((0.5, 1.0, speed), (1.0, 2.0, 0.0), (1.25, 2.0, 0.0), (1.5, 2.0, speed),
                                   (2.0, 3.0, speed)):
            pose, v = tick(seconds)
            on_path_at(pose, s)
            assert abs(v - v_want) <= 1e-9, (seconds, v)
        assert node.set_parameters([Parameter("speed_scale", value=0.5)])[0].successful
        pose, v = tick(3.0)
        on_path_at(pose, 4.0)
        assert abs(v - 1.0) <= 1e-9
        backwards, _ = path_messages(traj, t0, speed, stamp_ns=t0 + 1)
        backwards.poses[3].header.stamp = Time(sec=0, nanosec=1)
        path_pub.publish(backwards)
        pose, _ = tick(4.0)
        on_path_at(pose, 5.0)  # still the old path
        path_pub.publish(Path(header=path.header))  # cleared: it stops where it is once that arrives
        stopped = []

        def stands_still() -> bool:
            stopped.append(tick(5.25 + 0.25 * len(stopped)))  # a tick >= the odometry period
            return len(stopped) >= 2 and stopped[-1][1] == stopped[-2][1] == 0.0 and stopped[-1][0] == stopped[-2][0]

        assert wait_for(stands_still, TIMEOUT)
        assert tick(5.5 + 0.25 * len(stopped)) == (stopped[-1][0], 0.0)
    finally:
        env.run_in_executor(lambda: env.probe.destroy_subscription(sub))
        env.remove_node(node)


def test_path_poses_read_as_the_planner_reads_them(ros_env):
    """The vectorised reading of a Path's poses gives convert.pose_from_msg's headings and refuses what it refuses,
    naming the pose."""
    from ccc_planner.ros import convert
    from ccc_planner.ros.vehicle_sim import path_poses

    traj = planned()
    path, _ = path_messages(traj, T0, 1.0)
    path.poses[5].pose.orientation.z *= 1.004  # |q|^2 off by < 1e-2: normalised, as the planner does
    xs, ys, yaws, stamps = path_poses(path)
    want = [convert.pose_from_msg(p.pose, "pose") for p in path.poses]
    assert xs.tolist() == [p.x for p in want] and ys.tolist() == [p.y for p in want]
    assert np.max(np.abs(yaws - [p.theta for p in want])) <= 1e-15
    assert stamps[0] == T0 and stamps == sorted(stamps)
    for field, value, reason in (("x", 0.2, "normalised"), ("w", math.nan, "finite"), ("z", 0.1, "normalised")):
        bad, _ = path_messages(traj, T0, 1.0)
        setattr(bad.poses[7].pose.orientation, field, value)
        with pytest.raises(InvalidInputError, match=rf"poses\[7\]\.pose\.orientation.*{reason}"):
            path_poses(bad)
    tilted, _ = path_messages(traj, T0, 1.0)
    o = tilted.poses[9].pose.orientation
    o.x, o.w = math.sin(0.01), math.cos(0.01) * o.w  # a 0.02 rad roll, |q| about 1
    norm = math.sqrt(o.x**2 + o.y**2 + o.z**2 + o.w**2)
    o.x, o.y, o.z, o.w = o.x / norm, o.y / norm, o.z / norm, o.w / norm
    with pytest.raises(InvalidInputError, match=r"poses\[9\]\.pose\.orientation.*planar"):
        path_poses(tilted)


def test_node_parameters_are_checked(env):
    from rclpy.parameter import Parameter

    from ccc_planner.ros.vehicle_sim import VehicleSimNode

    node = VehicleSimNode(context=env.context, namespace="/vs_params")
    try:
        refused = {
            "speed_scale": (0.0, "> 0"), "rate": (-1.0, ""), "time_scale": (0.0, "> 0"),
            "frame_id": ("/map", "leading slash"), "child_frame_id": ("", "empty"), "stall_at": (-1.0, ""),
        }
        for name, (value, reason) in refused.items():
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and reason in result.reason, (name, result.reason)
        assert not node.set_parameters([Parameter("speed_scale", value=11.0)])[0].successful
        assert not node.set_parameters([Parameter("initial_pose", value=[1.0, 2.0, 3.0])])[0].successful  # read only
        assert node.set_parameters([Parameter("rate", value=20)])[0].successful  # an integer for a double
        assert node.get_parameter("rate").value == 20.0
        assert node.set_parameters([Parameter("speed_scale", value=0.97)])[0].successful
    finally:
        node.destroy_node()
    for bad, match in (([1.0, 2.0], "initial_pose"), ([0.0, math.inf, 0.0], "initial_pose")):
        with pytest.raises(InvalidInputError, match=match):
            VehicleSimNode(context=env.context, namespace="/vs_bad",
                           parameter_overrides=[Parameter("initial_pose", value=bad)])


# --------------------------------------------------------------------------- ROS: the installed executable


def start_sim(tmp_path, name: str, *params: str) -> subprocess.Popen:
    from ros_helpers import installed_executable

    log = open(tmp_path / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process by the caller
    cmd = [installed_executable("ccc_vehicle_sim"), "--ros-args", "-r", f"__ns:=/{name}"]
    for p in params:
        cmd += ["-p", p]
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ, ROS_PYTHON_CHECK_FIELDS="1", PYTHONUNBUFFERED="1"))
    proc.log_file = log
    return proc


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT) -> int:
    proc.send_signal(sig)
    try:
        return proc.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise
    finally:
        proc.log_file.close()


def test_installed_sim_publishes_clock_and_runs_faster_than_real_time(env, tmp_path):
    """time_scale 10: a 5 s path (stamped in sim time) takes about 0.5 s of wall time; SIGINT exits 0."""
    from ccc_planner_msgs.msg import CCCTrajectory
    from nav_msgs.msg import Path
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from ros_helpers import LATCHED_QOS, TIMEOUT, stamp_ns, unique_namespace, wait_for
    from rosgraph_msgs.msg import Clock

    name = unique_namespace("vsproc")[1:]
    proc = start_sim(tmp_path, name, "publish_clock:=true", "time_scale:=10.0", "rate:=50.0")
    clocks: list = []
    clock_sub = env.probe.create_subscription(Clock, "/clock", clocks.append,
                                              QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    odoms, sub = received(env, f"/{name}/odom")
    try:
        assert wait_for(lambda: len(clocks) >= 2, TIMEOUT), "no /clock from the simulator"
        traj = planned()
        speed = LENGTH / 5.0
        trajectory_pub = env.publisher(CCCTrajectory, f"/{name}/trajectory", LATCHED_QOS)
        path_pub = env.publisher(Path, f"/{name}/path", LATCHED_QOS)
        seen = len(clocks)
        assert wait_for(lambda: len(clocks) > seen, TIMEOUT), "/clock stopped"
        t0 = stamp_ns(clocks[-1].clock) + NS_PER_S // 2  # sim time now + 0.5 s
        path, trajectory = path_messages(traj, t0, speed)
        trajectory_pub.publish(trajectory)
        published = time.monotonic()
        path_pub.publish(path)
        done = arrived_at_goal(traj.goal)
        assert wait_for(lambda: any(done(item) for item in odoms), TIMEOUT), "the vehicle did not arrive"
        arrival = next(item for item in odoms if done(item))
        moving = [item for item in odoms if item[1].twist.twist.linear.x > 0.0]
        assert stamp_ns(moving[0][1].header.stamp) >= t0
        late = (stamp_ns(arrival[1].header.stamp) - t0) / NS_PER_S - 5.0  # never early
        drive = (stamp_ns(arrival[1].header.stamp) - stamp_ns(moving[0][1].header.stamp)) / NS_PER_S
        wall = arrival[0] - published  # 0.5 s of sim time before t0, then 5 s: 0.55 s at time scale 10
        assert late >= 0.0 and 4.5 <= drive <= 7.0 and 0.4 <= wall <= 2.0, (late, drive, wall)  # real time: 5.5 s
        check_drive([item for item in odoms if stamp_ns(item[1].header.stamp) <= stamp_ns(arrival[1].header.stamp)],
                    traj, speed, t0)
    finally:
        env.run_in_executor(lambda: (env.probe.destroy_subscription(sub), env.probe.destroy_subscription(clock_sub)))
        status = stop(proc)
    assert status == 0, (tmp_path / f"{name}.log").read_text()


def test_installed_sim_exits_quietly_on_sigterm(env, tmp_path):
    from ros_helpers import TIMEOUT, unique_namespace, wait_for

    name = unique_namespace("vsterm")[1:]
    proc = start_sim(tmp_path, name, "initial_pose:=[1.0, 2.0, 0.5]", "frame_id:=map")
    odoms, sub = received(env, f"/{name}/odom")
    try:
        assert wait_for(lambda: len(odoms) >= 2, TIMEOUT), "no odometry at the initial pose"
        pose = odom_pose(odoms[-1][1])
        assert odoms[-1][1].header.frame_id == "map" and math.dist(pose[:2], (1.0, 2.0)) == 0.0
        assert abs(pose.theta - 0.5) <= 1e-12 and odoms[-1][1].twist.twist.linear.x == 0.0
    finally:
        env.run_in_executor(lambda: env.probe.destroy_subscription(sub))
        status = stop(proc, signal.SIGTERM)
    log = (tmp_path / f"{name}.log").read_text()
    assert status == 0 and "Traceback" not in log, log


@pytest.mark.parametrize("param, words", [
    ("speed_scale:=0.0", ["speed_scale", "> 0"]),
    ("rate:=5000.0", ["rate", "out of range"]),
    ("frame_id:=5", ["frame_id", "wrong type", "string"]),  # was an AttributeError traceback
    ("publish_clock:=3", ["publish_clock", "wrong type", "bool"]),  # was accepted as true
    ("initial_pose:=[1.0, 2.0]", ["initial_pose", "three finite numbers"]),
    ("child_frame_id:=/base", ["child_frame_id", "leading slash"]),
])
def test_main_refuses_a_bad_start_value_with_status_1(ros_env, capfd, param, words):
    from ccc_planner.ros.vehicle_sim import main

    assert main(["ccc_vehicle_sim", "--ros-args", "-p", param, "-r", "__ns:=/vs_main"]) == 1
    err = capfd.readouterr().err
    assert "invalid configuration" in err and "Traceback" not in err, err
    assert all(w in err for w in words), err
