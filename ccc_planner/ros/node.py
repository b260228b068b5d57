"""The ``ccc_planner`` ROS 2 node: a managed (lifecycle) node, a thin shell around the core (docs/ros_api.md).

Lifecycle, as Nav2's servers: parameters are declared at construction and read on *configure*, which also
creates the publishers (lifecycle publishers), subscriptions, services and the ``~/arrive`` action server;
*activate* enables publishing and planning; while *inactive* nothing is published, topic inputs are
stored (planned on activation), services answer error_code UNKNOWN with "the node is inactive", and
``~/arrive`` goals are rejected; *deactivate* ends the goal under way; *cleanup* destroys what configure
made and forgets the inputs; *shutdown* does both. ``autostart`` (default true) configures and activates
at start-up, so ``ros2 run`` plans at once.

Inputs (relative topics, reliable, volatile, depth 10): ``start_pose`` / ``initialpose``, ``goal_pose``,
``desired_length`` (std_msgs/Float64, m), ``desired_arrival_time`` (std_msgs/Float64, s after the
departure), ``arrival_deadline`` (builtin_interfaces/Time, absolute); ``odom`` (nav_msgs/Odometry, best
effort): the start with ``start_source`` ``odometry``, and what ``~/arrive`` follows (see ``topic_planner``;
a bad odometry message is refused, see ``odometry``).
Outputs (see ``outputs``): ``path``, ``changeover_markers``, ``trajectory``, ``/diagnostics`` (on every change
and every ``DIAGNOSTIC_PERIOD`` s). Services ``~/compute_path``, ``~/get_reachable_lengths``, ``~/plan_fleet``
(worker threads under ``runtime.GuardedExecutor``); action ``~/arrive`` (see ``arrive_action``).

Time stamps (works under ``use_sim_time``): outputs are stamped with the node clock's *now* (a followed plan:
its start, the odometry's stamp); while
that reads 0 (sim time, no /clock yet) the newest non-zero stamp of the inputs; if there is none,
topic-driven planning waits for the clock and a service call is answered with UNKNOWN ("no time source").
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from typing import Any

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from lifecycle_msgs.srv import ChangeState
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from ccc_planner.errors import InvalidInputError
from ccc_planner.ros import convert, fast_path
from ccc_planner.ros.arrive_action import ArriveAction
from ccc_planner.ros.diagnostics import DIAGNOSTIC_NAME
from ccc_planner.ros.following import ODOMETRY_QOS, OdometryReading
from ccc_planner.ros.odometry import OdometryIntake
from ccc_planner.ros.outputs import INPUT_QOS, Outputs
from ccc_planner.ros.parameters import (
    PARAMETERS,
    Config,
    config_from_values,
    declare_parameters,
    parameter_problem,
)
from ccc_planner.ros.planning import (
    MAX_PATH_POSES,
    PLANNING_ERRORS,
    stamp_ns,
)
from ccc_planner.ros.runtime import (
    CallbackGuard,
    GuardedExecutor,
    UnexpectedErrors,
    refusing_unknown_transitions,
    try_shutdown_quietly,
)
from ccc_planner.ros.services import PlannerServices
from ccc_planner.ros.startup_checks import DuplicateNameCheck, warn_about_params_files
from ccc_planner.ros.topic_planner import TopicPlanner

__all__ = ["DIAGNOSTIC_NAME", "MAX_PATH_POSES", "NODE_NAME", "PARAMETERS", "CCCPlannerNode", "main"]

NODE_NAME = "ccc_planner"
#: Period (s, node clock) of the /diagnostics heartbeat that repeats the last status (1 Hz).
DIAGNOSTIC_PERIOD = 1.0
#: Seconds main() waits for running callbacks to finish after SIGINT/SIGTERM.
STOP_TIMEOUT = 5.0
SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE



class CCCPlannerNode(LifecycleNode):
    """ROS 2 lifecycle node ``ccc_planner``: plans CCC paths of a desired length from topics, services and the
    ``~/arrive`` action."""

    def __init__(self, **kwargs: Any) -> None:
        """Create the node (configured and activated if ``autostart``); ``kwargs`` go to rclpy's Node.

        Raises:
            InvalidInputError: a parameter's initial value (e.g. from a params file) is invalid.
        """
        super().__init__(NODE_NAME, **kwargs)
        self.guard = CallbackGuard(UnexpectedErrors(self.get_logger()), self.context.ok, self._report_error)
        declare_parameters(self, self._on_set_parameters, self._on_parameters_set)
        self._config = self._read_config()
        self.active = False
        self.odometry = OdometryIntake(self)
        self.outputs = Outputs(self)
        self.topics = TopicPlanner(self)
        self.arrive = ArriveAction(self)
        self.planner_services = PlannerServices(self)
        self._following: Callable[[], None] | None = None
        self._entities: list[tuple[Callable[[Any], Any], Any]] = []
        # the topic's Path is written as CDR bytes when that encoding round-trips exactly through this middleware
        self.path_as_cdr = fast_path.matches_middleware()
        self._name_check = DuplicateNameCheck(self, self.guard.guarded)
        for service in self.services:  # rclpy raises out of the executor on a transition the state has not
            if service.srv_type is ChangeState:
                service.callback = self.guard.tracked(refusing_unknown_transitions(service.callback,
                                                                                   self.get_logger()))
        if self.get_parameter("autostart").value:
            for transition in (self.trigger_configure, self.trigger_activate):
                if transition() != SUCCESS:
                    if self.context.ok():
                        self.get_logger().error(f"autostart: {transition.__name__} failed; the node stays "
                                                "unconfigured")
                    break

    # ----------------------------------------------------------------- parameters

    def _read_config(self) -> Config:
        return config_from_values({name: self.get_parameter(name).value for name in PARAMETERS})

    @property
    def config(self) -> Config:
        """The configuration: read on configure and after every accepted parameter change."""
        return self._config

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Refuse invalid values or wrong types with a reason; the node keeps its last good configuration."""
        for p in params:
            problem = parameter_problem(p.name, p.type_.value, p.value)
            if problem:
                self.get_logger().warning(f"refused parameter {p.name}={p.value!r}: {problem}")
                return SetParametersResult(successful=False, reason=f"{p.name}: {problem}")
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """After an accepted change: the new configuration; replan (in the executor) if inputs are complete."""
        if any(p.name in PARAMETERS for p in params):
            self._config = self._read_config()
            if self.active and self.topics.inputs_complete():
                self._replan_guard.trigger()

    # ----------------------------------------------------------------- lifecycle

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Read the parameters; create publishers, subscriptions, services, timers and the action server."""
        try:
            self._config = self._read_config()
            self.outputs.create()
            topics = self.topics
            inputs = [(PoseStamped, "start_pose", topics.on_start), (PoseWithCovarianceStamped, "initialpose",
                      topics.on_initialpose), (PoseStamped, "goal_pose", topics.on_goal),
                      (Float64, "desired_length", topics.on_length),
                      (Float64, "desired_arrival_time", topics.on_arrival_time),
                      (TimeMsg, "arrival_deadline", topics.on_deadline)]
            subs = [self.create_subscription(t, name, self.guard.guarded(cb), INPUT_QOS) for t, name, cb in inputs]
            odom = self.create_subscription(Odometry, "odom", self.guard.guarded(self._on_odometry), ODOMETRY_QOS)
            self.odometry_topic = odom.topic_name
            services = self.planner_services.create()
            self._replan_guard = self.create_guard_condition(self.guard.guarded(topics.replan))
            heartbeat = self.create_timer(DIAGNOSTIC_PERIOD, self.guard.guarded(self._heartbeat))
            self._entities = [(self.destroy_subscription, s) for s in (*subs, odom)]
            self._entities += [(self.destroy_service, s) for s in services]
            self._entities += [(self.destroy_guard_condition, self._replan_guard), (self.destroy_timer, heartbeat)]
            self.arrive.create()
        except Exception as exc:  # noqa: BLE001 - rclpy swallows a transition's exception: logged here
            if self.context.ok():  # (else a signal stopped the process while it started: a clean stop)
                self.guard.errors.report("on_configure", exc)
                self._destroy_entities()
            return FAILURE
        cfg = self.config
        self._input_topics = [s.topic_name for s in subs]
        self.get_logger().info(f"configured: r_min={cfg.r_min:g} m, path_resolution={cfg.path_resolution:g} m, "
                               f"objective={cfg.objective}, start_source={cfg.start_source}")
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable publishing and planning; plan the stored inputs."""
        result = super().on_activate(state)
        self.active = True
        start, initial, goal, length, time, deadline = self._input_topics
        if self.config.start_source == "odometry":
            start, initial = self.odometry_topic, "nothing else"
        me = self.get_fully_qualified_name()
        self.get_logger().info(
            f"ready: waiting for {start} (or {initial}), {goal} and {length} (or {time}, {deadline}), or a call of "
            f"{me}/compute_path, or a goal of {me}/arrive. To plan the paper's Example 1, run `make feed` in a second "
            "shell."
        )
        self.topics.replan()
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop publishing and following; end the ``~/arrive`` goal under way."""
        self.active = False
        self.arrive.deactivate()
        self.topics.stop_following()
        self.get_logger().info("inactive: nothing is published until the next activation")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy what configure created and forget the inputs."""
        self._destroy_entities()
        self.get_logger().info("cleaned up (unconfigured)")
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any primary state: deactivate and clean up as needed."""
        if self.active:
            self.on_deactivate(state)
        self._destroy_entities()
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: clean up, back to unconfigured."""
        self.active = False
        self._destroy_entities()
        return super().on_error(state)

    def destroy_node(self) -> None:
        """Destroy what configure created, then the node. rclpy's LifecycleNode (Jazzy) destroys neither an action
        server nor its state machine with the node: their topics (``~/arrive/_action/*``, ``~/transition_event``)
        stayed in the graph until the context ended."""
        self._destroy_entities()
        self.arrive.destroy_retired()
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()  # rclpy keeps it private; there is no public way

    def _destroy_entities(self) -> None:
        self.arrive.destroy()
        self.topics.destroy_clock_poll()
        for destroy, entity in reversed(self._entities):
            destroy(entity)
        self._entities = []
        self.outputs.destroy()
        self.topics.reset()
        self.odometry.reset()

    # ----------------------------------------------------------------- shared by the parts of the node

    def now_ns(self) -> int:
        """The node clock's now (ns); 0 while the clock reads 0 (sim time, no /clock yet)."""
        return self.get_clock().now().nanoseconds

    def time_of(self, msg: PoseStamped) -> int:
        """When a stamped pose was taken (ns): its stamp, else the node clock's now."""
        return stamp_ns(msg.header.stamp) or self.now_ns()

    def output_stamp(self, *input_stamps: TimeMsg) -> TimeMsg | None:
        """Node clock now; while it reads 0 the newest non-zero input stamp; ``None`` if there is no time at all."""
        now = self.get_clock().now()
        if now.nanoseconds > 0:
            return now.to_msg()
        stamps = [s for s in input_stamps if stamp_ns(s) > 0]
        return max(stamps, key=stamp_ns) if stamps else None

    def _input_stamps(self) -> list[TimeMsg]:
        return [m.header.stamp for m in (self.topics.departure(), self.topics.goal) if m is not None]

    def set_status(self, level: bytes, message: str, values: dict[str, str]) -> None:
        """Replace the /diagnostics status and publish it."""
        self.outputs.set_status(level, message, values, self.output_stamp(*self._input_stamps()))

    def _heartbeat(self) -> None:
        self.outputs.publish_status(self.output_stamp(*self._input_stamps()))

    def _report_error(self, exc: Exception) -> None:
        text = convert.error_text(exc)
        self.set_status(DiagnosticStatus.WARN, text, {"last_error": text})

    def claim_following(self, release: Callable[[], None]) -> None:
        """One follower at a time: ``release`` (of the new one) takes over; the previous owner's release runs."""
        previous, self._following = self._following, release
        if previous is not None and previous != release:
            previous()

    def release_following(self, release: Callable[[], None]) -> None:
        if self._following == release:
            self._following = None

    @property
    def latest_odometry(self) -> PoseStamped | None:
        """The vehicle's latest good odometry pose (see ``odometry.OdometryIntake``)."""
        latest = self.odometry.latest
        return None if latest is None else latest.stamped

    @property
    def latest_reading(self) -> OdometryReading | None:
        """The latest good odometry with its validated pose (what followers take)."""
        return self.odometry.latest

    @property
    def refused_odometry(self) -> int:
        """Odometry messages refused so far (a bad pose, a stamp going back)."""
        return self.odometry.refused

    def _on_odometry(self, msg: Odometry) -> None:
        odom = self.odometry.accept(msg, following=self._following is not None)
        if odom is None or not self.active:
            return
        if self.topics.follower is not None:
            try:
                self.topics.follower.update(odom)
            except PLANNING_ERRORS as exc:
                self.topics.on_follow_error(exc)
        self.topics.on_odometry(odom.stamped)
        self.arrive.on_odometry(odom)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ccc_planner_node``: spin until SIGINT/SIGTERM; exit status 0 on a clean stop.

    Returns 1 (after a FATAL log line, no traceback) if a parameter's initial value is invalid.
    """
    try:
        return _run(args)
    except KeyboardInterrupt:
        # rclpy's SIGINT handler shuts the context down, then runs Python's, which raises KeyboardInterrupt at the
        # next bytecode: after a start that failed on the shut-down context, that is in the handling of the failure
        # or in the clean-up, past the except clause below: the same clean stop
        try_shutdown_quietly()
        return 0


def _run(args: list[str] | None) -> int:
    node = executor = None
    status = 0
    try:
        rclpy.init(args=args)
        # the executor first: a signal after the node exists must not find a half-built executor
        executor = GuardedExecutor(UnexpectedErrors(rclpy.logging.get_logger(NODE_NAME)))
        node = CCCPlannerNode()
        warn_about_params_files(node, sys.argv if args is None else args)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidInputError, ParameterException) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f"invalid configuration: {exc}")
        status = 1
    except Exception:  # noqa: BLE001 - re-raised unless a signal shut the context down while the node started
        if rclpy.ok():
            raise
        # a signal shut the context down while the node was starting: that is a clean stop too
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the clean-up
        try_shutdown_quietly()  # no callback publishes any more (see outputs.Outputs)
        if executor is not None:
            executor.shutdown(timeout_sec=STOP_TIMEOUT)
        if node is not None:
            node.guard.wait_idle(STOP_TIMEOUT)
            node.destroy_node()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
