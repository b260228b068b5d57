"""``ccc-feed`` (``make feed``) against the installed node running in a subprocess, as a newcomer runs them in
two shells: what it prints is the Path the node published (checked against a probe's copy and validated), a
refusal prints the node's reason, and with no node it says what to start instead of hanging."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path as FsPath
from types import SimpleNamespace

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from ros_helpers import (  # noqa: E402
    NodeProcess,
    RosEnv,
    TrajectoryView,
    check_sampled_path,
    unique_namespace,
    wait_for,
    yaw_of,
)
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402
from ccc_planner.errors import format_intervals  # noqa: E402
from ccc_planner.ros.feed import EXAMPLE1_GOAL, EXAMPLE1_LENGTH, EXAMPLE1_START  # noqa: E402

pytestmark = pytest.mark.ros

R_MIN = 1.0  # the node's default minimum_turning_radius, the paper's Example 1
STEP = 0.05  # config/ccc_planner.yaml's path_resolution
#: Seconds for DDS discovery, the service answer and the published plan on a loaded 2-core machine.
FEED_TIMEOUT = 30.0


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


@pytest.fixture(scope="module")
def node(ros: RosEnv, tmp_path_factory: pytest.TempPathFactory):
    """The node as `make run` starts it (the package's params file), in a namespace of its own."""
    params = FsPath(__file__).resolve().parents[1] / "config" / "ccc_planner.yaml"
    log = tmp_path_factory.mktemp("feed") / "node.log"
    with NodeProcess(ros.domain_id, log, "--params-file", str(params)) as proc:
        yield proc
    assert proc.proc.returncode == 0 and "Traceback" not in proc.text(), proc.text()


def feed(ros: RosEnv, *args: str, timeout: float = FEED_TIMEOUT) -> subprocess.CompletedProcess:
    """Run the feeder (``python -m``: what the ``ccc-feed`` console script calls) on the test's domain."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    cmd = [sys.executable, "-m", "ccc_planner.ros.feed", "--timeout", str(timeout), *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout + 30)


def view_of(plan: dict) -> SimpleNamespace:
    """The printed plan in the shape test/validator.py expects (0 = straight, as in CCCSegment)."""
    segments = [
        SimpleNamespace(signed_radius=s["signed_radius"] or None, angle=s["angle"], length=s["length"],
                        start=tuple(s["start"]), end=tuple(s["end"]))
        for s in plan["segments"]
    ]
    return SimpleNamespace(segments=segments, word=plan["word"], length=plan["length"],
                           changeover_points=[tuple(p) for p in plan["changeover_points"]])


def test_feed_prints_the_path_the_node_published(ros: RosEnv, node: NodeProcess) -> None:
    paths = ros.collect(Path, f"{node.ns}/path")
    trajs = ros.collect(CCCTrajectory, f"{node.ns}/trajectory")
    out = feed(ros, "--namespace", node.ns, "--json")
    assert out.returncode == 0, out.stderr + node.text()
    plan = json.loads(out.stdout)
    assert plan["ok"] and plan["topic"] == f"{node.ns}/path" and plan["frame"] == "map"
    # what it printed is a valid CCC path of the paper's Example 1 ...
    assert plan["desired_length"] == EXAMPLE1_LENGTH
    assert_valid_path(view_of(plan), EXAMPLE1_START, EXAMPLE1_GOAL, EXAMPLE1_LENGTH, R_MIN)
    # ... and exactly what the node published on its topics
    path = paths.wait_for(lambda m: len(m.poses) == len(plan["poses"]))
    check_sampled_path(path, EXAMPLE1_START, EXAMPLE1_GOAL, EXAMPLE1_LENGTH, R_MIN, STEP, "map")
    for (x, y, yaw), p in zip(plan["poses"], path.poses):
        assert (x, y) == (p.pose.position.x, p.pose.position.y)
        assert math.isclose(yaw, yaw_of(p.pose.orientation), abs_tol=1e-12)
    traj = trajs.wait_for(lambda m: m.word == plan["word"] and m.length == plan["length"])
    assert_valid_path(TrajectoryView(traj), EXAMPLE1_START, EXAMPLE1_GOAL, EXAMPLE1_LENGTH, R_MIN)
    assert [s.length for s in traj.segments] == [s["length"] for s in plan["segments"]]


def test_feed_text_names_the_plan_and_its_poses(ros: RosEnv, node: NodeProcess) -> None:
    start, goal, length = (0.0, 0.0, 0.0), (3.0, 2.0, math.pi / 2), 12.0
    paths = ros.collect(Path, f"{node.ns}/path")
    out = feed(ros, "--namespace", node.ns, "--start", *map(repr, start), "--goal", *map(repr, goal),
               "--length", "12")
    assert out.returncode == 0, out.stderr + node.text()
    def is_the_feeds(m: Path) -> bool:  # the node also replans when the new start and goal meet the old length
        xy = [(p.pose.position.x, p.pose.position.y) for p in m.poses]
        chords = sum(math.dist(a, b) for a, b in zip(xy, xy[1:]))
        return bool(xy) and math.isclose(xy[-1][0], goal[0], abs_tol=1e-9) and abs(chords - length) < 0.01

    path = paths.wait_for(is_the_feeds)
    check_sampled_path(path, start, goal, length, R_MIN, STEP, "map")
    lines = out.stdout.splitlines()
    assert lines[0].startswith("planned ") and "of length 12 m (desired 12 m, r_min 1 m)" in lines[0], lines
    assert f"{node.ns}/path: nav_msgs/Path with {len(path.poses)} poses" in out.stdout
    last = lines[-1].split()  # pose index, s, x, y, yaw [deg] of the last pose: the goal
    assert int(last[0]) == len(path.poses) - 1
    assert (float(last[2]), float(last[3]), float(last[4])) == (3.0, 2.0, 90.0)


def test_feed_prints_the_nodes_refusal_with_the_reachable_lengths(ros: RosEnv, node: NodeProcess) -> None:
    out = feed(ros, "--namespace", node.ns, "--length", "5")
    assert out.returncode == 3, out.stdout + out.stderr
    reach = reachable_lengths(EXAMPLE1_START, EXAMPLE1_GOAL, R_MIN)
    assert "desired length 5 m is not reachable" in out.stderr
    assert format_intervals(reach.intervals) in out.stderr, out.stderr
    assert out.stdout == ""


def test_feed_refuses_a_bad_frame_with_the_nodes_reason(ros: RosEnv, node: NodeProcess) -> None:
    out = feed(ros, "--namespace", node.ns, "--frame", "/map")
    assert out.returncode == 2, out.stdout + out.stderr
    assert "'/map'" in out.stderr and "must not start with '/'" in out.stderr


def test_feed_without_a_node_says_what_to_start(ros: RosEnv) -> None:
    ns = unique_namespace("nobody")
    out = feed(ros, "--namespace", ns, timeout=1.0)
    assert out.returncode == 1, out.stdout + out.stderr
    assert f"service {ns}/ccc_planner/compute_path is not available within 1 s" in out.stderr
    assert "make run" in out.stderr and f"ROS_DOMAIN_ID={ros.domain_id}" in out.stderr


def test_feed_stops_on_sigint_with_status_130(ros: RosEnv) -> None:
    ns = unique_namespace("nobody")
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    cmd = [sys.executable, "-m", "ccc_planner.ros.feed", "--namespace", ns, "--timeout", "60"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert wait_for(lambda: ("ccc_feed", ns) in ros.probe.get_node_names_and_namespaces(), FEED_TIMEOUT)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=FEED_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130 and "Traceback" not in err, err


@pytest.mark.parametrize("bad", [["--timeout", "0"], ["--timeout", "nan"], ["--length"], ["--start", "1", "2"]])
def test_feed_usage_errors_exit_2(bad: list[str]) -> None:
    out = subprocess.run([sys.executable, "-m", "ccc_planner.ros.feed", *bad], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2 and "usage: ccc-feed" in out.stderr, out.stderr
