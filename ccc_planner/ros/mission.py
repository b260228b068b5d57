"""``ccc-mission`` (``make demo-mission``): drive a vehicle to a goal pose by a deadline through a running planner's
``~/arrive`` action; record the mission, print its summary and optionally plot it.

It starts nothing itself: a ``ccc_planner_node`` with ``start_source:=odometry`` and a vehicle publishing ``odom``
(e.g. ``ccc_vehicle_sim``) must be running. As an rclpy client it

1. waits for the action server ``<planner>/arrive``, a clock (under ``use_sim_time``: the first ``/clock``, and
   ``/clock`` subscribed by a second node: the planner) and odometry (received here, and ``odom`` subscribed by a
   second node);
2. sends an Arrive goal: the goal pose and the deadline now + ``--time-to-arrive`` s (an absolute time of its own
   clock, or with ``--relative`` the duration, counted by the node from when it accepts the goal);
3. records every odometry message (``odom``, best effort), every Path and CCCTrajectory (each replan) and every
   feedback message until the result arrives;
4. prints one summary (arrival error, position and heading error, replans, predicted lateness; ``--json``: one
   JSON object) and with ``--plot FILE`` writes a PNG: the planned paths, the driven track, and the time to go.

Exit codes (as ``ccc-plan`` / ``ccc-feed``): 0 arrived within ``--time-tolerance`` s of the deadline; 2 the goal
was refused as invalid (or argparse usage); 3 not on time: the node reports DEADLINE_MISSED or INFEASIBLE_LENGTH,
or the arrival error exceeds ``--time-tolerance``; 4 any other failure (goal rejected, canceled, preempted,
UNKNOWN); 1 no action server, no clock, or no progress (no odometry and no feedback) within ``--timeout`` s of
wall time, no result a minute of ROS time after the deadline, or the node reports NO_ODOMETRY; 130 interrupted
(the goal is canceled first).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration
from ccc_planner_msgs.action import Arrive
from ccc_planner_msgs.msg import CCCTrajectory
from nav_msgs.msg import Odometry, Path
from rclpy.action import ActionClient
from rclpy.exceptions import NameValidationException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rclpy.validate_full_topic_name import validate_full_topic_name

from ccc_planner.cli import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK, EXIT_UNREACHABLE
from ccc_planner.errors import InvalidInputError
from ccc_planner.geometry import Pose, wrap_to_pi
from ccc_planner.ros import convert
from ccc_planner.ros.feed import EXIT_NO_NODE, OUTPUT_QOS, NoNodeError, absolute_namespace, pose_stamped
from ccc_planner.ros.planning import stamp_ns, time_msg
from ccc_planner.ros.runtime import try_shutdown_quietly
from ccc_planner.tracking import NS_PER_S

#: The planner node's name (its action is ``<namespace>/ccc_planner/arrive``).
PLANNER_NODE = "ccc_planner"
#: Odometry: best effort (matches reliable and sensor-data publishers), deep enough for a 1 kHz burst.
ODOM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
#: Wall seconds to let latched outputs of an earlier mission arrive before the goal is sent (they are not recorded).
LATCHED_SETTLE = 0.3
#: Wall seconds of one executor wait while the mission runs.
SPIN_STEP = 0.02
#: Seconds of ROS time after the deadline to wait for the result (the node's grace time is shorter).
RESULT_WAIT = 60.0
#: Wall seconds to wait for a cancel's answer on Ctrl-C.
CANCEL_WAIT = 2.0
#: The result's error codes by number (Arrive.action).
ERROR_NAMES = {getattr(Arrive.Result, name): name for name in (
    "NONE", "UNKNOWN", "INVALID_INPUT", "FRAME_MISMATCH", "INFEASIBLE_LENGTH", "NO_ODOMETRY", "DEADLINE_MISSED",
    "CANCELED", "PREEMPTED")}
#: The exit code for each error code (NONE: decided by the arrival error; unlisted codes: EXIT_FAILURE).
EXIT_CODES = {
    Arrive.Result.INVALID_INPUT: EXIT_INVALID,
    Arrive.Result.FRAME_MISMATCH: EXIT_INVALID,
    Arrive.Result.INFEASIBLE_LENGTH: EXIT_UNREACHABLE,
    Arrive.Result.DEADLINE_MISSED: EXIT_UNREACHABLE,
    Arrive.Result.NO_ODOMETRY: EXIT_NO_NODE,
}


def duration_msg(seconds: float) -> Duration:
    """Seconds (>= 0) as builtin_interfaces/Duration."""
    ns = round(seconds * NS_PER_S)
    return Duration(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


@dataclass(frozen=True)
class OdometrySample:
    """One odometry message: its stamp (ns), planar pose (m, rad) and forward speed (m/s)."""

    stamp_ns: int
    pose: Pose
    speed: float


@dataclass(frozen=True)
class FeedbackSample:
    """One feedback message and when it was received (ns of this client's clock)."""

    received_ns: int
    remaining_length: float  # m
    predicted_arrival_ns: int
    predicted_lateness: float  # s, + late
    replans: int


@dataclass
class MissionRecord:
    """Everything a mission produced. ``deadline_ns`` is ``None`` only for a relative goal the node never
    answered with a time (no feedback, no arrival)."""

    goal: Pose
    frame: str
    time_to_arrive: float  # s
    sent_ns: int  # this client's clock when the goal was sent
    deadline_ns: int | None
    odometry: list[OdometrySample] = field(default_factory=list)
    paths: list[Path] = field(default_factory=list)  # every non-empty Path after the goal was sent
    trajectories: list[CCCTrajectory] = field(default_factory=list)
    feedback: list[FeedbackSample] = field(default_factory=list)
    accepted: bool = False
    status: int = GoalStatus.STATUS_UNKNOWN
    result: Any = None  # Arrive.Result

    @property
    def arrival_ns(self) -> int | None:
        """When the node says the vehicle arrived (ns); ``None`` if it never did."""
        if self.result is None or stamp_ns(self.result.arrival_time) == 0:
            return None
        return stamp_ns(self.result.arrival_time)


class NoProgressError(RuntimeError):
    """Neither odometry nor feedback arrived for the wall-time limit while the mission ran."""


class MissionClient:
    """The client side of one or more missions: the action client and the recording subscriptions of ``node``,
    spun by an executor of its own (``node`` must not be spun elsewhere). Topic and action names are relative,
    resolved in ``node``'s namespace, so the planner's remaps apply to it too."""

    def __init__(self, node: Node, planner_name: str = PLANNER_NODE) -> None:
        self.node = node
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.action_name = f"{planner_name}/arrive"
        self.action = ActionClient(node, Arrive, self.action_name)
        self._record: MissionRecord | None = None
        self._recording = False
        self._last_input = time.monotonic()
        self.odometry_seen = False
        self.odom_sub = node.create_subscription(Odometry, "odom", self._on_odometry, ODOM_QOS)
        # serialized: a Path of hundreds of poses takes ~0.1 s to deserialize in Python, done after the mission
        self.path_sub = node.create_subscription(Path, "path", self._on_path, OUTPUT_QOS, raw=True)
        self._raw_paths: list[bytes] = []
        self.trajectory_sub = node.create_subscription(CCCTrajectory, "trajectory", self._on_trajectory, OUTPUT_QOS)

    def close(self) -> None:
        """Destroy the action client and stop the executor (the node stays for its owner to destroy)."""
        self.action.destroy()
        self.executor.remove_node(self.node)
        self.executor.shutdown(timeout_sec=1.0)

    # ------------------------------------------------------------------ recording

    def _on_odometry(self, msg: Odometry) -> None:
        self._last_input = time.monotonic()
        self.odometry_seen = True
        if self._recording and self._record is not None:
            try:
                pose = convert.pose_from_msg(msg.pose.pose, "odom.pose.pose")
            except InvalidInputError:  # not a planar pose: the planner refuses it too; not recorded
                return
            self._record.odometry.append(OdometrySample(stamp_ns(msg.header.stamp), pose, msg.twist.twist.linear.x))

    def _on_path(self, raw: bytes) -> None:
        if self._recording:
            self._raw_paths.append(raw)

    def _on_trajectory(self, msg: CCCTrajectory) -> None:
        if self._recording and self._record is not None and msg.segments:
            self._record.trajectories.append(msg)

    def _on_feedback(self, msg: Any) -> None:
        self._last_input = time.monotonic()
        fb = msg.feedback
        if self._record is not None:
            self._record.feedback.append(FeedbackSample(self.now_ns(), fb.remaining_length,
                                                        stamp_ns(fb.predicted_arrival_time), fb.predicted_lateness,
                                                        fb.replans))

    # ------------------------------------------------------------------ running

    def now_ns(self) -> int:
        """This client's ROS time (sim time under ``use_sim_time``), ns."""
        return self.node.get_clock().now().nanoseconds

    def spin_until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``done()``; NoNodeError naming ``what`` after ``timeout`` wall seconds."""
        deadline = time.monotonic() + timeout
        while not done():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise NoNodeError(what)
            self.executor.spin_once(timeout_sec=min(SPIN_STEP, remaining))

    def run(self, goal: Pose, frame: str, time_to_arrive: float, *, objective: str = "", relative: bool = False,
            timeout: float = 30.0) -> MissionRecord:
        """One mission: send the goal, record until the result arrives; returns the record.

        Args:
            goal: goal pose (m, m, rad) in ``frame``.
            time_to_arrive: s from now to the deadline (> 0).
            objective: the first plan's objective ("" = the node's parameter).
            relative: send the deadline as a duration (the node counts it from acceptance) instead of as an
                absolute time of this client's clock.
            timeout: wall seconds for the server, the clock and the goal's acceptance, and the longest time
                without odometry and feedback while the mission runs.

        Raises:
            NoNodeError: no action server, clock or odometry in time, or no answer to the goal. NoProgressError:
            no odometry and no feedback in time,
            or no result ``RESULT_WAIT`` s after the deadline (the goal is canceled first). KeyboardInterrupt: the
            goal is canceled first.
        """
        self.spin_until(self.action.server_is_ready, timeout, f"action server {self.action_name} is not available")
        self.spin_until(lambda: self.now_ns() > 0, timeout, "no clock (under use_sim_time: no /clock)")
        if self.node.get_parameter("use_sim_time").value:  # the planner's clock too (a relative deadline needs it)
            clock = self.node.resolve_topic_name("/clock")
            self.spin_until(lambda: self.node.count_subscribers(clock) >= 2, timeout,
                            f"nobody else subscribes to {clock} (the planner needs use_sim_time:=true too)")
        odom = self.odom_sub.topic_name
        # the vehicle's odometry, here and (by the graph) at the planner, which ends a goal without it
        self.spin_until(lambda: self.odometry_seen and self.node.count_subscribers(odom) >= 2, timeout,
                        f"no odometry on {odom} received here and at a second subscriber (the planner)")
        settle = time.monotonic() + LATCHED_SETTLE  # the last mission's latched path is not this one's
        while time.monotonic() < settle:
            self.executor.spin_once(timeout_sec=SPIN_STEP)
        now = self.now_ns()
        deadline_ns = None if relative else now + round(time_to_arrive * NS_PER_S)
        if deadline_ns is not None:
            convert.checked_stamp_ns(deadline_ns, "--time-to-arrive", time_to_arrive,
                                     "the deadline (now + time to arrive)", f"now is {now / 1e9:.9g} s")
        request = Arrive.Goal(goal=pose_stamped(goal, frame), objective=objective)
        if relative:
            request.time_to_arrive = duration_msg(time_to_arrive)
        else:
            request.deadline = time_msg(deadline_ns)
        record = MissionRecord(Pose(*goal), frame, time_to_arrive, now, deadline_ns)
        give_up_ns = now + round((time_to_arrive + RESULT_WAIT) * NS_PER_S)
        self._record, self._recording = record, True
        self._raw_paths = []
        handle = None
        try:
            sent = self.action.send_goal_async(request, feedback_callback=self._on_feedback)
            self.spin_until(sent.done, timeout, "the action server did not answer the goal")
            handle = sent.result()
            record.accepted = bool(handle.accepted)
            if not record.accepted:
                handle = None  # nothing to cancel
                return record
            result = handle.get_result_async()
            self._last_input = time.monotonic()
            while not result.done():
                if time.monotonic() - self._last_input > timeout:
                    raise NoProgressError(f"no odometry and no feedback for {timeout:g} s")
                if self.now_ns() > give_up_ns:
                    raise NoProgressError(f"no result {RESULT_WAIT:g} s of ROS time after the deadline")
                self.executor.spin_once(timeout_sec=SPIN_STEP)
            record.status, record.result = result.result().status, result.result().result
            handle = None
            self.spin_for(LATCHED_SETTLE)  # the odometry of the last moments (the vehicle stands at the goal)
        finally:
            if handle is not None:  # interrupted or no progress: do not leave the node driving the vehicle
                self._cancel(handle)
            self._recording = False
            paths = (deserialize_message(raw, Path) for raw in self._raw_paths)
            record.paths = [p for p in paths if p.poses]  # an empty Path: the plan cleared (a cancel)
        if record.deadline_ns is None:
            record.deadline_ns = inferred_deadline_ns(record)
        return record

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while (remaining := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(SPIN_STEP, remaining))

    def _cancel(self, handle: Any) -> None:
        future = handle.cancel_goal_async()
        end = time.monotonic() + CANCEL_WAIT
        while not future.done() and time.monotonic() < end and self.node.context.ok():
            self.executor.spin_once(timeout_sec=SPIN_STEP)


def inferred_deadline_ns(record: MissionRecord) -> int | None:
    """The deadline the node used for a relative goal: from the result (arrival - error) or the first feedback
    (predicted arrival - predicted lateness); ``None`` without either."""
    arrival = record.arrival_ns
    if arrival is not None and math.isfinite(record.result.arrival_error):
        return arrival - round(record.result.arrival_error * NS_PER_S)
    if record.feedback:
        fb = record.feedback[0]
        return fb.predicted_arrival_ns - round(fb.predicted_lateness * NS_PER_S)
    return None


# --------------------------------------------------------------------------- summary


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def feedback_before_arrival(record: MissionRecord) -> list[FeedbackSample]:
    """The feedback received before the arrival (all of it if the vehicle never arrived): what was predicted."""
    arrival = record.arrival_ns
    return [fb for fb in record.feedback if arrival is None or fb.received_ns <= arrival]


def summary(record: MissionRecord) -> dict[str, Any]:
    """The mission as JSON-ready data: times in s of ROS time, lengths in m, angles in rad (``None`` = unknown);
    the predicted lateness (last, largest) of the feedback before the arrival."""
    res = record.result
    out: dict[str, Any] = {
        "goal": list(record.goal), "frame": record.frame, "time_to_arrive": record.time_to_arrive,
        "sent_time": record.sent_ns / NS_PER_S,
        "deadline": None if record.deadline_ns is None else record.deadline_ns / NS_PER_S,
        "accepted": record.accepted, "status": record.status,
        "paths": len(record.paths), "trajectories": len(record.trajectories),
        "feedback_messages": len(record.feedback), "odometry_messages": len(record.odometry),
    }
    if res is not None:
        arrival = record.arrival_ns
        out.update({
            "error_code": res.error_code, "error": ERROR_NAMES.get(res.error_code, str(res.error_code)),
            "message": res.error_msg,
            "arrival_time": None if arrival is None else arrival / NS_PER_S,
            "arrival_error": _finite_or_none(res.arrival_error),
            "position_error": _finite_or_none(res.position_error),
            "heading_error": _finite_or_none(res.heading_error),
            "replans": res.replans,
        })
    predictions = feedback_before_arrival(record)
    if predictions:
        largest = max(predictions, key=lambda fb: abs(fb.predicted_lateness))
        out["predicted_lateness_last"] = _finite_or_none(predictions[-1].predicted_lateness)
        out["predicted_lateness_largest"] = _finite_or_none(largest.predicted_lateness)
    if record.odometry:
        last = record.odometry[-1].pose
        out["final_pose"] = list(last)
        out["final_position_error"] = math.dist(last[:2], record.goal[:2])
        out["final_heading_error"] = abs(wrap_to_pi(last.theta - record.goal.theta))
    return out


def exit_code(record: MissionRecord, time_tolerance: float) -> int:
    """The exit code of a finished mission (see the module docstring)."""
    res = record.result
    if not record.accepted or res is None:
        return EXIT_FAILURE
    if res.error_code != Arrive.Result.NONE:
        return EXIT_CODES.get(res.error_code, EXIT_FAILURE)
    if not (math.isfinite(res.arrival_error) and abs(res.arrival_error) <= time_tolerance):
        return EXIT_UNREACHABLE
    return EXIT_OK


def _seconds(value: float | None, unit: str = " s", signed: bool = False) -> str:
    if value is None:
        return "n/a"
    return (f"{value:+.6g}" if signed else f"{value:.6g}") + unit


def summary_text(info: dict[str, Any], plot: FsPath | None = None) -> str:
    """Human-readable lines of :func:`summary`'s result."""
    gx, gy, gth = info["goal"]
    lines = [f"mission to ({gx:.6g}, {gy:.6g}, {math.degrees(gth):.6g} deg) in frame {info['frame']!r}: deadline "
             f"t = {_seconds(info['deadline'])} ({info['time_to_arrive']:g} s after the goal was sent at "
             f"t = {info['sent_time']:.6g} s)"]
    if not info["accepted"]:
        lines.append("  the action server rejected the goal")
    elif "error_code" not in info:
        lines.append("  no result")
    else:
        if info["arrival_time"] is None:
            lines.append("  did not arrive")
        else:
            error = info["arrival_error"]
            word = "late" if error > 0 else "early" if error < 0 else "on time"
            lines.append(f"  arrived at t = {info['arrival_time']:.6g} s: arrival error {_seconds(error, signed=True)}"
                         f" ({word})")
        lines.append(f"  position error {_seconds(info['position_error'], ' m')}, heading error "
                     f"{_seconds(info['heading_error'], ' rad')}; {info['replans']} replans ({info['paths']} paths)")
        lines.append(f"  result: {info['error']}" + (f" ({info['message']})" if info["message"] else ""))
    if "predicted_lateness_last" in info:
        lines.append(f"  predicted lateness: last {_seconds(info['predicted_lateness_last'], signed=True)}, largest "
                     f"{_seconds(info['predicted_lateness_largest'], signed=True)} "
                     f"({info['feedback_messages']} feedback messages)")
    if plot is not None:
        lines.append(f"  plot: {plot}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- plot


def path_xy(msg: Path) -> tuple[list[float], list[float]]:
    """x and y (m) of a Path's poses."""
    return [p.pose.position.x for p in msg.poses], [p.pose.position.y for p in msg.poses]


def stopped_intervals(odometry: Sequence[OdometrySample]) -> list[tuple[int, int]]:
    """``[first, last]`` stamps (ns) of each run of odometry with zero speed between the first and the last
    moving one (a stall, or waiting for a path's schedule)."""
    moving = [i for i, o in enumerate(odometry) if o.speed != 0.0]
    runs: list[tuple[int, int]] = []
    if not moving:
        return runs
    first = None
    for o in odometry[moving[0]:moving[-1] + 1]:
        if o.speed == 0.0 and first is None:
            first = o.stamp_ns
        elif o.speed != 0.0 and first is not None:
            runs.append((first, o.stamp_ns))
            first = None
    return runs


def plot_mission(record: MissionRecord, out: str | os.PathLike) -> FsPath:
    """PNG of a mission: left, every planned Path (each replan) and the driven track in the plane; right, over
    ROS time (s after the goal was sent), the time to the deadline and the predicted time to go (feedback:
    predicted arrival - now), and below the predicted lateness (their difference) with the actual arrival
    error. Returns the file path."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib import colormaps

    from ccc_planner.plotting import draw_pose

    fig, axes = plt.subplot_mosaic([["plane", "togo"], ["plane", "late"]], figsize=(13, 6), layout="constrained",
                                   width_ratios=[1.2, 1.0])
    plane, togo, late = axes["plane"], axes["togo"], axes["late"]
    t0 = record.sent_ns

    def since(ns: int) -> float:
        return (ns - t0) / NS_PER_S

    colors = colormaps["viridis"]
    n = len(record.paths)
    for i, msg in enumerate(record.paths):
        xs, ys = path_xy(msg)
        label = "first plan" if i == 0 else (f"replans 1-{n - 1} (dark to light)" if i == n - 1 else None)
        plane.plot(xs, ys, color=colors(i / max(1, n - 1)), lw=1.0, alpha=0.75, label=label, zorder=2)
    size = 0.08 * max(1.0, math.dist(record.odometry[0].pose[:2], record.goal[:2])) if record.odometry else 1.0
    if record.odometry:
        plane.plot([o.pose.x for o in record.odometry], [o.pose.y for o in record.odometry], "k--", lw=1.6,
                   label="driven (odometry)", zorder=3)
        draw_pose(plane, record.odometry[0].pose, size, "black", "start")
    draw_pose(plane, record.goal, size, "darkred", "goal")
    plane.set_aspect("equal", adjustable="datalim")
    plane.set_xlabel(f"x (m, frame {record.frame})")
    plane.set_ylabel("y (m)")
    plane.grid(True, alpha=0.3)
    plane.legend(fontsize=8, loc="best")
    plane.set_title(f"{n} path{'s' * (n != 1)} planned ({max(0, n - 1)} replans) and the driven track", fontsize=10)

    if record.deadline_ns is not None:
        end = max([record.deadline_ns] + [o.stamp_ns for o in record.odometry[-1:]])
        ts = [0.0, since(end)]
        togo.plot(ts, [since(record.deadline_ns) - t for t in ts], color="gray", ls="--", label="time to the deadline")
    fb_t = [since(fb.received_ns) for fb in record.feedback]
    if record.feedback:
        togo.plot(fb_t, [(fb.predicted_arrival_ns - fb.received_ns) / NS_PER_S for fb in record.feedback],
                  color="tab:blue", lw=1.5, label="predicted time to go (feedback)")
        late.plot(fb_t, [fb.predicted_lateness for fb in record.feedback], color="tab:blue", lw=1.2, marker=".",
                  ms=3, label="predicted lateness (feedback)")
    for ax in (togo, late):
        for i, msg in enumerate(record.paths[1:]):
            ax.axvline(since(stamp_ns(msg.header.stamp)), color="tab:orange", lw=0.7, alpha=0.5,
                       label="replan" if i == 0 else None)
        for i, (first, last) in enumerate(stopped_intervals(record.odometry)):
            ax.axvspan(since(first), since(last), color="tab:red", alpha=0.15,
                       label="vehicle standing" if i == 0 else None)
    if record.arrival_ns is not None:
        error = record.result.arrival_error
        togo.plot([since(record.arrival_ns)], [0.0], "o", color="darkred", label="arrival")
        late.plot([since(record.arrival_ns)], [error], "o", color="darkred", label=f"arrival error {error:+.3g} s")
    togo.set_ylabel("time to go (s)")
    togo.set_title("time to go", fontsize=10)
    late.set_ylabel("lateness (s, + late)")
    late.set_xlabel("t (s of ROS time after the goal was sent)")
    for ax in (togo, late):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    path = FsPath(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- command line


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="ccc-mission",
        description="Send a running ccc_planner_node (start_source:=odometry) an Arrive goal, record the mission "
        "(odometry, every path, feedback) and print the arrival error. Add --ros-args -p use_sim_time:=true under "
        "sim time.")
    parser.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "TH"), required=True,
                        help="goal pose: metres, metres, heading in radians")
    parser.add_argument("--time-to-arrive", type=float, default=30.0, metavar="T",
                        help="deadline = now + T seconds of ROS time (default: 30)")
    parser.add_argument("--relative", action="store_true",
                        help="send T as a duration (the node counts it from acceptance), not an absolute deadline")
    parser.add_argument("--objective", default="", help="objective of the first plan (default: the node's)")
    parser.add_argument("--frame", default="map", help="frame_id of the goal (default: map)")
    parser.add_argument("--namespace", default="", help="namespace the planner and the vehicle run in")
    parser.add_argument("--planner", default=PLANNER_NODE, help=f"the planner node's name (default: {PLANNER_NODE})")
    parser.add_argument("--time-tolerance", type=float, default=0.05,
                        help="exit 3 if the arrival error exceeds this many seconds (default: 0.05)")
    parser.add_argument("--timeout", type=float, default=30.0,
                        help="wall seconds to wait for the server, and the longest time without odometry and "
                        "feedback (default: 30)")
    parser.add_argument("--plot", type=FsPath, default=None, metavar="FILE", help="write a PNG of the mission")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    args = parser.parse_args(argv)
    for name in ("time_to_arrive", "timeout", "time_tolerance"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            parser.error(f"--{name.replace('_', '-')} must be a positive number of seconds, got {value}")
    if not convert.fits_time_msg(args.time_to_arrive * NS_PER_S):
        parser.error(f"--time-to-arrive must be {convert.TIME_MSG_RANGE} (builtin_interfaces/Duration), got "
                     f"{args.time_to_arrive}")
    if not all(math.isfinite(v) for v in args.goal):
        parser.error(f"--goal must be three finite numbers, got {args.goal}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ccc-mission``; returns the exit code (see the module docstring)."""
    all_args = list(sys.argv if argv is None else ["ccc-mission", *argv])
    args = parse_args(remove_ros_args(all_args)[1:])
    # Ctrl-C raises KeyboardInterrupt here instead of shutting the context down, so the goal can be canceled
    rclpy.init(args=all_args, signal_handler_options=SignalHandlerOptions.NO)
    node = client = None
    try:
        node = rclpy.create_node("ccc_mission", namespace=absolute_namespace(args.namespace))
        try:  # (checked first: rcl warns about a half-made ActionClient of a bad name)
            validate_full_topic_name(expand_topic_name(f"{args.planner}/arrive", node.get_name(),
                                                       node.get_namespace()))
        except (ValueError, NameValidationException) as exc:
            raise InvalidInputError("--planner", args.planner, f"is not a valid node name: {exc}") from None
        client = MissionClient(node, args.planner)
        record = client.run(Pose(*args.goal), args.frame, args.time_to_arrive, objective=args.objective,
                            relative=args.relative, timeout=args.timeout)
        plot = plot_mission(record, args.plot) if args.plot is not None else None
        info = summary(record)
        code = exit_code(record, args.time_tolerance)
        info["exit_code"] = code
        print(json.dumps(info, allow_nan=False) if args.json else summary_text(info, plot), flush=True)
        return code
    except (NoNodeError, NoProgressError) as exc:
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        within = f" within {args.timeout:g} s" if isinstance(exc, NoNodeError) else ""
        print(f"ccc-mission: {exc}{within}: are ccc_planner_node (start_source:=odometry) and the vehicle running "
              f"in namespace {node.get_namespace()!r} with ROS_DOMAIN_ID={domain} (and all with use_sim_time:=true "
              "under sim time)?", file=sys.stderr)
        return EXIT_NO_NODE
    except InvalidInputError as exc:
        print(f"ccc-mission: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except (KeyboardInterrupt, ExternalShutdownException):
        return EXIT_INTERRUPTED
    finally:
        if client is not None:
            client.close()
        if node is not None:
            node.destroy_node()
        try_shutdown_quietly()


if __name__ == "__main__":
    sys.exit(main())
