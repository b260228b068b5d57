"""Topic-driven planning of the ``ccc_planner`` node: the latest start, goal and target, planned on every change.

Targets (the latest wins): ``desired_length`` (m), ``desired_arrival_time`` (s after the departure) or
``arrival_deadline`` (builtin_interfaces/Time, absolute, node clock). The departure is the start pose's
stamp, or the output stamp (node clock now) if that is 0. The start is the latest ``start_pose`` /
``initialpose`` (``start_source`` ``topic``) or the latest ``odom`` pose (``odometry``).

With ``start_source`` ``odometry`` and an ``arrival_deadline``, the node follows the vehicle: an
:class:`~ccc_planner.ros.following.ArrivalFollower` replans on odometry so that it arrives at the deadline
(until it is at the goal or ``arrival_grace_time`` has passed after the later of the deadline and the arrival
predicted then). Otherwise one plan per
change of the inputs (odometry alone does not replan).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Float64, Header

from ccc_planner.errors import InvalidInputError
from ccc_planner.ros import convert
from ccc_planner.ros.diagnostics import failure_values, plan_report
from ccc_planner.ros.following import ArrivalFollower
from ccc_planner.ros.parameters import Config
from ccc_planner.ros.planning import (
    PLANNING_ERRORS,
    Target,
    checked_time_ns,
    plan_outputs,
    plan_request,
    stamp_ns,
)

if TYPE_CHECKING:
    from ccc_planner.arrival import ArrivalStatus
    from ccc_planner.ros.node import CCCPlannerNode

#: Steady-clock period (s) of the poll for a running clock while a plan waits for /clock.
CLOCK_POLL_PERIOD = 0.05


class TopicPlanner:
    """The topic inputs of a node and the plans made from them (published through ``node.outputs``)."""

    def __init__(self, node: CCCPlannerNode) -> None:
        self._node = node
        self.clock_poll = None
        self.reset()

    def reset(self) -> None:
        """Forget every input (on cleanup) and stop following a deadline."""
        self.start: PoseStamped | None = None
        self.goal: PoseStamped | None = None
        self.target: Target | None = None
        self.follower: ArrivalFollower | None = None
        self._waits_for_odometry = False

    # ----------------------------------------------------------------- inputs

    def on_start(self, msg: PoseStamped) -> None:
        self.start = msg
        if self._node.config.start_source == "topic":
            self.replan()

    def on_initialpose(self, msg: PoseWithCovarianceStamped) -> None:
        self.on_start(PoseStamped(header=msg.header, pose=msg.pose.pose))

    def on_goal(self, msg: PoseStamped) -> None:
        self.goal = msg
        self.replan()

    def on_length(self, msg: Float64) -> None:
        self.target = Target("length", msg.data)
        self.replan()

    def on_arrival_time(self, msg: Float64) -> None:
        self.target = Target("time", msg.data)
        self.replan()

    def on_deadline(self, msg: TimeMsg) -> None:
        """A new deadline; a non-normalised one is refused (logged, reported), the inputs stay as they were."""
        try:
            deadline_ns = checked_time_ns(msg, "arrival_deadline")
        except InvalidInputError as exc:
            text = convert.error_text(exc)
            self._node.get_logger().warning(f"refused: {text}")
            self._node.set_status(DiagnosticStatus.WARN, text, {"last_error": text})
            return
        self.target = Target("deadline", deadline_ns)
        self.replan()

    def on_odometry(self, odom: PoseStamped) -> None:
        """The latest odometry (already stored by the node): starts a plan that waited for it."""
        if self._waits_for_odometry:
            self.replan()

    def departure(self) -> PoseStamped | None:
        """The start pose of the next plan (the latest odometry in ``odometry`` mode)."""
        return self._node.latest_odometry if self._node.config.start_source == "odometry" else self.start

    def inputs_complete(self) -> bool:
        return self.departure() is not None and self.goal is not None and self.target is not None

    # ----------------------------------------------------------------- planning

    def replan(self) -> None:
        """Plan from the latest inputs and publish the plan or the failure (only while the node is active)."""
        node = self._node
        cfg = node.config
        start = self.departure()
        self._waits_for_odometry = start is None and cfg.start_source == "odometry"
        if not node.active:
            return
        if start is None or self.goal is None or self.target is None:
            start_name = "odom" if cfg.start_source == "odometry" else "start_pose"
            missing = [n for n, v in ((start_name, start), ("goal_pose", self.goal),
                                      ("desired_length (or desired_arrival_time, arrival_deadline)", self.target))
                       if v is None]
            node.set_status(DiagnosticStatus.OK, "waiting for " + ", ".join(missing), {})
            return
        stamp = node.output_stamp(start.header.stamp, self.goal.header.stamp)
        if stamp is None:
            self._wait_for_clock()
            return
        self.stop_following()
        try:
            if self.target.kind == "deadline" and cfg.start_source == "odometry":
                self._follow(self.goal, self.target, cfg)
                return
            result = plan_request(start, self.goal, self._timed_target(start, stamp), cfg, cfg.objective)
            outputs = plan_outputs(result, stamp, cfg, serialized=node.path_as_cdr)
        except PLANNING_ERRORS as exc:
            node.get_logger().warning(f"planning failed: {convert.error_text(exc)}")
            self._publish_failure(exc, stamp, cfg)
            return
        except Exception as exc:  # noqa: BLE001 - a bug: logged with its traceback, reported, outputs cleared
            node.guard.errors.report("planning", exc)
            self._publish_failure(exc, stamp, cfg)
            return
        node.outputs.publish_plan(outputs, result.frame)
        message, values = plan_report(result, outputs.coarsened_step)
        node.set_status(DiagnosticStatus.OK, message, values)
        node.get_logger().info(f"{message}: published a Path of {outputs.pose_count} poses in frame {result.frame!r}")

    def _timed_target(self, start: PoseStamped, stamp: TimeMsg) -> Target:
        """The target as a length or an arrival time: a deadline becomes the time from the departure."""
        target = self.target
        assert target is not None
        if target.kind != "deadline":
            return target
        departure_ns = stamp_ns(start.header.stamp) or stamp_ns(stamp)
        seconds = (target.value - departure_ns) / 1e9
        if not seconds > 0.0:
            raise InvalidInputError("arrival_deadline", target.value / 1e9,
                                    f"must be after the departure at {departure_ns / 1e9:.9g} s (the start pose's "
                                    "stamp, or now if that is 0)")
        return Target("time", seconds)

    def _follow(self, goal: PoseStamped, target: Target, cfg: Config) -> None:
        """Follow the vehicle to the goal by the deadline from the latest odometry (odometry mode)."""
        odom = self._node.latest_reading
        assert odom is not None  # the departure in odometry mode
        follower = ArrivalFollower(self._node, goal, int(target.value), cfg.objective, "arrival_deadline")
        self._node.claim_following(self.stop_following)
        follower.on_status = self._on_follow_status
        self.follower = follower
        follower.start(odom)

    def _on_follow_status(self, status: ArrivalStatus) -> None:
        if status.outcome is not None and self.follower is not None:
            self._node.get_logger().info(f"arrival_deadline: {self.follower.outcome_text(status)}")
            self._node.release_following(self.stop_following)
            self.follower = None

    def on_follow_error(self, exc: Exception) -> None:
        """An odometry the follower refused (e.g. another frame): logged and reported, following stops."""
        text = f"arrival_deadline: stopped following: {convert.error_text(exc)}"
        self._node.get_logger().warning(text)
        self._node.set_status(DiagnosticStatus.WARN, text, {"last_error": convert.error_text(exc)})
        self.stop_following()

    def stop_following(self) -> None:
        """Stop replanning for a deadline (a new input, an ``~/arrive`` goal, deactivation)."""
        if self.follower is not None:
            self._node.release_following(self.stop_following)
            self.follower = None

    def _wait_for_clock(self) -> None:
        """Defer topic-driven planning until the clock runs (sim time before the first /clock)."""
        node = self._node
        if self.clock_poll is None:
            self.clock_poll = node.create_timer(CLOCK_POLL_PERIOD, node.guard.guarded(self._poll_clock),
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))
            node.get_logger().info("clock reads 0 and the inputs carry no stamp: waiting for /clock before planning")
        elif self.clock_poll.is_canceled():
            self.clock_poll.reset()

    def _poll_clock(self) -> None:
        if self._node.get_clock().now().nanoseconds > 0 and self.clock_poll is not None:
            self.clock_poll.cancel()
            self.replan()

    def destroy_clock_poll(self) -> None:
        if self.clock_poll is not None:
            self._node.destroy_timer(self.clock_poll)
            self.clock_poll = None

    # ----------------------------------------------------------------- failures

    def _publish_failure(self, exc: Exception, stamp: TimeMsg, cfg: Config) -> None:
        text = convert.error_text(exc)
        reachable = getattr(exc, "reachable", ())
        length = self.requested_length(cfg)
        self._node.set_status(DiagnosticStatus.WARN, text, failure_values(text, reachable, self.target, length))
        if cfg.clear_on_failure:
            header = Header(frame_id=self._failure_frame(cfg), stamp=stamp)
            self._node.outputs.publish_cleared(header, length, cfg.r_min)

    def requested_length(self, cfg: Config) -> float:
        """The desired length in metres of the current target (NaN if none or a deadline; may be invalid)."""
        if self.target is None or self.target.kind == "deadline":
            return math.nan
        value = float(self.target.value)
        return value * cfg.speed if self.target.kind == "time" else value

    def _failure_frame(self, cfg: Config) -> str:
        """Frame for the clearing messages: the last published one, else a valid input frame, else global_frame."""
        if self._node.outputs.last_frame:
            return self._node.outputs.last_frame
        for msg in (self.departure(), self.goal):
            frame = msg.header.frame_id if msg is not None else ""
            if frame and not frame.startswith("/"):
                return frame
        return cfg.global_frame
