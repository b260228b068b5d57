"""The ``~/arrive`` action (ccc_planner_msgs/action/Arrive): drive to a goal pose, arriving at a deadline.

A goal is accepted while the node is active (rejected while inactive, as Nav2's servers do). Then:

* the deadline is ``deadline`` (absolute, node clock) or, if that is zero, now + ``time_to_arrive``;
  a bad goal (NaN pose, frame mismatch, unknown objective, no deadline) ends at once with its error code
  and a message naming the value, without disturbing the goal under way;
* the node needs odometry (``odom``): without any within ``odometry_timeout`` s the goal ends with NO_ODOMETRY;
* an :class:`~ccc_planner.ros.following.ArrivalFollower` plans from the latest odometry and replans on each
  later one; feedback (remaining length, predicted arrival and lateness, replans) at most ``feedback_rate`` Hz;
* it ends SUCCEEDED (error_code NONE) when the vehicle arrived, ABORTED with DEADLINE_MISSED when the
  controller's give-up time passed first (``arrival_grace_time`` after the later of the deadline and the arrival
  predicted then; also when odometry stopped coming), ABORTED with
  PREEMPTED when a new goal (or an ``arrival_deadline`` in odometry mode) replaced it, CANCELED (error_code
  CANCELED, an empty Path published) on a cancel request, ABORTED with UNKNOWN when the node is deactivated
  (cleanup and shutdown deactivate first; the server then lives on ``RETIRE_DELAY`` s, rejecting goals, so
  that this result reaches the client).

Odometry the node refuses (a non-finite pose, a bad quaternion, a stamp before the last one: logged, counted,
on /diagnostics) is not seen here: one bad message does not end the goal.

While a goal is followed its status is EXECUTING and no callback waits for it: rclpy's executors would
busy-poll a coroutine awaiting the outcome, so :class:`DeferredActionServer` runs the execute step only
when the outcome is known.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ccc_planner_msgs.action import Arrive
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ccc_planner.arrival import ArrivalStatus, Outcome
from ccc_planner.errors import InvalidInputError
from ccc_planner.geometry import wrap_to_pi
from ccc_planner.ros import convert
from ccc_planner.ros.following import ArrivalFollower, OdometryReading
from ccc_planner.ros.planning import PLANNING_ERRORS, checked_time_ns, stamp_ns, time_msg

if TYPE_CHECKING:
    from ccc_planner.ros.node import CCCPlannerNode

ACTION_NAME = "~/arrive"
#: QoS of the action's goal, cancel and result services: rclpy's default (keep the last 10 requests) drops, unanswered,
#: the goals of five clients that send ten each at once; these requests are small and answered at once.
ACTION_SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)
#: Period (s, node clock) of the check for a goal whose odometry stopped after the deadline plus grace time.
WATCHDOG_PERIOD = 1.0
#: Steady-clock seconds the action server outlives a cleanup (or shutdown), rejecting goals: the result of the goal
#: the transition ended goes out in the executor's next turns, and a server destroyed at once dropped it (a client
#: waiting for it never heard back). The next configure, or destroying the node, ends it sooner.
RETIRE_DELAY = 1.0
Result = Arrive.Result


class DeferredActionServer(ActionServer):
    """An ActionServer whose ``goal_handle.execute()`` (no callback) only marks the goal EXECUTING; the execute
    step runs when :meth:`conclude` is called with the goal's terminal state and result."""

    def notify_execute(self, goal_handle: ServerGoalHandle, execute_callback: Callable | None) -> None:
        if execute_callback is not None:
            super().notify_execute(goal_handle, execute_callback)

    def conclude(self, goal_handle: ServerGoalHandle, succeeded: bool, result: Any) -> None:
        """End the goal (in the executor's next turn): SUCCEEDED if ``succeeded``, else CANCELED if a cancel was
        requested and the result says CANCELED, else ABORTED; the client gets ``result``."""

        def finish(handle: ServerGoalHandle) -> Any:
            if succeeded:
                handle.succeed()
            elif handle.is_cancel_requested and result.error_code == Result.CANCELED:
                handle.canceled()
            else:
                handle.abort()
            return result

        super().notify_execute(goal_handle, finish)


