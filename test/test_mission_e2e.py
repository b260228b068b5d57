"""End to end, under sim time: the installed ``ccc_planner_node`` (``start_source:=odometry``) and ``ccc_vehicle_sim``
(``publish_clock`` at ``TIME_SCALE`` x real time) as separate processes, the mission client
(:class:`ccc_planner.ros.mission.MissionClient`, the code of ``ccc-mission``) in this process: a ~30 s mission at
1 m/s, r_min 1 m (issue 13's acceptance):

* a 2 s stall at t = 5 s: arrival within 0.05 s of the deadline, within 1e-3 m and 1e-3 rad of the goal;
* ``speed_scale`` 0.97: within 0.1 s;
* a stall that makes the deadline unreachable: the lateness is predicted (feedback) and reported (result), and
  the vehicle still ends at the goal pose;
* ``ccc-mission`` itself (a subprocess, a relative deadline): JSON summary, exit codes and the plot; its summary
  and exit codes for every result, without ROS.

Each mission has its own namespace and its own ``/clock`` (remapped into the namespace). Every Path the client
receives is checked against its CCCTrajectory by the independent validator, and its stamps against the deadline;
arrival times and errors are checked against the recorded odometry too, not only the node's result.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import pytest
from ros_helpers import (
    NodeProcess,
    TrajectoryView,
    check_sampled_path,
    domain_id_for,
    installed_executable,
    stamp_ns,
    unique_namespace,
    yaw_of,
)
from validator import assert_valid_path

from ccc_planner import reachable_lengths
from ccc_planner.geometry import Pose, wrap_to_pi
from ccc_planner.tracking import NS_PER_S

#: The mission: the vehicle starts at START, must be at GOAL (m, m, rad) T seconds after the goal is sent. From
#: 5 m along the first plan the shortest way to GOAL is 6 m shorter than the plan's remainder (for first plans of
#: 22 to 30 m: the node may see its first odometry a moment after the goal), so a 2 s stall there is absorbable.
START = (0.0, 0.0, 0.0)
GOAL = (14.0, 0.0, 0.0)
T = 30.0
SPEED, R_MIN, PATH_RESOLUTION = 1.0, 1.0, 0.05
#: Sim seconds per wall second; odometry Hz of sim time (the node handles TIME_SCALE x ODOM_RATE messages a second).
TIME_SCALE = 2.5
ODOM_RATE = 20.0
#: Wall seconds the node waits for a first odometry after a goal (default 1 s).
ODOMETRY_TIMEOUT = 5.0
#: Wall seconds without odometry and feedback before a mission gives up.
PROGRESS_TIMEOUT = 20.0
#: The node's replan_distance (default), m: a replan starts at the vehicle's foot point on the plan within it.
REPLAN_DISTANCE = 0.05
#: A replan may plan for a vehicle this much slower than SPEED (the controller learns its speed: adapt_speed).
LEARNT_SPEED = 0.1
#: Acceptance (issue 13).
ON_TIME, ON_TIME_SLOW, AT_GOAL, AT_GOAL_HEADING = 0.05, 0.1, 1e-3, 1e-3


@pytest.fixture(scope="module")
def domain_id(ros_env) -> int:
    return domain_id_for(__name__)


def node_args(ns: str) -> list[str]:
    """The planner's arguments (its first odometry may come late on a loaded machine: ODOMETRY_TIMEOUT)."""
    return ["-p", "use_sim_time:=true", "-p", "start_source:=odometry", "-p", f"speed:={SPEED}",
            "-p", f"minimum_turning_radius:={R_MIN}", "-p", f"path_resolution:={PATH_RESOLUTION}",
            "-p", f"odometry_timeout:={ODOMETRY_TIMEOUT}", "-r", f"/clock:={ns}/clock"]


