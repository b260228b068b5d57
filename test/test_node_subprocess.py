"""The installed executable, as ``ros2 run ccc_planner ccc_planner_node`` starts it: driven by topics and the
service from this process, then stopped with SIGINT (exit status 0, no Traceback in its log)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
from pathlib import Path as FsPath

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from ccc_planner_msgs.srv import ComputePath  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from ros_helpers import (  # noqa: E402
    NodeProcess,
    RosEnv,
    TrajectoryView,
    check_sampled_path,
    pose_msg,
    wait_for,
)
from std_msgs.msg import Float64  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402

pytestmark = pytest.mark.ros

START = (0.0, 0.0, 0.0)
GOAL = (3.0, 2.0, math.pi / 2)
LENGTH = reachable_lengths(START, GOAL, 1.0).intervals[-1][0] + 2.0
#: Seconds the process may take to start (DDS discovery included).
STARTUP_TIMEOUT = 30.0


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


def test_run_drive_and_sigint(ros: RosEnv, tmp_path: FsPath) -> None:
    node = NodeProcess(ros.domain_id, tmp_path / "node.log", "-p", "path_resolution:=0.1")
    try:
        # service
        req = ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=LENGTH)
        resp = ros.call(ComputePath, f"{node.ns}/ccc_planner/compute_path", req, timeout=STARTUP_TIMEOUT)
        assert resp.error_code == ComputePath.Response.NONE, resp.error_msg
        check_sampled_path(resp.path, START, GOAL, LENGTH, 1.0, 0.1, "map")
        assert_valid_path(TrajectoryView(resp.trajectory), START, GOAL, LENGTH, 1.0)
        # topics: a bad length first, then a good one
        paths = ros.collect(Path, f"{node.ns}/path")
        trajs = ros.collect(CCCTrajectory, f"{node.ns}/trajectory")
        start_pub = ros.publisher(PoseStamped, f"{node.ns}/start_pose")
        goal_pub = ros.publisher(PoseStamped, f"{node.ns}/goal_pose")
        length_pub = ros.publisher(Float64, f"{node.ns}/desired_length")
        start_pub.publish(pose_msg(*START))
        goal_pub.publish(pose_msg(*GOAL))
        length_pub.publish(Float64(data=math.nan))
        paths.wait_for(lambda m: not m.poses)
        length_pub.publish(Float64(data=LENGTH))
        path = paths.wait_for(lambda m: len(m.poses) > 0)
        check_sampled_path(path, START, GOAL, LENGTH, 1.0, 0.1, "map")
        traj = trajs.wait_for(lambda m: len(m.segments) > 0)
        assert_valid_path(TrajectoryView(traj), START, GOAL, LENGTH, 1.0)
    finally:
        status = node.stop(signal.SIGINT)
    log = node.text()
    assert status == 0, log
    assert "Traceback" not in log, log
    assert "ready" in log and "planning failed" in log


def test_sigterm_exits_cleanly(ros: RosEnv, tmp_path: FsPath) -> None:
    node = NodeProcess(ros.domain_id, tmp_path / "node.log")
    try:
        assert wait_for(
            lambda: f"{node.ns}/ccc_planner/get_reachable_lengths" in dict(ros.probe.get_service_names_and_types()),
            STARTUP_TIMEOUT,
        ), node.text()
    finally:
        status = node.stop(signal.SIGTERM)
    assert status == 0, node.text()
    assert "Traceback" not in node.text()


@pytest.mark.parametrize("bad", ["minimum_turning_radius:=-1.0", "objective:=fastest", "global_frame:=/map"])
def test_invalid_configuration_exits_with_error_and_no_traceback(ros: RosEnv, tmp_path: FsPath, bad: str) -> None:
    node = NodeProcess(ros.domain_id, tmp_path / "node.log", "-p", bad)
    try:
        status = node.proc.wait(timeout=STARTUP_TIMEOUT)
    except subprocess.TimeoutExpired:
        node.stop()
        pytest.fail(f"node with {bad} did not exit:\n{node.text()}")
    log = node.text()
    assert status != 0 and "invalid configuration" in log, log
    assert "Traceback" not in log, log
