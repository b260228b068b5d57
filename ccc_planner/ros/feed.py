"""``ccc-feed`` (``make feed``): send a running ``ccc_planner_node`` one planning problem and print its answer.

For a second shell while ``make run`` (or ``ros2 run ccc_planner ccc_planner_node``) runs, with no
``ros2`` CLI needed. By default it sends the paper's Example 1 (A = (-3 m, 1 m, pi/4), B = origin,
desired length 11.152 m; the node's ``minimum_turning_radius`` applies, 1 m by default):

1. asks ``~/compute_path`` (no side effects) whether the node can plan it; a refusal is printed with
   the node's reason (and the reachable lengths) and ends the run;
2. publishes ``start_pose``, ``goal_pose`` and ``desired_length`` as any client would, so the node
   plans and publishes on ``path`` / ``trajectory`` / ``changeover_markers`` (what RViz shows);
3. waits for the published ``trajectory`` that equals the service's answer and the ``path`` stamped
   with it, and prints both (``--json``: one JSON object, for scripts and tests).

Exit codes, as ``ccc-plan``: 0 planned, 2 invalid input (or argparse usage), 3 unreachable length,
4 the node failed to plan; 1 no node answered within ``--timeout`` seconds; 130 interrupted; 141 stdout
closed early.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import rclpy
from ccc_planner_msgs.msg import CCCTrajectory
from ccc_planner_msgs.srv import ComputePath
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Float64

from ccc_planner.cli import (
    EXIT_BROKEN_PIPE,
    EXIT_FAILURE,
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_UNREACHABLE,
)
from ccc_planner.ros import convert
from ccc_planner.ros.node import NODE_NAME
from ccc_planner.ros.runtime import try_shutdown_quietly

#: The paper's Example 1: start (x [m], y [m], heading [rad]), goal, and one of its tabled lengths [m].
EXAMPLE1_START = (-3.0, 1.0, math.pi / 4)
EXAMPLE1_GOAL = (0.0, 0.0, 0.0)
EXAMPLE1_LENGTH = 11.152
#: No node (service, subscriptions) within ``--timeout``.
EXIT_NO_NODE = 1
#: The node's input QoS (reliable, volatile, depth 10) and its latched output QoS.
INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
OUTPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Lines of the printed pose table (evenly spaced poses, the first and the last included).
TABLE_ROWS = 12


class NoNodeError(RuntimeError):
    """No ccc_planner node answered (service missing, inputs unsubscribed or no plan published) in time."""


def absolute_namespace(namespace: str) -> str:
    """``"/"`` for the root namespace, else ``"/a/b"`` (absolute, no trailing slash)."""
    return "/" + "/".join(p for p in namespace.split("/") if p)


def pose_stamped(pose: Sequence[float], frame: str) -> PoseStamped:
    """A planar PoseStamped of ``(x [m], y [m], heading [rad])`` in ``frame``."""
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x = float(pose[0])
    msg.pose.position.y = float(pose[1])
    msg.pose.orientation = convert.quaternion_from_yaw(float(pose[2]))
    return msg


def same_plan(a: CCCTrajectory, b: CCCTrajectory) -> bool:
    """Whether two CCCTrajectory messages describe the same plan (every field but the header)."""
    fields = ("word", "length", "desired_length", "r_min", "r1", "r2", "r3", "segments", "changeover_points")
    return all(_equal(getattr(a, f), getattr(b, f)) for f in fields) and _equal(a.k, b.k)


def _equal(x: Any, y: Any) -> bool:
    if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
        return True  # k is NaN where the family is degenerate
    return x == y


class Feeder:
    """One request to the node: the service check, the topic inputs, the published plan.

    Topic and service names are relative, resolved in the feeder node's namespace (``--namespace``), so
    the remaps given to the planner node (``--ros-args -r goal_pose:=...``) work on the feeder too.
    """

    def __init__(self, node: Node, node_name: str = NODE_NAME) -> None:
        self.node = node
        self.client = node.create_client(ComputePath, f"{node_name}/compute_path")
        self.start_pub = node.create_publisher(PoseStamped, "start_pose", INPUT_QOS)
        self.goal_pub = node.create_publisher(PoseStamped, "goal_pose", INPUT_QOS)
        self.length_pub = node.create_publisher(Float64, "desired_length", INPUT_QOS)
        self.paths: list[Path] = []
        self.trajectories: list[CCCTrajectory] = []
        self.path_sub = node.create_subscription(Path, "path", self.paths.append, OUTPUT_QOS)
        node.create_subscription(CCCTrajectory, "trajectory", self.trajectories.append, OUTPUT_QOS)
        self.service_name = self.client.service_name
        self.path_topic = self.path_sub.topic_name

    def _spin_until(self, done: Any, deadline: float, what: str) -> None:
        while not done():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise NoNodeError(what)
            rclpy.spin_once(self.node, timeout_sec=min(0.05, remaining))

    def ask(self, request: ComputePath.Request, deadline: float) -> ComputePath.Response:
        """The node's ``compute_path`` answer (plans without publishing anything)."""
        self._spin_until(self.client.service_is_ready, deadline, f"service {self.service_name} is not available")
        future = self.client.call_async(request)
        self._spin_until(future.done, deadline, f"service {self.service_name} did not answer")
        return future.result()

    def publish(self, request: ComputePath.Request, deadline: float) -> None:
        """Publish start, goal and length once each publisher is matched by the node's subscription."""
        for pub in (self.start_pub, self.goal_pub, self.length_pub):
            self._spin_until(lambda p=pub: p.get_subscription_count() > 0, deadline,
                             f"nobody subscribes to {pub.topic_name} (for a node with remapped topics, give this "
                             "command the same remaps: --ros-args -r goal_pose:=...)")
        self.start_pub.publish(request.start)
        self.goal_pub.publish(request.goal)
        self.length_pub.publish(Float64(data=request.desired_length))

    def published_plan(self, expected: CCCTrajectory, deadline: float) -> tuple[CCCTrajectory, Path]:
        """The published trajectory equal to ``expected`` and the Path published with it (same stamp)."""
        found: list[tuple[CCCTrajectory, Path]] = []

        def match() -> bool:
            for traj in self.trajectories:
                if same_plan(traj, expected):
                    for path in self.paths:
                        if path.header.stamp == traj.header.stamp and path.poses:
                            found.append((traj, path))
                            return True
            return False

        self._spin_until(match, deadline, f"no matching plan was published on {self.path_topic}")
        return found[0]


