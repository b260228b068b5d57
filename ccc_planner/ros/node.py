"""The ``ccc_planner`` ROS 2 node: a thin shell that converts messages, calls the core and publishes.

Inputs (relative topics, reliable, volatile, depth 10):
    ``start_pose`` / ``initialpose`` (RViz 2D Pose Estimate), ``goal_pose`` (RViz 2D Goal Pose),
    ``desired_length`` (std_msgs/Float64, metres) or ``desired_arrival_time`` (std_msgs/Float64,
    seconds after the start pose's stamp; length = ``speed`` x time). The latest of the two wins.
Outputs (reliable, transient_local, depth 1, so late joiners get the last plan):
    ``path`` (nav_msgs/Path), ``changeover_markers`` (visualization_msgs/MarkerArray),
    ``trajectory`` (ccc_planner_msgs/CCCTrajectory); status on ``/diagnostics`` on every change and
    repeated every ``DIAGNOSTIC_PERIOD`` s (1 Hz).
Services: ``~/compute_path``, ``~/get_reachable_lengths``, ``~/plan_fleet`` (see ``fleet_service``; no topic
side effects; queue depth ``runtime.SERVICE_QUEUE_DEPTH``; run on worker threads beside the topic callbacks,
see ``runtime.GuardedExecutor``).

Time stamps (works under ``use_sim_time``): outputs are stamped with the node clock's *now*; while
that reads 0 (sim time, no /clock received yet) the newest non-zero stamp of the start/goal inputs
is used instead. If both are 0, topic-driven planning waits for the clock (polled on a steady
timer, every ``CLOCK_POLL_PERIOD`` s) and plans as soon as it runs; a service call in that state
is answered with UNKNOWN ("no time source"). In arrival-time mode each Path pose is stamped with
the time the vehicle reaches it at ``speed``: start pose stamp (or, if that is 0, the output stamp) + s / speed.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from ccc_planner_msgs.msg import CCCTrajectory
from ccc_planner_msgs.srv import ComputePath, GetReachableLengths, PlanFleet
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Header
from visualization_msgs.msg import MarkerArray

from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.fleet import InfeasibleArrivalError
from ccc_planner.ros import convert, fleet_service
from ccc_planner.ros.diagnostics import DIAGNOSTIC_NAME, failure_values, make_status, plan_report
from ccc_planner.ros.parameters import (
    PARAMETERS,
    Config,
    coerce_override,
    descriptor,
    integers_as_doubles,
    parameter_problem,
    params_file_paths,
    params_file_problems,
)
from ccc_planner.ros.planning import (
    MAX_PATH_POSES,
    PLANNING_ERRORS,
    PlanResult,
    Target,
    fill_compute_path,
    fill_reachable_lengths,
    plan_outputs,
    plan_request,
    stamp_ns,
)
from ccc_planner.ros.runtime import SERVICE_QOS, GuardedExecutor, UnexpectedErrors

__all__ = ["DIAGNOSTIC_NAME", "MAX_PATH_POSES", "NODE_NAME", "PARAMETERS", "CCCPlannerNode", "main"]

NODE_NAME = "ccc_planner"
#: Steady-clock period (s) of the poll for a running clock while a plan waits for /clock.
CLOCK_POLL_PERIOD = 0.05
#: Period (s, node clock) of the /diagnostics heartbeat that repeats the last status (1 Hz).
DIAGNOSTIC_PERIOD = 1.0
#: Steady-clock period (s) and count of the checks for another node of the same name (after discovery).
NAME_CHECK_PERIOD, NAME_CHECKS = 1.0, 5
#: Seconds main() waits for running callbacks to finish after SIGINT/SIGTERM.
STOP_TIMEOUT = 5.0

INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: /diagnostics: reliable, volatile, depth 10, like the inputs (what diagnostic aggregators subscribe with).
DIAGNOSTICS_QOS = INPUT_QOS


class NoTimeSourceError(RuntimeError):
    """A service call while the clock reads 0 and the request carries no stamp (answered with UNKNOWN)."""


class CCCPlannerNode(Node):
    """ROS 2 node ``ccc_planner``: plans CCC paths of a desired length from topics or services."""

    def __init__(self, **kwargs: Any) -> None:
        """Create the node; ``kwargs`` go to ``rclpy.node.Node`` (e.g. ``context``, ``parameter_overrides``).

        Raises:
            InvalidInputError: a parameter's initial value (e.g. from a params file) is invalid.
        """
        super().__init__(NODE_NAME, **kwargs)
        self._errors = UnexpectedErrors(self.get_logger())
        self._declare_parameters()
        self._start: PoseStamped | None = None
        self._goal: PoseStamped | None = None
        self._target: Target | None = None
        self._last_frame = ""
        self._clock_poll = None
        self._in_flight = 0
        self._idle = threading.Condition()
        self._status = make_status(DiagnosticStatus.OK, "waiting for start_pose, goal_pose and desired_length", {},
                                   self.get_fully_qualified_name())

        # the topic's Path is written as CDR bytes when that encoding round-trips exactly through this middleware
        self._path_as_cdr = convert.path_cdr_is_exact()
        self._path_pub = self.create_publisher(Path, "path", LATCHED_QOS)
        self._marker_pub = self.create_publisher(MarkerArray, "changeover_markers", LATCHED_QOS)
        self._traj_pub = self.create_publisher(CCCTrajectory, "trajectory", LATCHED_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)

        inputs = [(PoseStamped, "start_pose", self._on_start),
                  (PoseWithCovarianceStamped, "initialpose", self._on_initialpose),
                  (PoseStamped, "goal_pose", self._on_goal), (Float64, "desired_length", self._on_length),
                  (Float64, "desired_arrival_time", self._on_arrival_time)]
        topics = [self.create_subscription(t, name, self._guarded(cb), INPUT_QOS).topic_name for t, name, cb in inputs]
        # services: their own reentrant group, so a slow request runs beside the others and the topics
        services = ReentrantCallbackGroup()
        self.create_service(ComputePath, "~/compute_path", self._answered(self._on_compute_path),
                            qos_profile=SERVICE_QOS, callback_group=services)
        self.create_service(GetReachableLengths, "~/get_reachable_lengths",
                            self._answered(self._on_get_reachable_lengths), qos_profile=SERVICE_QOS,
                            callback_group=services)
        self.create_service(PlanFleet, "~/plan_fleet", self._answered(self._on_plan_fleet), qos_profile=SERVICE_QOS,
                            callback_group=services)
        self._replan_guard = self.create_guard_condition(self._guarded(self._replan))
        self.create_timer(DIAGNOSTIC_PERIOD, self._guarded(self._publish_status))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._name_checks = 0
        self._name_timer = self.create_timer(NAME_CHECK_PERIOD, self._guarded(self._check_duplicate_name),
                                             clock=steady)
        cfg = self.config
        self.get_logger().info(
            f"ready: r_min={cfg.r_min:g} m, path_resolution={cfg.path_resolution:g} m, objective={cfg.objective}; "
            f"waiting for {topics[0]} (or {topics[1]}), {topics[2]} and {topics[3]} (or {topics[4]}), "
            f"or a call of {self.get_fully_qualified_name()}/compute_path. "
            "To plan the paper's Example 1, run `make feed` in a second shell."
        )

    # ----------------------------------------------------------------- parameters

    def _declare_parameters(self) -> None:
        # rclpy gives no public view of the start-up overrides; an INTEGER one for a double becomes a double
        overrides = getattr(self, "_parameter_overrides", {})
        for name, spec in PARAMETERS.items():
            value = coerce_override(name, overrides.get(name))
            self.declare_parameter(name, value, descriptor(name, spec), ignore_override=True)
            param = self.get_parameter(name)
            problem = parameter_problem(name, param.type_.value, param.value)
            if problem:
                raise InvalidInputError(name, param.value, problem)
        self.add_pre_set_parameters_callback(integers_as_doubles)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Refuse invalid values or wrong types with a reason; the node keeps its last good configuration."""
        for p in params:
            problem = parameter_problem(p.name, p.type_.value, p.value)
            if problem:
                self.get_logger().warning(f"refused parameter {p.name}={p.value!r}: {problem}")
                return SetParametersResult(successful=False, reason=f"{p.name}: {problem}")
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """After an accepted change of a planning parameter, replan (in the executor) if inputs are complete."""
        if any(p.name in PARAMETERS for p in params) and self._inputs_complete():
            self._replan_guard.trigger()

    @property
    def config(self) -> Config:
        """The current (validated) configuration."""
        v = {name: self.get_parameter(name).value for name in PARAMETERS}
        return Config(
            r_min=float(v["minimum_turning_radius"]), path_resolution=float(v["path_resolution"]),
            global_frame=str(v["global_frame"]), objective=str(v["objective"]),
            clear_on_failure=bool(v["clear_on_failure"]), speed=float(v["speed"]),
        )

    def warn_about_params_files(self, argv: list[str]) -> None:
        """Warn about ``--params-file`` entries of ``argv`` that do not reach this node (rcl ignores them)."""
        for path in params_file_paths(argv):
            for problem in params_file_problems(path, self.get_fully_qualified_name()):
                self.get_logger().warning(problem)

    def _check_duplicate_name(self) -> None:
        """Warn once if another node has this node's name and namespace (its topics and services would mix)."""
        self._name_checks += 1
        me = (self.get_name(), self.get_namespace())
        if sum(1 for n in self.get_node_names_and_namespaces() if n == me) > 1:
            self.get_logger().warning(
                f"another node is named {self.get_fully_qualified_name()}: its topics, services and parameters "
                "mix with this one's; give one of them another name or namespace (-r __node:=... / -r __ns:=...)"
            )
            self._name_checks = NAME_CHECKS
        if self._name_checks >= NAME_CHECKS:
            self._name_timer.cancel()

    # ----------------------------------------------------------------- callbacks: guarded, counted

    def _tracked(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback`` counted while it runs (see :meth:`wait_idle`)."""

        def run(*args: Any) -> Any:
            with self._idle:
                self._in_flight += 1
            try:
                return callback(*args)
            finally:
                with self._idle:
                    self._in_flight -= 1
                    self._idle.notify_all()

        return run

    def wait_idle(self, timeout: float) -> bool:
        """Wait until no callback of this node runs; returns whether that happened within ``timeout`` s."""
        with self._idle:
            return self._idle.wait_for(lambda: self._in_flight == 0, timeout)

    def _guarded(self, callback: Callable[..., None]) -> Callable[..., None]:
        """``callback`` such that an unexpected exception is logged and reported (WARN), never propagated;
        while the context shuts down, errors of an interrupted callback are dropped silently."""

        def run(*args: Any) -> None:
            try:
                callback(*args)
            except Exception as exc:  # noqa: BLE001 - a callback must never take the node down; logged below
                if not self.context.ok():
                    return
                self._errors.report(getattr(callback, "__name__", "callback"), exc)
                text = convert.error_text(exc)
                self._set_status(DiagnosticStatus.WARN, text, {"last_error": text})

        return self._tracked(run)

    def _answered(self, service: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        """A service callback that always answers: an unexpected exception becomes error_code UNKNOWN."""

        def run(request: Any, response: Any) -> Any:
            try:
                return service(request, response)
            except NoTimeSourceError as exc:
                self._fill_error(response, exc)
            except Exception as exc:  # noqa: BLE001 - a service must always answer; logged with its traceback
                self._errors.report(service.__name__, exc)
                self._fill_error(response, exc)
            return response

        return self._tracked(run)

    def _publish(self, publisher: Any, msg: Any) -> None:
        """Publish unless the context is shutting down (SIGINT/SIGTERM): no publishing after shutdown."""
        if self.context.ok():
            publisher.publish(msg)

    # ----------------------------------------------------------------- topic inputs

    def _on_start(self, msg: PoseStamped) -> None:
        self._start = msg
        self._replan()

    def _on_initialpose(self, msg: PoseWithCovarianceStamped) -> None:
        self._on_start(PoseStamped(header=msg.header, pose=msg.pose.pose))

    def _on_goal(self, msg: PoseStamped) -> None:
        self._goal = msg
        self._replan()

    def _on_length(self, msg: Float64) -> None:
        self._target = Target("length", msg.data)
        self._replan()

    def _on_arrival_time(self, msg: Float64) -> None:
        self._target = Target("time", msg.data)
        self._replan()

    def _inputs_complete(self) -> bool:
        return self._start is not None and self._goal is not None and self._target is not None

    # ----------------------------------------------------------------- topic-driven planning

    def _output_stamp(self, *input_stamps: TimeMsg) -> TimeMsg | None:
        """Node clock now; while it reads 0 the newest non-zero input stamp; ``None`` if there is no time at all."""
        now = self.get_clock().now()
        if now.nanoseconds > 0:
            return now.to_msg()
        stamps = [s for s in input_stamps if stamp_ns(s) > 0]
        return max(stamps, key=stamp_ns) if stamps else None

    def _replan(self) -> None:
        """Plan from the latest topic inputs and publish the plan or the failure."""
        if not self._inputs_complete():
            missing = [n for n, v in (("start_pose", self._start), ("goal_pose", self._goal),
                                      ("desired_length (or desired_arrival_time)", self._target)) if v is None]
            self._set_status(DiagnosticStatus.OK, "waiting for " + ", ".join(missing), {})
            return
        assert self._start is not None and self._goal is not None and self._target is not None
        stamp = self._output_stamp(self._start.header.stamp, self._goal.header.stamp)
        if stamp is None:
            self._wait_for_clock()
            return
        cfg = self.config
        try:
            result = plan_request(self._start, self._goal, self._target, cfg, cfg.objective)
            outputs = plan_outputs(result, stamp, cfg, serialized=self._path_as_cdr)
        except PLANNING_ERRORS as exc:
            self.get_logger().warning(f"planning failed: {convert.error_text(exc)}")
            self._publish_failure(exc, stamp, cfg)
            return
        except Exception as exc:  # noqa: BLE001 - a bug: logged with its traceback, reported, outputs cleared
            self._errors.report("planning", exc)
            self._publish_failure(exc, stamp, cfg)
            return
        self._publish(self._path_pub, outputs.path)
        self._publish(self._marker_pub, outputs.markers)
        self._publish(self._traj_pub, outputs.trajectory)
        self._last_frame = result.frame
        self._report_plan(result, outputs.pose_count, outputs.coarsened_step)

    def _wait_for_clock(self) -> None:
        """Defer topic-driven planning until the clock runs (sim time before the first /clock)."""
        if self._clock_poll is None:
            self._clock_poll = self.create_timer(
                CLOCK_POLL_PERIOD, self._guarded(self._poll_clock), clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
            self.get_logger().info("clock reads 0 and the inputs carry no stamp: waiting for /clock before planning")
        elif self._clock_poll.is_canceled():
            self._clock_poll.reset()

    def _poll_clock(self) -> None:
        if self.get_clock().now().nanoseconds > 0 and self._clock_poll is not None:
            self._clock_poll.cancel()
            self._replan()

    def _report_plan(self, result: PlanResult, pose_count: int, coarsened_step: float | None) -> None:
        message, values = plan_report(result, coarsened_step)
        self._set_status(DiagnosticStatus.OK, message, values)
        self.get_logger().info(f"{message}: published a Path of {pose_count} poses in frame {result.frame!r}")

    def _publish_failure(self, exc: Exception, stamp: TimeMsg, cfg: Config) -> None:
        text = convert.error_text(exc)
        reachable = getattr(exc, "reachable", ())
        self._set_status(DiagnosticStatus.WARN, text,
                         failure_values(text, reachable, self._target, self._requested_length(cfg)))
        if not cfg.clear_on_failure:
            return
        header = Header(frame_id=self._failure_frame(cfg), stamp=stamp)
        self._publish(self._path_pub, Path(header=header))
        self._publish(self._marker_pub, convert.clear_markers(header))
        self._publish(self._traj_pub, convert.cleared_trajectory_msg(header, self._requested_length(cfg), cfg.r_min))

    def _requested_length(self, cfg: Config) -> float:
        """The desired length in metres of the current topic target (NaN if none; may be invalid)."""
        if self._target is None:
            return math.nan
        value = float(self._target.value)
        return value * cfg.speed if self._target.kind == "time" else value

    def _failure_frame(self, cfg: Config) -> str:
        """Frame for the clearing messages: the last published one, else a valid input frame, else global_frame."""
        if self._last_frame:
            return self._last_frame
        for msg in (self._start, self._goal):
            frame = msg.header.frame_id if msg is not None else ""
            if frame and not frame.startswith("/"):
                return frame
        return cfg.global_frame

    # ----------------------------------------------------------------- diagnostics

    def _set_status(self, level: bytes, message: str, values: dict[str, str]) -> None:
        self._status = make_status(level, message, values, self.get_fully_qualified_name())
        self._publish_status()

    def _publish_status(self) -> None:
        """Publish the current status on /diagnostics (skipped while there is no time to stamp it with)."""
        stamp = self._output_stamp(*(m.header.stamp for m in (self._start, self._goal) if m is not None))
        if stamp is not None:
            self._publish(self._diag_pub, DiagnosticArray(header=Header(stamp=stamp), status=[self._status]))

    # ----------------------------------------------------------------- services

    def _on_compute_path(self, request: ComputePath.Request, response: ComputePath.Response) -> ComputePath.Response:
        """Plan the requested path (refusals become error_code / error_msg)."""
        cfg = self.config
        try:
            stamp = self._output_stamp(request.start.header.stamp, request.goal.header.stamp)
            if stamp is None:
                raise NoTimeSourceError(
                    "no time source: the clock reads 0 (no /clock yet) and the request poses carry no stamp"
                )
            fill_compute_path(request, response, cfg, stamp)
        except PLANNING_ERRORS as exc:
            self._fill_error(response, exc)
        return response

    def _on_get_reachable_lengths(
        self, request: GetReachableLengths.Request, response: GetReachableLengths.Response
    ) -> GetReachableLengths.Response:
        """Reachable-length set of a start/goal pair (refusals become error_code / error_msg)."""
        try:
            fill_reachable_lengths(request, response, self.config)
        except PLANNING_ERRORS as exc:
            self._fill_error(response, exc)
        return response

    def _on_plan_fleet(self, request: PlanFleet.Request, response: PlanFleet.Response) -> PlanFleet.Response:
        """Plan a fleet's common arrival (refusals become error_code / error_msg; see ``fleet_service``)."""
        fleet_service.reset_response(response)
        cfg = self.config
        try:
            fleet = fleet_service.fleet_request(request, cfg)
            stamp = self._output_stamp(*(v.start.header.stamp for v in request.vehicles))
            if stamp is None:
                raise NoTimeSourceError(
                    "no time source: the clock reads 0 (no /clock yet) and the vehicles' start poses carry no stamp"
                )
            fleet_service.fill_plan_fleet(fleet, response, cfg, stamp)
        except PLANNING_ERRORS as exc:
            self._fill_error(response, exc)
        return response

    def _fill_error(self, response: Any, exc: Exception) -> None:
        response.error_code = convert.error_code(exc)
        response.error_msg = convert.error_text(exc)
        if isinstance(exc, InfeasibleArrivalError):
            response.feasible_times = convert.time_intervals_to_msg(exc.feasible_times)
        elif isinstance(exc, UnreachableLengthError):
            response.reachable = convert.intervals_to_msg(exc.reachable)
        if response.error_code != convert.ERROR_UNKNOWN:
            self.get_logger().info(f"request refused: {response.error_msg}")


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ccc_planner_node``: spin until SIGINT/SIGTERM; exit status 0 on a clean stop.

    Returns 1 (after a FATAL log line, no traceback) if a parameter's initial value is invalid.
    """
    node = executor = None
    status = 0
    try:
        rclpy.init(args=args)
        # the executor first: a signal after the node exists must not find a half-built executor
        executor = GuardedExecutor(UnexpectedErrors(rclpy.logging.get_logger(NODE_NAME)))
        node = CCCPlannerNode()
        node.warn_about_params_files(sys.argv if args is None else args)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidInputError, ParameterException) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f"invalid configuration: {exc}")
        status = 1
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down while the node was starting: that is a clean stop too
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the clean-up
        rclpy.try_shutdown()  # no callback publishes any more (see CCCPlannerNode._publish)
        if executor is not None:
            executor.shutdown(timeout_sec=STOP_TIMEOUT)
        if node is not None:
            node.wait_idle(STOP_TIMEOUT)
            node.destroy_node()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