def start_sim(ns: str, domain_id: int, log, *params: str) -> subprocess.Popen:
    """``ccc_vehicle_sim`` at START, publishing ``<ns>/clock`` at TIME_SCALE."""
    cmd = [installed_executable("ccc_vehicle_sim"), "--ros-args", "-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock",
           "-p", "publish_clock:=true", "-p", f"time_scale:={TIME_SCALE}", "-p", f"rate:={ODOM_RATE}",
           "-p", "clock_rate:=200.0", "-p", f"initial_pose:=[{START[0]}, {START[1]}, {START[2]}]",
           "-p", "frame_id:=map"]
    for p in params:
        cmd += ["-p", p]
    env = dict(os.environ, ROS_PYTHON_CHECK_FIELDS="1", ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)


def stop(proc: subprocess.Popen, interrupt: bool = True) -> int:
    """SIGINT (unless sent already: ``interrupt`` false), then the exit status (killed after 15 s)."""
    if interrupt and proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=15.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise


@dataclass
class Flown:
    record: object  # ccc_planner.ros.mission.MissionRecord
    node_log: str
    sim_log: str


def fly(tmp_path, domain_id: int, *sim_params: str, node_params: Sequence[str] = (), goal=GOAL,
        time_to_arrive: float = T) -> Flown:
    """One mission with its own node, simulator and clock (``-p`` values for each); both processes must exit 0
    on SIGINT."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from ccc_planner.ros.feed import NoNodeError
    from ccc_planner.ros.mission import MissionClient, NoProgressError

    ns = unique_namespace("mission")
    failure = record = None
    sim_log_path = tmp_path / f"{ns[1:]}_sim.log"
    extra = [arg for value in node_params for arg in ("-p", value)]
    with open(sim_log_path, "wb") as sim_log, NodeProcess(domain_id, tmp_path / f"{ns[1:]}_node.log",
                                                           *node_args(ns), *extra, ns=ns) as node:
        sim = start_sim(ns, domain_id, sim_log, *sim_params)
        context = Context()
        rclpy.init(context=context, domain_id=domain_id)
        client_node = client = None
        try:
            client_node = rclpy.create_node(
                "mission_client", namespace=ns, context=context, cli_args=["--ros-args", "-r", f"/clock:={ns}/clock"],
                parameter_overrides=[Parameter("use_sim_time", value=True)])
            client = MissionClient(client_node)
            record = client.run(Pose(*goal), "map", time_to_arrive, timeout=PROGRESS_TIMEOUT)
        except (NoNodeError, NoProgressError) as exc:
            failure = exc
        finally:
            if client is not None:
                client.close()
            if client_node is not None:
                client_node.destroy_node()
            rclpy.try_shutdown(context=context)
            sim.send_signal(signal.SIGINT)  # both stop at once
            try:
                node_status = node.stop()
            finally:
                sim_status = stop(sim, interrupt=False)
        node_log = node.text()
    sim_text = sim_log_path.read_text(errors="replace")
    assert failure is None, f"{failure!r}\n--- node ---\n{node_log[-8000:]}\n--- simulator ---\n{sim_text[-3000:]}"
    assert sim_status == 0 and node_status == 0, f"exit statuses {sim_status}, {node_status}\n{node_log}\n{sim_text}"
    assert "Traceback" not in node_log and "Traceback" not in sim_text, f"{node_log}\n{sim_text}"
    return Flown(record, node_log, sim_text)


def report(name: str, flown: Flown) -> None:
    """One line on the mission (pytest -rP shows it): the margins of the acceptance."""
    res = flown.record.result
    print(f"{name}: arrival error {res.arrival_error:+.6f} s, position error {res.position_error:.3g} m, heading "
          f"error {res.heading_error:.3g} rad, {res.replans} replans, {len(flown.record.odometry)} odometry")


def context_text(flown: Flown) -> str:
    from ccc_planner.ros.mission import summary

    return f"{json.dumps(summary(flown.record), indent=1)}\n--- node ---\n{flown.node_log[-6000:]}"


def check_paths(flown: Flown, reachable: bool) -> None:
    """Every Path received: the validator on its CCCTrajectory (same header), the Path's poses on it, starting
    at (or near) the odometry pose of its first stamp, stamped at SPEED; when ``reachable``, of the length that
    ends at the deadline (the first; later ones at the learnt speed)."""
    record = flown.record
    assert record.paths, "no Path received"
    odometry = {o.stamp_ns: o.pose for o in record.odometry}
    for i, path in enumerate(record.paths):
        trajs = [t for t in record.trajectories if t.header == path.header]
        assert trajs, f"path {i}: no CCCTrajectory with its header {path.header}"
        view = TrajectoryView(trajs[-1])
        first, last = path.poses[0], path.poses[-1]
        start = (first.pose.position.x, first.pose.position.y, yaw_of(first.pose.orientation))
        assert_valid_path(view, start, GOAL, view.length, R_MIN)
        check_sampled_path(path, start, GOAL, view.length, R_MIN, PATH_RESOLUTION, "map")
        t_first, t_last = stamp_ns(first.header.stamp), stamp_ns(last.header.stamp)
        assert abs((t_last - t_first) / NS_PER_S - view.length / SPEED) <= 1e-6, f"path {i}: stamps not at {SPEED}"
        if t_first in odometry:  # the odometry the plan started from (best effort: one may be missed), or its
            here = odometry[t_first]  # foot point on the plan when that is within replan_distance (noise)
            assert math.dist(here[:2], start[:2]) <= REPLAN_DISTANCE, (i, here, start)
            assert abs(wrap_to_pi(here.theta - start[2])) <= 2 * REPLAN_DISTANCE / R_MIN, (i, here, start)
        if reachable:  # length = the learnt speed x the time to go: SPEED for the first plan, a bit slower later
            assert abs(view.length - trajs[-1].desired_length) <= 1e-9 * max(1.0, view.length)
            ratio = view.length / (SPEED * (record.deadline_ns - t_first) / NS_PER_S)
            assert (abs(ratio - 1.0) <= 1e-9 if i == 0 else 1.0 - LEARNT_SPEED <= ratio <= 1.0 + 1e-9), (
                f"path {i} of {view.length} m ends {(t_last - record.deadline_ns) / NS_PER_S} s off the deadline; "
                f"paths (start s, end s, length m): {path_table(record)}")
    started = sum(stamp_ns(p.poses[0].header.stamp) in odometry for p in record.paths)
    missed = len(record.paths) - started  # the recorder's odometry is best effort: one in five (at least one) missed
    assert missed <= max(1, 0.2 * len(record.paths)), (
        f"{started} of {len(record.paths)} paths start at a recorded odometry")


def path_table(record) -> list[tuple[float, float, float]]:
    """(first stamp, last stamp, length) of every Path, stamps in s after the goal was sent."""
    def since(stamp) -> float:
        return round((stamp_ns(stamp) - record.sent_ns) / NS_PER_S, 4)

    return [(since(p.poses[0].header.stamp), since(p.poses[-1].header.stamp),
             round(sum(math.dist((a.pose.position.x, a.pose.position.y), (b.pose.position.x, b.pose.position.y))
                       for a, b in zip(p.poses, p.poses[1:])), 4)) for p in record.paths]


def odometry_arrival(flown: Flown) -> tuple[int, int]:
    """(stamp of the last odometry away from the goal, stamp of the first at it within AT_GOAL): the arrival lies
    between them."""
    odo = flown.record.odometry
    at = [i for i, o in enumerate(odo) if math.dist(o.pose[:2], GOAL[:2]) <= AT_GOAL]
    assert at and at[0] > 0, "the recorded odometry never reached the goal"
    return odo[at[0] - 1].stamp_ns, odo[at[0]].stamp_ns


def check_at_goal(flown: Flown) -> None:
    """The result's errors, and the vehicle standing at the goal pose at the end (odometry)."""
    res = flown.record.result
    assert res.position_error <= AT_GOAL and res.heading_error <= AT_GOAL_HEADING, context_text(flown)
    last = flown.record.odometry[-1]
    assert math.dist(last.pose[:2], GOAL[:2]) <= AT_GOAL and abs(wrap_to_pi(last.pose.theta - GOAL[2])) <= AT_GOAL
    assert last.speed == 0.0


