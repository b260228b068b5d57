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

from ament_index_python.packages import PackageNotFoundError, get_package_prefix  # noqa: E402
from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from ccc_planner_msgs.srv import ComputePath  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from ros_helpers import RosEnv, TrajectoryView, check_sampled_path, pose_msg, unique_namespace, wait_for  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402

pytestmark = pytest.mark.ros

START = (0.0, 0.0, 0.0)
GOAL = (3.0, 2.0, math.pi / 2)
LENGTH = reachable_lengths(START, GOAL, 1.0).intervals[-1][0] + 2.0
#: Seconds the process may take to start (DDS discovery included) or to stop.
STARTUP_TIMEOUT = 30.0
STOP_TIMEOUT = 15.0


def node_executable() -> FsPath:
    """``<prefix>/lib/ccc_planner/ccc_planner_node``, the prefix resolved as ``ros2 run`` does."""
    try:
        prefix = get_package_prefix("ccc_planner")
    except PackageNotFoundError:
        pytest.fail("package ccc_planner is not installed: run `make setup` and source scripts/env.sh")
    exe = FsPath(prefix) / "lib" / "ccc_planner" / "ccc_planner_node"
    assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} is not an executable"
    return exe


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


class NodeProcess:
    """The node executable in a subprocess, its output going to a log file."""

    def __init__(self, ros: RosEnv, log: FsPath, *ros_args: str) -> None:
        self.ns = unique_namespace("sub")
        self.log = log
        env = dict(os.environ, ROS_PYTHON_CHECK_FIELDS="1", ROS_DOMAIN_ID=str(ros.domain_id), PYTHONUNBUFFERED="1")
        cmd = [str(node_executable()), "--ros-args", "-r", f"__ns:={self.ns}", *ros_args]
        with open(log, "wb") as out:
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT) -> int:
        """Send ``sig`` and return the exit status (killing the process if it does not stop in time)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            pytest.fail(f"node did not stop within {STOP_TIMEOUT} s after signal {sig}:\n{self.text()}")


def test_run_drive_and_sigint(ros: RosEnv, tmp_path: FsPath) -> None:
    node = NodeProcess(ros, tmp_path / "node.log", "-p", "path_resolution:=0.1")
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
    node = NodeProcess(ros, tmp_path / "node.log")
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
    node = NodeProcess(ros, tmp_path / "node.log", "-p", bad)
    try:
        status = node.proc.wait(timeout=STARTUP_TIMEOUT)
    except subprocess.TimeoutExpired:
        node.stop()
        pytest.fail(f"node with {bad} did not exit:\n{node.text()}")
    log = node.text()
    assert status != 0 and "invalid configuration" in log, log
    assert "Traceback" not in log, log
