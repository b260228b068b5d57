"""Following a vehicle to a goal by a deadline: odometry in, time-stamped Paths out.

An :class:`ArrivalFollower` wraps the ROS-free :class:`ccc_planner.arrival.ArrivalController`: it plans
from the first odometry pose (length = ``speed`` x (deadline - now)), replans on later odometry when
the vehicle leaves the plan's schedule (``replan_*`` parameters), and publishes every plan with its
poses stamped with the times they are due. Its predicted lateness (+ late, - early, seconds) is reported
on ``/diagnostics`` with every plan and logged (the first plan, then at most one replan per
``LOG_PERIOD``). Used by the ``arrival_deadline`` topic in odometry mode and by the ``~/arrive`` action.

Times: integer nanoseconds of the node's clock; an odometry pose is at its header stamp (the node
clock's now if that is 0).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from ccc_planner.arrival import ArrivalController, ArrivalPlan, ArrivalSettings, ArrivalStatus, Outcome
from ccc_planner.errors import InvalidInputError
from ccc_planner.geometry import Pose
from ccc_planner.ros import convert
from ccc_planner.ros.parameters import PARAMETER_OBJECTIVES, Config
from ccc_planner.ros.planning import scheduled_outputs, time_msg

if TYPE_CHECKING:
    from ccc_planner.ros.node import CCCPlannerNode

#: Steady-clock seconds between two replans logged at INFO (WARN when late); the others at DEBUG. A log call
#: costs rclpy a look at the caller's frame and source file, more than a replan at 5 Hz should spend.
LOG_PERIOD = 1.0
#: ``odom``: best effort (matches reliable and sensor-data publishers), volatile, keep the last 10.
ODOMETRY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def odometry_pose(msg: Odometry) -> PoseStamped:
    """The pose of an odometry message, stamped and framed by its header (``child_frame_id`` is ignored)."""
    return PoseStamped(header=msg.header, pose=msg.pose.pose)


@dataclass(frozen=True)
class OdometryReading:
    """An odometry message the node accepted (:class:`ccc_planner.ros.odometry.OdometryIntake`): its stamped pose
    and the vehicle's pose (x m, y m, heading rad) validated from it, once (:func:`convert.pose_from_msg`)."""

    stamped: PoseStamped
    pose: Pose


def arrival_settings(cfg: Config) -> ArrivalSettings:
    """The controller's settings from the node's parameters."""
    return ArrivalSettings(
        r_min=cfg.r_min, speed=cfg.speed, replan_period=cfg.replan_period, replan_distance=cfg.replan_distance,
        replan_time_tolerance=cfg.replan_time_tolerance, goal_tolerance=cfg.goal_tolerance,
        goal_heading_tolerance=cfg.goal_heading_tolerance, grace_time=cfg.arrival_grace_time,
    )


def checked_objective(objective: str) -> str:
    """``objective`` if the first plan of a follower may use it (``nearest`` needs a previous path)."""
    if objective not in PARAMETER_OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(PARAMETER_OBJECTIVES)}")
    return objective