def plan_to_dict(traj: CCCTrajectory, path: Path, path_topic: str) -> dict[str, Any]:
    """The plan as JSON-ready data (metres, radians; ``r2`` = inf / ``k`` = NaN become ``null``)."""

    def num(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    return {
        "ok": True,
        "topic": path_topic,
        "frame": path.header.frame_id,
        "word": traj.word,
        "length": traj.length,
        "desired_length": traj.desired_length,
        "r_min": traj.r_min,
        "r1": num(traj.r1), "r2": num(traj.r2), "r3": num(traj.r3), "k": num(traj.k),
        "segments": [
            {
                "signed_radius": s.signed_radius,
                "start": [s.start_x, s.start_y, s.start_heading],
                "end": [s.end_x, s.end_y, s.end_heading],
                "angle": s.angle,
                "length": s.length,
            }
            for s in traj.segments
        ],
        "changeover_points": [[p.x, p.y] for p in traj.changeover_points],
        "poses": [[p.pose.position.x, p.pose.position.y, convert.yaw_from_quaternion(p.pose.orientation, "pose")]
                  for p in path.poses],
    }


def _number_text(value: float | None, missing: str, unit: str) -> str:
    """A number of :func:`plan_to_dict`'s result as text with its unit; ``missing`` for ``None`` (not finite)."""
    return missing if value is None else f"{value:.6g}{unit}"


def _pose_text(pose: Sequence[float]) -> str:
    return f"({pose[0]:.6g}, {pose[1]:.6g}, {math.degrees(pose[2]):.6g} deg)"


def plan_text(plan: dict[str, Any], start: Sequence[float], goal: Sequence[float]) -> str:
    """Human-readable summary of :func:`plan_to_dict`'s result, with a table of evenly spaced poses."""
    radii = ", ".join(f"r{i} = {_number_text(plan[f'r{i}'], 'inf (straight)', ' m')}" for i in (1, 2, 3))
    changeovers = ", ".join(f"({x:.6g}, {y:.6g})" for x, y in plan["changeover_points"]) or "none"
    poses = plan["poses"]
    arc = [0.0]
    for (x0, y0, _), (x1, y1, _) in zip(poses, poses[1:]):
        arc.append(arc[-1] + math.hypot(x1 - x0, y1 - y0))
    rows = sorted({round(i * (len(poses) - 1) / (TABLE_ROWS - 1)) for i in range(TABLE_ROWS)})
    lines = [
        f"planned {plan['word']} of length {plan['length']:.9g} m (desired {plan['desired_length']:.9g} m, "
        f"r_min {plan['r_min']:.6g} m) from {_pose_text(start)} to {_pose_text(goal)} in frame {plan['frame']!r}",
        f"  radii: {radii}; k = {_number_text(plan['k'], 'n/a (degenerate family)', ' rad')}",
        f"  changeover points [m]: {changeovers}",
        f"  {plan['topic']}: nav_msgs/Path with {len(poses)} poses; {len(rows)} of them:",
        f"    {'pose':>5} {'s [m]':>9} {'x [m]':>10} {'y [m]':>10} {'yaw [deg]':>10}",
    ]
    lines += [f"    {i:>5} {arc[i]:>9.4f} {poses[i][0]:>10.4f} {poses[i][1]:>10.4f} {math.degrees(poses[i][2]):>10.3f}"
              for i in rows]
    return "\n".join(lines)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="ccc-feed",
        description="Send a running ccc_planner_node a start, a goal and a desired length (default: the "
        "paper's Example 1) and print the nav_msgs/Path it publishes.",
    )
    parser.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "TH"), default=EXAMPLE1_START,
                        help="start pose: metres, metres, heading in radians (default: Example 1's A)")
    parser.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "TH"), default=EXAMPLE1_GOAL,
                        help="goal pose (default: the origin)")
    parser.add_argument("--length", type=float, default=EXAMPLE1_LENGTH,
                        help=f"desired path length in metres (default: {EXAMPLE1_LENGTH})")
    parser.add_argument("--frame", default="map", help="frame_id of start and goal (default: map)")
    parser.add_argument("--namespace", default="", help="namespace the node runs in (default: the root)")
    parser.add_argument("--timeout", type=float, default=30.0,
                        help="seconds to wait for the node and its answer (default: 30)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error(f"--timeout must be a positive number of seconds, got {args.timeout}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ccc-feed``; returns the exit code (see the module docstring)."""
    all_args = list(sys.argv if argv is None else ["ccc-feed", *argv])
    args = parse_args(remove_ros_args(all_args)[1:])
    request = ComputePath.Request(
        start=pose_stamped(args.start, args.frame), goal=pose_stamped(args.goal, args.frame),
        desired_length=args.length,
    )
    rclpy.init(args=all_args)
    node = None
    try:
        node = rclpy.create_node("ccc_feed", namespace=absolute_namespace(args.namespace))
        feeder = Feeder(node)
        deadline = time.monotonic() + args.timeout
        answer = feeder.ask(request, deadline)
        if answer.error_code != ComputePath.Response.NONE:
            return _refused(answer, args.json)
        feeder.publish(request, deadline)
        traj, path = feeder.published_plan(answer.trajectory, deadline)
        plan = plan_to_dict(traj, path, feeder.path_topic)
        print(json.dumps(plan, allow_nan=False) if args.json else plan_text(plan, args.start, args.goal), flush=True)
        return EXIT_OK
    except NoNodeError as exc:
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        print(f"ccc-feed: {exc} within {args.timeout:g} s: is the node running (`make run` in another shell) "
              f"in namespace {node.get_namespace()!r} and ROS_DOMAIN_ID={domain}?", file=sys.stderr)
        return EXIT_NO_NODE
    except (KeyboardInterrupt, ExternalShutdownException):  # SIGINT: rclpy's handler shuts the context down
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed early (`| head`): silent, as ccc-plan
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    finally:
        if node is not None:
            node.destroy_node()
        try_shutdown_quietly()


def _refused(answer: ComputePath.Response, as_json: bool) -> int:
    """Print the node's refusal; the exit code follows its error code."""
    code = {
        ComputePath.Response.INVALID_INPUT: EXIT_INVALID,
        ComputePath.Response.FRAME_MISMATCH: EXIT_INVALID,
        ComputePath.Response.INFEASIBLE_LENGTH: EXIT_UNREACHABLE,
    }.get(answer.error_code, EXIT_FAILURE)
    reachable = [[r.lower, r.upper if math.isfinite(r.upper) else None] for r in answer.reachable]
    if as_json:
        print(json.dumps({"ok": False, "error_code": answer.error_code, "message": answer.error_msg,
                          "reachable": reachable}, allow_nan=False), flush=True)
    else:
        print(f"ccc-feed: the node refused: {answer.error_msg}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