@dataclass
class Mission:
    """One accepted goal: its handle, deadline (ns) and objective, and the follower once odometry came."""

    handle: ServerGoalHandle
    goal: PoseStamped
    deadline_ns: int
    objective: str
    follower: ArrivalFollower | None = None  # set once it planned from a first odometry
    waiting: ArrivalFollower | None = None  # before that: the follower waiting for odometry
    last_feedback: float = -math.inf  # steady-clock seconds
    wait_timer: Any = None
    ended: bool = False


def result_of(code: int, message: str, status: ArrivalStatus | None) -> Any:
    """The action result: the error code and message, and what the last controller status says."""
    result = Result(error_code=code, error_msg=message, arrival_error=math.nan, position_error=math.nan,
                    heading_error=math.nan)
    if status is not None:
        result.position_error = float(status.position_error)
        result.heading_error = float(status.heading_error)
        result.replans = int(status.replans)
        if status.outcome is Outcome.ARRIVED and status.arrival_ns is not None:
            result.arrival_time = time_msg(status.arrival_ns)
            result.arrival_error = float(status.arrival_lateness)
    return result


class ArriveAction:
    """The node's ``~/arrive`` action server (created on configure, destroyed on cleanup)."""

    def __init__(self, node: CCCPlannerNode) -> None:
        self._node = node
        self.server: DeferredActionServer | None = None
        self.mission: Mission | None = None
        self._watchdog = None
        self._retired: DeferredActionServer | None = None  # cleaned up, still sending the results it owes
        self._retire_timer = None

    def create(self) -> None:
        node = self._node
        self.destroy_retired()  # (one server of the name at a time)

        def on_goal(goal: Any) -> GoalResponse:
            if self.server is not server:  # a retired server takes no goals
                return GoalResponse.REJECT
            return self._on_goal_request(goal)

        self.server = server = DeferredActionServer(
            node, Arrive, ACTION_NAME, execute_callback=self._never_called,
            goal_callback=node.guard.guarded(on_goal),  # (an error: None, a rejection)
            handle_accepted_callback=node.guard.guarded(self._on_accepted),
            cancel_callback=node.guard.guarded(self._on_cancel),
            goal_service_qos_profile=ACTION_SERVICE_QOS, cancel_service_qos_profile=ACTION_SERVICE_QOS,
            result_service_qos_profile=ACTION_SERVICE_QOS,
        )
        self._watchdog = node.create_timer(WATCHDOG_PERIOD, node.guard.guarded(self._check_stalled))

    def destroy(self) -> None:
        """End the goal under way; the server is destroyed ``RETIRE_DELAY`` s later (its results go out first)."""
        self.deactivate()
        if self._watchdog is not None:
            self._node.destroy_timer(self._watchdog)
            self._watchdog = None
        if self.server is not None:
            self.destroy_retired()
            self._retired, self.server = self.server, None
            if not self._node.context.ok():  # (a signal stopped the process: no result goes out any more)
                self.destroy_retired()
                return
            self._retire_timer = self._node.create_timer(RETIRE_DELAY, self._node.guard.guarded(self.destroy_retired),
                                                         clock=Clock(clock_type=ClockType.STEADY_TIME))

    def destroy_retired(self) -> None:
        """Destroy the server of the last cleanup now (on configure and when the node is destroyed)."""
        if self._retire_timer is not None:
            self._node.destroy_timer(self._retire_timer)
            self._retire_timer = None
        if self._retired is not None:
            self._retired.destroy()
            self._retired = None

    def deactivate(self) -> None:
        """End the goal under way (ABORTED, UNKNOWN): an inactive node follows nothing."""
        if self.mission is not None:
            self._end(self.mission, Result.UNKNOWN, "the node was deactivated")

    @staticmethod
    def _never_called(goal_handle: ServerGoalHandle) -> Any:
        raise RuntimeError("DeferredActionServer runs only the conclude() step")

    def _on_goal_request(self, goal: Any) -> GoalResponse:
        if not self._node.active:
            self._node.get_logger().warning("~/arrive: goal rejected: the node is inactive")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, handle: ServerGoalHandle) -> CancelResponse:
        mission = self.mission
        if mission is not None and mission.handle == handle:
            stamp = self._node.now_ns()
            if mission.follower is not None:
                mission.follower.clear(stamp)
            self._end(mission, Result.CANCELED, "canceled: replanning stopped and the Path cleared")
        return CancelResponse.ACCEPT

    # ----------------------------------------------------------------- goals

    def _on_accepted(self, handle: ServerGoalHandle) -> None:
        handle.execute()  # EXECUTING; the execute step runs when the goal ends (DeferredActionServer)
        request = handle.request
        try:
            mission = Mission(handle, request.goal, self._deadline_ns(request), request.objective
                              or self._node.config.objective)
            follower = ArrivalFollower(self._node, mission.goal, mission.deadline_ns, mission.objective, "~/arrive")
            odom = self._node.latest_reading
            if odom is not None:  # a goal in another frame than the odometry's preempts nothing either
                follower.vehicle_pose(odom)
        except PLANNING_ERRORS as exc:
            self._node.get_logger().warning(f"~/arrive: goal refused: {convert.error_text(exc)}")
            self._conclude(handle, convert.error_code(exc), convert.error_text(exc), None)
            return
        if self.mission is not None:
            self._end(self.mission, Result.PREEMPTED, "preempted by a new goal")
        self._node.claim_following(self.preempt)
        self.mission = mission
        follower.on_status = self._on_status
        if odom is not None:
            self._start(mission, follower, odom)
            return
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        mission.wait_timer = self._node.create_timer(self._node.config.odometry_timeout,
                                                     self._node.guard.guarded(lambda: self._no_odometry(mission)),
                                                     clock=steady)
        mission.waiting = follower

    def _deadline_ns(self, request: Any) -> int:
        deadline_ns = checked_time_ns(request.deadline, "deadline")
        if deadline_ns != 0:
            return deadline_ns
        duration_ns = checked_time_ns(request.time_to_arrive, "time_to_arrive")
        if duration_ns <= 0:
            raise InvalidInputError("time_to_arrive", duration_ns / 1e9,
                                    "must be > 0 s when the deadline is zero (give a deadline or a duration)")
        now = self._node.now_ns()
        odometry = self._node.latest_odometry
        if now == 0 and odometry is not None:  # sim time before this node's first /clock: the odometry's time
            now = stamp_ns(odometry.header.stamp)
        if now == 0:
            raise InvalidInputError("time_to_arrive", duration_ns / 1e9,
                                    "needs a running clock (it reads 0: no /clock yet, and no stamped odometry); "
                                    "give an absolute deadline")
        convert.checked_stamp_ns(now + duration_ns, "time_to_arrive", duration_ns / 1e9,
                                 "the deadline (now + time_to_arrive)", f"now is {now / 1e9:.9g} s")
        return now + duration_ns

    def _start(self, mission: Mission, follower: ArrivalFollower, odom: OdometryReading) -> None:
        try:
            follower.start(odom)
        except PLANNING_ERRORS as exc:
            self._end(mission, convert.error_code(exc), convert.error_text(exc))
            return
        mission.follower, mission.waiting = follower, None
        if mission.wait_timer is not None:
            self._node.destroy_timer(mission.wait_timer)
            mission.wait_timer = None
        self._feedback(mission, follower, None)

    def _no_odometry(self, mission: Mission) -> None:
        if self.mission is mission and mission.follower is None:
            timeout = self._node.config.odometry_timeout
            self._end(mission, Result.NO_ODOMETRY, f"no odometry on {self._node.odometry_topic} within {timeout:g} s")

    def on_odometry(self, odom: OdometryReading) -> None:
        """Start the goal waiting for odometry, or update the one under way (feedback, outcome)."""
        mission = self.mission
        if mission is None:
            return
        if mission.follower is None:
            if mission.waiting is not None:
                self._start(mission, mission.waiting, odom)
            return
        try:
            mission.follower.update(odom)
        except PLANNING_ERRORS as exc:
            self._end(mission, convert.error_code(exc), convert.error_text(exc))

    def _on_status(self, status: ArrivalStatus) -> None:
        mission = self.mission
        if mission is None or mission.follower is None:
            return
        if status.outcome is Outcome.ARRIVED:
            self._end(mission, Result.NONE, mission.follower.outcome_text(status), succeeded=True)
        elif status.outcome is Outcome.TIMED_OUT:
            self._end(mission, Result.DEADLINE_MISSED, mission.follower.outcome_text(status))
        else:
            self._feedback(mission, mission.follower, status)

    def _feedback(self, mission: Mission, follower: ArrivalFollower, status: ArrivalStatus | None) -> None:
        now = time.monotonic()
        if now - mission.last_feedback < 1.0 / self._node.config.feedback_rate:
            return
        mission.last_feedback = now
        feedback = Arrive.Feedback()
        plan = follower.controller.plan
        if status is not None:
            feedback.remaining_length = float(status.remaining_length)
            feedback.predicted_arrival_time = time_msg(status.predicted_arrival_ns)
            feedback.predicted_lateness = float(status.predicted_lateness)
            feedback.replans = int(status.replans)
        elif plan is not None:
            feedback.remaining_length = float(plan.path.length)
            feedback.predicted_arrival_time = time_msg(plan.predicted_arrival_ns)
            feedback.predicted_lateness = float(plan.lateness)
        mission.handle.publish_feedback(feedback)

    def _check_stalled(self) -> None:
        """End a goal whose odometry stopped: DEADLINE_MISSED once the controller's give-up time passed (the grace
        time after the later of the deadline and the predicted arrival)."""
        mission = self.mission
        now = self._node.get_clock().now().nanoseconds
        if mission is not None and mission.follower is not None and now > mission.follower.controller.give_up_ns:
            self._end(mission, Result.DEADLINE_MISSED, "no odometry reached the goal by the deadline plus "
                                                       "the grace time (odometry stopped?)")

    def preempt(self) -> None:
        """Another follower took over (an ``arrival_deadline`` in odometry mode): end the goal PREEMPTED."""
        if self.mission is not None:
            self._end(self.mission, Result.PREEMPTED, "preempted by an arrival_deadline")

    # ----------------------------------------------------------------- results

    def _end(self, mission: Mission, code: int, message: str, succeeded: bool = False) -> None:
        if mission.ended:
            return
        mission.ended = True
        if mission.wait_timer is not None:
            self._node.destroy_timer(mission.wait_timer)
            mission.wait_timer = None
        if self.mission is mission:
            self.mission = None
            self._node.release_following(self.preempt)
        status = mission.follower.last_status if mission.follower is not None else None
        if status is None and mission.follower is not None:
            status = self._status_now(mission)
        if not self._node.context.ok():  # a signal stopped the process: no client can hear of it any more
            return
        if code in (Result.NONE, Result.CANCELED):  # (rclpy: one severity per logging call site)
            self._node.get_logger().info(f"~/arrive: {message}")
        else:
            self._node.get_logger().warning(f"~/arrive: {message}")
        self._conclude(mission.handle, code, message, status, succeeded)

    def _status_now(self, mission: Mission) -> ArrivalStatus | None:
        """A status of the last odometry when the controller has given none yet (errors against the goal)."""
        odom = self._node.latest_reading
        if odom is None or mission.follower is None:
            return None
        try:
            pose = mission.follower.vehicle_pose(odom)
        except PLANNING_ERRORS:
            return None
        goal = mission.follower.goal
        plan = mission.follower.controller.plan
        return ArrivalStatus(plan=None, remaining_length=math.nan, replans=mission.follower.controller.replans,
                             predicted_arrival_ns=plan.predicted_arrival_ns if plan else 0,
                             predicted_lateness=plan.lateness if plan else math.nan, outcome=None, arrival_ns=None,
                             position_error=math.dist(pose[:2], goal[:2]),
                             heading_error=abs(wrap_to_pi(pose[2] - goal[2])))

    def _conclude(self, handle: ServerGoalHandle, code: int, message: str, status: ArrivalStatus | None,
                  succeeded: bool = False) -> None:
        if self.server is not None:
            self.server.conclude(handle, succeeded, result_of(code, message, status))


__all__ = ["ACTION_NAME", "ACTION_SERVICE_QOS", "ArriveAction", "DeferredActionServer"]