class ArrivalFollower:
    """Follows one goal and deadline (ns, node clock) on the node's odometry; ``name`` prefixes its log lines.

    Raises (constructor, :meth:`start`, :meth:`update`): InvalidInputError (a bad goal, objective, odometry
    pose or setting), FrameMismatchError (the goal or the odometry in another frame).
    """

    def __init__(self, node: CCCPlannerNode, goal: PoseStamped, deadline_ns: int, objective: str, name: str) -> None:
        cfg = node.config
        frame = convert.validate_frame_id(goal.header.frame_id, "goal.header.frame_id")
        if cfg.global_frame and frame != cfg.global_frame:
            raise convert.FrameMismatchError("goal.header.frame_id", frame,
                                             f"inputs must be in global_frame {cfg.global_frame!r}")
        self.goal = convert.pose_from_msg(goal.pose, "goal.pose")
        self.controller = ArrivalController(self.goal, deadline_ns, arrival_settings(cfg), checked_objective(objective))
        self._node, self.frame, self.deadline_ns, self.name = node, frame, deadline_ns, name
        self.on_status: Callable[[ArrivalStatus], None] | None = None
        self.last_status: ArrivalStatus | None = None
        self._logged = -math.inf  # steady-clock s of the last plan logged at INFO / WARN

    def vehicle_pose(self, odom: OdometryReading) -> Pose:
        """The vehicle's pose of an accepted odometry (its frame must be the goal's)."""
        frame = odom.stamped.header.frame_id
        if frame != self.frame:
            raise convert.FrameMismatchError("odom.header.frame_id", frame,
                                             f"the goal is in frame {self.frame!r}; transforming is not supported")
        return odom.pose

    def start(self, odom: OdometryReading) -> ArrivalPlan:
        """The first plan, from the odometry ``odom``; published."""
        plan = self.controller.start(self.vehicle_pose(odom), self._node.time_of(odom.stamped))
        self._publish(plan, odom.stamped)
        return plan

    def update(self, odom: OdometryReading) -> ArrivalStatus:
        """Compare the vehicle with the plan; a replan is published. Tells ``on_status``."""
        status = self.controller.update(self.vehicle_pose(odom), self._node.time_of(odom.stamped))
        if status.plan is not None:
            self._publish(status.plan, odom.stamped)
        self.last_status = status
        if status.outcome is not None:
            level = DiagnosticStatus.OK if status.outcome is Outcome.ARRIVED else DiagnosticStatus.WARN
            self._node.set_status(level, f"{self.name}: {self.outcome_text(status)}", {})
        if self.on_status is not None:
            self.on_status(status)
        return status

    def clear(self, odom_stamp_ns: int) -> None:
        """Publish "no plan" (a cancel): the vehicle stops following the last Path."""
        stamp = self._node.output_stamp(time_msg(odom_stamp_ns))
        if stamp is not None:
            cfg = self._node.config
            self._node.outputs.publish_cleared(Header(frame_id=self.frame, stamp=stamp), float("nan"), cfg.r_min)

    def outcome_text(self, status: ArrivalStatus) -> str:
        """One line on how it ended (arrival time and error, or time-out, and the remaining errors)."""
        errors = (f"position error {status.position_error:.3g} m, heading error {status.heading_error:.3g} rad, "
                  f"{status.replans} replans")
        if status.outcome is Outcome.ARRIVED and status.arrival_ns is not None:
            return (f"arrived at {status.arrival_ns / 1e9:.9g} s ({status.arrival_lateness:+.4f} s against the "
                    f"deadline), {errors}")
        return f"no arrival by the deadline {self.deadline_ns / 1e9:.9g} s plus the grace time; {errors}"

    def _publish(self, plan: ArrivalPlan, odom: PoseStamped) -> None:
        node = self._node
        cfg = node.config
        # stamped with its start (the odometry's time): one stamp per plan, even two plans in one clock tick
        stamp = time_msg(plan.start_ns) if plan.start_ns > 0 else node.output_stamp(odom.header.stamp)
        if stamp is None:  # a clock at 0 and an odometry without stamp: nothing to stamp the plan with
            raise InvalidInputError("odom.header.stamp", 0, "is 0 while the node's clock reads 0 (no /clock)")
        outputs = scheduled_outputs(plan, self.frame, stamp, cfg, node.path_as_cdr)
        node.outputs.publish_plan(outputs, self.frame)
        traj = plan.path
        kind = "replanned" if plan.is_replan else "planned"
        message = (f"{self.name}: {kind} {traj.word} of {traj.length:.6g} m (desired {plan.desired_length:.6g} m), "
                   f"predicted lateness {plan.lateness:+.4f} s")
        late = abs(plan.lateness) > cfg.replan_time_tolerance
        values = {"word": traj.word, "length": repr(float(traj.length)),
                  "desired_length": repr(float(plan.desired_length)), "deadline": repr(self.deadline_ns / 1e9),
                  "predicted_arrival": repr(plan.predicted_arrival_ns / 1e9),
                  "predicted_lateness": repr(float(plan.lateness)), "replans": str(self.controller.replans)}
        node.set_status(DiagnosticStatus.WARN if late else DiagnosticStatus.OK, message, values)
        now = time.monotonic()
        text = f"{message}: published a Path of {outputs.pose_count} poses"
        if plan.is_replan and now - self._logged < LOG_PERIOD:
            node.get_logger().debug(text)  # (cheap when DEBUG is off: rclpy inspects the caller's frame otherwise)
            return
        self._logged = now
        if late:  # (rclpy: one severity per logging call site)
            node.get_logger().warning(text)
        else:
            node.get_logger().info(text)


__all__ = ["ODOMETRY_QOS", "ArrivalFollower", "OdometryReading", "arrival_settings", "checked_objective",
           "odometry_pose"]
