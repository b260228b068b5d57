"""Hostile-input fuzz of ``ccc_planner_node`` as a separate process, through real DDS (loopback).

A probe sends a few hundred malformed and hostile messages (NaN / inf positions, zero, denormal, NaN and
unnormalised quaternions, 10 km poses, empty / slash / mismatched / huge frame ids, negative / zero / denormal /
1e12 lengths), one at a time, then bursts of 1 000 messages, then a good request. Checked:

* the node process stays alive throughout;
* every message the contract says must be refused is reported: a WARN status with a non-empty ``last_error``;
* every hostile message that is in fact plannable (e.g. a 10 km pose with a reachable length, L = 1e12 m) gives
  an OK status and a ``trajectory`` that passes ``test/validator.py``;
* after each item and after the bursts, a good request gets a valid path.

The expectation is computed here from the planar-pose rules documented in ``ccc_planner/ros/convert.py`` and the
core's ``reachable_lengths`` -- not by calling the node's conversion code.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path as FsPath

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")
import ccc_planner_msgs  # noqa: E402,F401
import rclpy  # noqa: E402,F401  (a hard dependency: no skip if missing)

sys.path.insert(0, str(FsPath(__file__).resolve().parents[1] / "bench"))

from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from node_bench import NodeProcess  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import (  # noqa: E402
    RosEnv,
    TrajectoryView,
    domain_env,
    pose_msg,
    private_domain_id,
    unique_namespace,
    wait_for,
)
from std_msgs.msg import Float64  # noqa: E402
from validator import check_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402

pytestmark = pytest.mark.ros

R_MIN = 1.0
START = (0.0, 0.0, 0.0)
GOAL = (4.0, 3.0, 1.0)
BASE_LENGTH = reachable_lengths(START, GOAL, R_MIN).intervals[-1][0] + 2.0
DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
NAN, INF = math.nan, math.inf
TINY = 5e-324  # smallest denormal
WAIT = 20.0


# --------------------------------------------------------------------------- independent expectation


@dataclass
class State:
    """What the node has last received on each input topic."""

    start: PoseStamped = field(default_factory=lambda: pose_msg(*START))
    goal: PoseStamped = field(default_factory=lambda: pose_msg(*GOAL))
    length: float = BASE_LENGTH


def _planar_pose(msg: PoseStamped) -> tuple[float, float, float] | None:
    """(x, y, yaw) if the pose is acceptable by the documented rules, else None."""
    p, q = msg.pose.position, msg.pose.orientation
    if not all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)):
        return None
    n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w
    if n2 == 0.0 or abs(n2 - 1.0) >= 1e-2:
        return None
    n = math.sqrt(n2)
    x, y, z, w = q.x / n, q.y / n, q.z / n, q.w / n
    if 2.0 * math.asin(min(1.0, math.hypot(x, y))) > 1e-2:
        return None
    return (p.x, p.y, math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def expected(state: State) -> str:
    """``"plan"`` if the node must plan ``state``, ``"refuse"`` if it must refuse it."""
    fs, fg = state.start.header.frame_id, state.goal.header.frame_id
    if not fs or not fg or fs.startswith("/") or fg.startswith("/") or fs != fg:
        return "refuse"
    a, b = _planar_pose(state.start), _planar_pose(state.goal)
    if a is None or b is None or not (math.isfinite(state.length) and state.length > 0):
        return "refuse"
    return "plan" if reachable_lengths(a, b, R_MIN).contains(state.length) else "refuse"


# --------------------------------------------------------------------------- hostile messages


def _pose_with(base: tuple, frame: str = "map", **fields: float) -> PoseStamped:
    msg = pose_msg(*base, frame=frame)
    for name, value in fields.items():
        part, attr = name.split("__")
        setattr(getattr(msg.pose, part), attr, float(value))
    return msg


def _quat(x: float, y: float, z: float, w: float) -> dict[str, float]:
    return {"orientation__x": x, "orientation__y": y, "orientation__z": z, "orientation__w": w}


def hostile_items() -> list[tuple[str, list[tuple[str, object]]]]:
    """(name, steps): each step is (topic, message); the items are sent one after another."""
    items: list[tuple[str, list[tuple[str, object]]]] = []
    for topic, base in (("start_pose", START), ("goal_pose", GOAL)):
        for attr in ("x", "y", "z"):
            for v in (NAN, INF, -INF):
                items.append((f"{topic}.position.{attr}={v}", [(topic, _pose_with(base, **{f"position__{attr}": v}))]))
        quats = {
            "zero": _quat(0.0, 0.0, 0.0, 0.0), "denormal_w": _quat(0.0, 0.0, 0.0, TINY),
            "all_denormal": _quat(TINY, TINY, TINY, TINY), "norm2": _quat(0.0, 0.0, 0.0, 2.0),
            "half": _quat(0.0, 0.0, 0.0, 0.5), "roll": _quat(math.sin(0.25), 0.0, 0.0, math.cos(0.25)),
            "pitch": _quat(0.0, math.sin(0.25), 0.0, math.cos(0.25)), "flipped": _quat(1.0, 0.0, 0.0, 0.0),
            "slightly_off": _quat(0.0, 0.0, 0.0, 1.004),
        }
        for c in "xyzw":
            for v in (NAN, INF, -INF):
                q = _quat(0.0, 0.0, 0.0, 1.0)
                q[f"orientation__{c}"] = v
                quats[f"{c}={v}"] = q
        for qname, q in quats.items():
            items.append((f"{topic}.orientation {qname}", [(topic, _pose_with(base, **q))]))
        for fname, frame in (("empty", ""), ("slash", "/map"), ("other", "odom"), ("huge", "m" * 100_000),
                             ("unicode", "карта")):
            items.append((f"{topic}.frame {fname}", [(topic, pose_msg(*base, frame=frame))]))
        for yaw in (math.pi, -math.pi, 3 * math.pi, 1e3):  # yaws beyond pi; pose_msg may give w < 0 (-q = q)
            items.append((f"{topic} yaw {yaw:g}", [(topic, pose_msg(base[0], base[1], yaw))]))
        for dist in (1e4, -1e4):
            far = (base[0] + dist, base[1] - dist, base[2])
            items.append((f"{topic} {dist:g} m away", [(topic, pose_msg(*far))]))
    far_start, far_goal = (1e4, 1e4, 0.3), (1e4 + 5.0, 1e4 - 2.0, -2.0)
    far_len = reachable_lengths(far_start, far_goal, R_MIN).intervals[-1][0] + 1.0
    items.append(("10 km start and goal, reachable length", [
        ("start_pose", pose_msg(*far_start)), ("goal_pose", pose_msg(*far_goal)), ("desired_length", far_len)]))
    items.append(("huge frame id on both (4 kB)", [
        ("start_pose", pose_msg(*START, frame="f" * 4096)), ("goal_pose", pose_msg(*GOAL, frame="f" * 4096))]))
    l_m = reachable_lengths(START, GOAL, R_MIN).l_m
    for v in (NAN, INF, -INF, -1.0, 0.0, -0.0, TINY, -TINY, 1e-300, 0.5 * l_m, l_m * (1 - 1e-6), 1e12, 1e6, l_m):
        items.append((f"desired_length={v!r}", [("desired_length", v)]))
    return items


# --------------------------------------------------------------------------- fixtures


class Harness:
    """The node process plus probe publishers and collectors."""

    def __init__(self, ros: RosEnv) -> None:
        self.ros = ros
        self.ns = unique_namespace("fuzz")
        self.node = NodeProcess(self.ns, ros.domain_id, {"minimum_turning_radius": R_MIN})
        self.diag = ros.collect(DiagnosticArray, f"{self.ns}/diagnostics", DEEP)
        self.traj = ros.collect(CCCTrajectory, f"{self.ns}/trajectory", DEEP)
        assert wait_for(lambda: self.traj.subscription.get_publisher_count() > 0, 30.0), (
            "node did not come up:\n" + self.node.log_text())
        self.pubs = {
            "start_pose": ros.publisher(PoseStamped, f"{self.ns}/start_pose"),
            "goal_pose": ros.publisher(PoseStamped, f"{self.ns}/goal_pose"),
            "desired_length": ros.publisher(Float64, f"{self.ns}/desired_length"),
        }
        self.state = State()
        self.refusals_sent = 0
        self.refusals_reported = 0
        self.fresh = 0

    def publish(self, topic: str, msg: object) -> None:
        """Publish on an input topic and track the node's input state."""
        if topic == "desired_length":
            value = float(msg)  # type: ignore[arg-type]
            self.pubs[topic].publish(Float64(data=value))
            self.state = replace(self.state, length=value)
        else:
            self.pubs[topic].publish(msg)
            self.state = replace(self.state, **{topic.split("_")[0]: msg})

    def statuses(self, after: int) -> list[DiagnosticStatus]:
        return [s for arr in self.diag.snapshot()[after:] for s in arr.status]

    def step(self, name: str, topic: str, msg: object) -> None:
        """Send one message and check the node's reaction against the expectation."""
        n_diag, n_traj = len(self.diag.snapshot()), len(self.traj.snapshot())
        self.publish(topic, msg)
        want = expected(self.state)
        if want == "refuse":
            self.refusals_sent += 1
            ok = wait_for(lambda: any(s.level == DiagnosticStatus.WARN and _value(s, "last_error")
                                      for s in self.statuses(n_diag)), WAIT)
            assert ok, f"{name}: refusal not reported (no WARN with last_error)\n{self.node.log_text()}"
            self.refusals_reported += 1
        else:
            got = self.traj.wait_for(lambda m: len(m.segments) > 0, WAIT, after=n_traj)
            self.check_trajectory(name, got)
            assert wait_for(lambda: any(s.level == DiagnosticStatus.OK and _value(s, "word")
                                        for s in self.statuses(n_diag)), WAIT), f"{name}: no OK status"
        assert self.node.alive(), f"node died after {name}:\n{self.node.log_text()}"

    def check_trajectory(self, name: str, msg: CCCTrajectory) -> None:
        start, goal = _planar_pose(self.state.start), _planar_pose(self.state.goal)
        problems = check_path(TrajectoryView(msg), start, goal, self.state.length, R_MIN)
        assert not problems, f"{name}: invalid path for {start} -> {goal}, L={self.state.length!r}: {problems}"

    def good_request(self, name: str) -> None:
        """Restore good start and goal, send a fresh reachable length, expect a valid plan of exactly it."""
        self.fresh += 1
        length = BASE_LENGTH + 1e-3 * self.fresh
        self.publish("start_pose", pose_msg(*START))
        self.publish("goal_pose", pose_msg(*GOAL))
        n_traj = len(self.traj.snapshot())
        self.publish("desired_length", length)
        got = self.traj.wait_for(lambda m: len(m.segments) > 0 and m.desired_length == length, WAIT, after=n_traj)
        self.check_trajectory(f"good request after {name}", got)

    def close(self) -> None:
        self.node.stop()