def check_arrival_time(flown: Flown, tolerance: float) -> float:
    """The result's arrival time: consistent with its error, within the odometry's bracket, within ``tolerance``
    of the deadline; returns the arrival error (s)."""
    record, res = flown.record, flown.record.result
    arrival = stamp_ns(res.arrival_time)
    assert arrival > 0, context_text(flown)
    assert abs((arrival - record.deadline_ns) / NS_PER_S - res.arrival_error) <= 1e-9
    before, reached = odometry_arrival(flown)  # the node interpolates by the straight distance: a bit early
    assert before - NS_PER_S // 100 <= arrival <= reached, (before, arrival, reached)
    assert abs(res.arrival_error) <= tolerance, context_text(flown)
    return res.arrival_error


def check_feedback(flown: Flown) -> None:
    record = flown.record
    assert record.feedback, "no feedback"
    assert [fb.replans for fb in record.feedback] == sorted(fb.replans for fb in record.feedback)
    for fb in record.feedback:  # predicted arrival - deadline is the predicted lateness
        assert abs((fb.predicted_arrival_ns - record.deadline_ns) / NS_PER_S - fb.predicted_lateness) <= 1e-6


def stall_stands_still(flown: Flown, at: float, duration: float) -> None:
    """The vehicle stood still for the stall, ``at`` s after the first Path's first stamp, and moved before and
    after it (odometry; the simulator publishes none while it reads a new Path, so there are gaps)."""
    record = flown.record
    t0 = stamp_ns(record.paths[0].poses[0].header.stamp)
    window = (t0 + round(at * NS_PER_S), t0 + round((at + duration) * NS_PER_S))
    inside = [o for o in record.odometry if window[0] + NS_PER_S // 10 <= o.stamp_ns < window[1] - NS_PER_S // 10]
    assert inside and all(o.speed == 0.0 for o in inside), [(o.stamp_ns, o.speed) for o in inside]
    assert max(math.dist(o.pose[:2], inside[0].pose[:2]) for o in inside) <= 1e-9  # a replan joins where it is
    assert any(o.speed > 0.0 for o in record.odometry if t0 < o.stamp_ns < window[0])
    assert any(o.speed > 0.0 for o in record.odometry if o.stamp_ns > window[1])


# --------------------------------------------------------------------------- the acceptance missions


def test_stall_of_2_s_at_5_s_arrives_on_time_at_the_goal(tmp_path, domain_id):
    flown = fly(tmp_path, domain_id, "stall_at:=5.0", "stall_duration:=2.0")
    res = flown.record.result
    assert flown.record.accepted and res.error_code == 0, context_text(flown)
    check_arrival_time(flown, ON_TIME)
    check_at_goal(flown)
    stall_stands_still(flown, 5.0, 2.0)
    assert res.replans >= 1 and len(flown.record.paths) == res.replans + 1, context_text(flown)
    check_paths(flown, reachable=True)
    check_feedback(flown)
    assert flown.record.feedback[-1].replans == res.replans
    report("stall 2 s at 5 s", flown)


def test_a_vehicle_3_percent_slow_arrives_within_0_1_s(tmp_path, domain_id):
    flown = fly(tmp_path, domain_id, "speed_scale:=0.97")
    res = flown.record.result
    assert flown.record.accepted and res.error_code == 0, context_text(flown)
    check_arrival_time(flown, ON_TIME_SLOW)
    check_at_goal(flown)
    assert res.replans >= 1, context_text(flown)  # 3 % of 30 s is 0.9 s: it must have caught up
    check_paths(flown, reachable=True)
    check_feedback(flown)
    report("speed_scale 0.97", flown)


#: The unreachable mission: a stall of 10 s, 20 s after the first plan's start, with about 10 m still to go;
#: the grace time long enough for the late arrival (the shortest path from there, 4 to 8 m, plus 0 to 2 s).
LATE_STALL = (20.0, 10.0)
LATE_GRACE = 15.0


def test_a_stall_making_the_deadline_unreachable_reports_the_lateness_and_ends_at_the_goal(tmp_path, domain_id):
    """The lateness expected (the core): the vehicle resumes after the stall on the shortest path from where it
    stood, so it arrives at the stall's end + that length / SPEED; the feedback predicts it, the result has it."""
    from ccc_planner.ros.mission import feedback_before_arrival

    at, duration = LATE_STALL
    flown = fly(tmp_path, domain_id, f"stall_at:={at}", f"stall_duration:={duration}",
                node_params=[f"arrival_grace_time:={LATE_GRACE}"])
    record, res = flown.record, flown.record.result
    assert record.accepted and res.error_code == 0, context_text(flown)  # arrived (late, within the grace time)
    stall_stands_still(flown, at, duration)
    t0 = stamp_ns(record.paths[0].poses[0].header.stamp)
    stood = next(o.pose for o in record.odometry if o.stamp_ns >= t0 + round((at + 0.1) * NS_PER_S))
    shortest = reachable_lengths(tuple(stood), GOAL, R_MIN).intervals[0][0]
    expected = (t0 - record.deadline_ns) / NS_PER_S + at + duration + shortest / SPEED
    assert 0.5 <= expected <= LATE_GRACE - 1.0, expected  # the premise: late, within the grace time
    predictions = feedback_before_arrival(record)
    predicted = predictions[-1].predicted_lateness
    assert abs(predicted - expected) <= ON_TIME_SLOW, (predicted, expected, context_text(flown))
    assert max(fb.predicted_lateness for fb in predictions) <= expected + ON_TIME_SLOW
    error = check_arrival_time(flown, LATE_GRACE)
    assert abs(error - expected) <= ON_TIME_SLOW, (error, expected, context_text(flown))
    check_at_goal(flown)
    check_paths(flown, reachable=False)
    check_feedback(flown)
    report(f"unreachable (expected lateness {expected:+.4f} s, predicted {predicted:+.4f} s)", flown)


# --------------------------------------------------------------------------- ccc-mission, the command


def mission_command(ns: str, *args: str) -> list[str]:
    return [sys.executable, "-m", "ccc_planner.ros.mission", *args, "--ros-args", "-p", "use_sim_time:=true",
            "-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]


def test_ccc_mission_with_a_relative_deadline_prints_json_writes_the_plot_and_exits_0(tmp_path, domain_id):
    ns = unique_namespace("cli")
    png = tmp_path / "mission.png"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_PYTHON_CHECK_FIELDS="1")
    with open(tmp_path / "sim.log", "wb") as sim_log, NodeProcess(domain_id, tmp_path / "node.log",
                                                                   *node_args(ns), ns=ns) as node:
        sim = start_sim(ns, domain_id, sim_log, "stall_at:=1.0", "stall_duration:=1.0")
        try:
            done = subprocess.run(mission_command(ns, "--goal", "4.0", "3.0", "1.0", "--time-to-arrive", "10",
                                                  "--relative", "--json", "--plot", str(png)),
                                  capture_output=True, text=True, env=env, timeout=90)
        finally:
            assert stop(sim) == 0
        assert node.stop() == 0
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}\n{node.text()}"
    info = json.loads(done.stdout)
    assert info["error"] == "NONE" and abs(info["arrival_error"]) <= ON_TIME and info["replans"] >= 1, info
    # the deadline the node counted from acceptance: 10 s after the goal was sent, plus the answer's latency
    # (its clock may lag this client's by a /clock message)
    assert 9.9 <= info["deadline"] - info["sent_time"] <= 11.0, info
    assert info["arrival_time"] - info["deadline"] == pytest.approx(info["arrival_error"], abs=1e-6)
    assert info["final_position_error"] <= AT_GOAL and info["paths"] == info["replans"] + 1, info
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ccc_mission_without_a_planner_exits_1_naming_the_action_and_2_for_a_bad_goal(domain_id, monkeypatch,
                                                                                      capsys):
    from ccc_planner.ros.mission import main

    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    ns = unique_namespace("none")
    assert main(["--goal", "1", "2", "0", "--timeout", "0.5", "--namespace", ns]) == 1
    err = capsys.readouterr().err
    assert "action server ccc_planner/arrive is not available within 0.5 s" in err and ns in err, err
    with pytest.raises(SystemExit) as exit_info:
        main(["--goal", "1", "nan", "0"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "--goal must be three finite numbers" in err and "nan" in err, err


# --------------------------------------------------------------------------- the summary, without ROS


def recorded(error_code: int = 0, arrival_error: float = 0.01, accepted: bool = True):
    """A MissionRecord as the client fills it: deadline 40 s, arrival ``arrival_error`` s from it."""
    from builtin_interfaces.msg import Time
    from ccc_planner_msgs.action import Arrive

    from ccc_planner.ros.mission import FeedbackSample, MissionRecord, OdometrySample

    deadline = 40 * NS_PER_S
    record = MissionRecord(Pose(*GOAL), "map", T, 10 * NS_PER_S, deadline, accepted=accepted)
    record.odometry = [OdometrySample(10 * NS_PER_S, Pose(*START), 0.0), OdometrySample(25 * NS_PER_S,
                       Pose(8.0, 3.0, 0.5), 1.0), OdometrySample(41 * NS_PER_S, Pose(*GOAL), 0.0)]
    record.feedback = [FeedbackSample(20 * NS_PER_S, 12.0, deadline + NS_PER_S // 2, 0.5, 1),
                       FeedbackSample(30 * NS_PER_S, 3.0, deadline, 0.0, 2)]
    if accepted:
        arrival = deadline + round(arrival_error * NS_PER_S) if error_code == 0 else 0
        record.result = Arrive.Result(error_code=error_code, error_msg="why", replans=2, position_error=1e-4,
                                      heading_error=2e-4, arrival_error=arrival_error if arrival else math.nan,
                                      arrival_time=Time(sec=arrival // NS_PER_S, nanosec=arrival % NS_PER_S))
    return record


@pytest.mark.parametrize("error_code, arrival_error, accepted, status", [
    (0, 0.01, True, 0), (0, -0.049, True, 0), (0, 0.2, True, 3), (0, -0.2, True, 3),
    (7, 0.0, True, 3), (4, 0.0, True, 3), (2, 0.0, True, 2), (3, 0.0, True, 2), (6, 0.0, True, 1),
    (8, 0.0, True, 4), (9, 0.0, True, 4), (1, 0.0, True, 4), (0, 0.0, False, 4),
])
def test_exit_code_follows_the_result_and_the_time_tolerance(error_code, arrival_error, accepted, status):
    from ccc_planner.ros.mission import exit_code

    assert exit_code(recorded(error_code, arrival_error, accepted), time_tolerance=ON_TIME) == status


def test_summary_names_arrival_errors_replans_and_lateness():
    from ccc_planner.ros.mission import FeedbackSample, summary, summary_text

    late = recorded(arrival_error=0.0123)
    late.feedback.append(FeedbackSample(41 * NS_PER_S, 0.0, 41 * NS_PER_S, 1.0, 2))  # after the arrival: ignored
    info = summary(late)
    assert info["arrival_error"] == 0.0123 and info["arrival_time"] == 40.0123 and info["replans"] == 2
    assert info["predicted_lateness_last"] == 0.0 and info["predicted_lateness_largest"] == 0.5
    assert info["final_position_error"] == 0.0 and info["deadline"] - info["sent_time"] == T
    text = summary_text(info)
    for words in ("deadline t = 40 s", "arrival error +0.0123 s (late)", "position error 0.0001 m",
                  "heading error 0.0002 rad; 2 replans", "result: NONE (why)", "largest +0.5 s"):
        assert words in text, text
    missed = summary_text(summary(recorded(error_code=7)))
    assert "did not arrive" in missed and "DEADLINE_MISSED (why)" in missed, missed
    assert "rejected" in summary_text(summary(recorded(accepted=False)))