def _value(status: DiagnosticStatus, key: str) -> str:
    return next((kv.value for kv in status.values if kv.key == key), "")


@pytest.fixture(scope="module")
def harness(ros_env: None):
    with domain_env(private_domain_id(__name__, 7)), RosEnv(__name__) as env:
        h = Harness(env)
        try:
            h.good_request("start-up")
            yield h
        finally:
            h.close()


# --------------------------------------------------------------------------- tests


def test_hostile_messages_one_by_one(harness: Harness) -> None:
    """Each hostile message is refused and reported, or (if plannable) planned validly; the node recovers."""
    items = hostile_items()
    assert len(items) >= 90
    for name, steps in items:
        for topic, msg in steps:
            harness.step(name, topic, msg)
        harness.good_request(name)
    assert harness.refusals_reported == harness.refusals_sent > 0


def test_bursts_then_good_request(harness: Harness) -> None:
    """1 000-message bursts on each input topic (hostile and good mixed) leave a live node that plans validly."""
    bad_lengths = (NAN, INF, -1.0, 0.0, 1e12, TINY)
    for i in range(1000):
        harness.publish("desired_length", bad_lengths[i % len(bad_lengths)] if i % 3 else BASE_LENGTH + 1e-4 * i)
    bad_poses = [_pose_with(START, position__x=NAN), _pose_with(START, **_quat(0.0, 0.0, 0.0, 0.0)),
                 pose_msg(*START, frame=""), pose_msg(1e4, 1e4, 0.0), pose_msg(*START)]
    for i in range(1000):
        harness.publish("start_pose", bad_poses[i % len(bad_poses)])
    for i in range(1000):
        harness.publish("goal_pose", pose_msg(*GOAL, frame="/map") if i % 2 else pose_msg(*GOAL))
    assert harness.node.alive(), harness.node.log_text()
    harness.good_request("bursts")
    assert harness.node.alive(), harness.node.log_text()
