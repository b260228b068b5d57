"""The ``ccc_planner`` ROS 2 node: a thin shell that converts messages, calls the core and publishes.

Inputs (relative topics, reliable, volatile, depth 10):
    ``start_pose`` / ``initialpose`` (RViz 2D Pose Estimate), ``goal_pose`` (RViz 2D Goal Pose),
    ``desired_length`` (std_msgs/Float64, metres) or ``desired_arrival_time`` (std_msgs/Float64,
    seconds after the start pose's stamp; length = ``speed`` x time). The latest of the two wins.
Outputs (reliable, transient_local, depth 1, so late joiners get the last plan):
    ``path`` (nav_msgs/Path), ``changeover_markers`` (visualization_msgs/MarkerArray),
    ``trajectory`` (ccc_planner_msgs/CCCTrajectory); status on ``/diagnostics``.
Services: ``~/compute_path``, ``~/get_reachable_lengths`` (no topic side effects).

Time stamps (works under ``use_sim_time``): outputs are stamped with the node clock's *now*; while
that reads 0 (sim time, no /clock received yet) the newest non-zero stamp of the start/goal inputs
is used instead. If both are 0, topic-driven planning waits for the clock (polled on a steady
timer, every ``CLOCK_POLL_PERIOD`` s) and plans as soon as it runs; a service call in that state
is answered with UNKNOWN ("no time source"), since a single-threaded node cannot wait inside a
service callback. In arrival-time mode each Path pose is stamped with the time the vehicle
reaches it at ``speed``: start pose stamp (or, if that is 0, the output stamp) + s / speed.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from ccc_planner_msgs.msg import CCCTrajectory
from ccc_planner_msgs.srv import ComputePath, GetReachableLengths
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Header
from visualization_msgs.msg import MarkerArray

from ccc_planner import OBJECTIVES, plan_with_reachability, reachable_lengths
from ccc_planner.errors import InvalidInputError, UnreachableLengthError, format_intervals
from ccc_planner.geometry import Trajectory
from ccc_planner.ros import convert
from ccc_planner.sampling import sample_trajectory

NODE_NAME = "ccc_planner"
DIAGNOSTIC_NAME = "ccc_planner: planning"
#: A Path holds at most this many poses; longer paths are sampled more coarsely (and the
#: diagnostic says so) so that a huge desired length cannot exhaust memory.
MAX_PATH_POSES = 50_000
#: Steady-clock period (s) of the poll for a running clock while a plan waits for /clock.
CLOCK_POLL_PERIOD = 0.05
#: Period (s, node clock) of the /diagnostics heartbeat that repeats the last status.
DIAGNOSTIC_PERIOD = 1.0

INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: /diagnostics: reliable, volatile, depth 10, like the inputs (what diagnostic aggregators subscribe with).
DIAGNOSTICS_QOS = INPUT_QOS


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class ParamSpec:
    """A declared parameter: default, type, description and (for doubles) the closed range."""

    default: Any
    type_: int
    description: str
    range_: tuple[float, float] | None = None
    constraints: str = ""


PARAMETERS: dict[str, ParamSpec] = {
    "minimum_turning_radius": ParamSpec(
        1.0, ParameterType.PARAMETER_DOUBLE, "minimum turning radius r_min of the vehicle, metres (> 0)", (1e-6, 1e6)
    ),
    "path_resolution": ParamSpec(
        0.05, ParameterType.PARAMETER_DOUBLE, "arc-length step between Path poses, metres (> 0)", (1e-4, 1e3)
    ),
    "global_frame": ParamSpec(
        "",
        ParameterType.PARAMETER_STRING,
        "frame every input must be in; empty = start and goal only have to agree (nothing is transformed)",
        constraints="empty or a frame id without leading '/'",
    ),
    "objective": ParamSpec(
        "paper",
        ParameterType.PARAMETER_STRING,
        "which CCC path of the desired length to pick",
        constraints="one of: " + ", ".join(OBJECTIVES),
    ),
    "clear_on_failure": ParamSpec(
        True, ParameterType.PARAMETER_BOOL, "on a failed topic-driven plan publish an empty Path and a lone DELETEALL"
    ),
    "speed": ParamSpec(
        1.0,
        ParameterType.PARAMETER_DOUBLE,
        "constant vehicle speed, m/s (> 0): length = speed x desired_arrival_time, Path pose stamps",
        (1e-6, 1e3),
    ),
}

_TYPE_NAMES = {
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BOOL: "bool",
}


def _descriptor(name: str, spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(
        name=name, type=spec.type_, description=spec.description, additional_constraints=spec.constraints
    )
    if spec.range_ is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=spec.range_[0], to_value=spec.range_[1], step=0.0)]
    return desc


def parameter_problem(name: str, type_: int, value: Any) -> str | None:
    """Why ``value`` (of ParameterType ``type_``) is not acceptable for parameter ``name``; ``None`` if it is."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if type_ != spec.type_:
        return f"wrong type: expected {_TYPE_NAMES[spec.type_]}"
    if spec.type_ == ParameterType.PARAMETER_DOUBLE:
        lo, hi = spec.range_ or (0.0, math.inf)
        if not (math.isfinite(value) and value > 0.0 and lo <= value <= hi):
            return f"must be finite, > 0 and within [{lo:g}, {hi:g}]; got {value!r}"
    if name == "objective" and value not in OBJECTIVES:
        return f"must be one of {', '.join(OBJECTIVES)}; got {value!r}"
    if name == "global_frame":
        try:
            convert.validate_global_frame(value)
        except InvalidInputError as exc:
            return exc.reason
    return None


@dataclass(frozen=True)
class Config:
    """The node's planning configuration (always a validated, last-good set of parameter values)."""

    r_min: float
    path_resolution: float
    global_frame: str
    objective: str
    clear_on_failure: bool
    speed: float


# --------------------------------------------------------------------------- planning requests


@dataclass(frozen=True)
class Target:
    """What the vehicle should achieve: a length (metres) or an arrival time (seconds after the start stamp)."""

    kind: str  # "length" or "time"
    value: float


@dataclass(frozen=True)
class PlanResult:
    """A successful plan together with what is needed to publish it."""

    trajectory: Trajectory
    frame: str
    reachable: tuple[tuple[float, float], ...]
    target: Target
    start_stamp: TimeMsg


@dataclass(frozen=True)
class PlanOutputs:
    """The messages published for one plan; ``coarsened_step`` (m) is set if MAX_PATH_POSES forced a coarser Path."""

    path: Path | bytes  # bytes: the serialized Path (see convert.path_cdr)
    pose_count: int
    markers: MarkerArray
    trajectory: CCCTrajectory
    coarsened_step: float | None


def _stamp_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _time_msg(ns: int) -> TimeMsg:
    return TimeMsg(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def desired_length_of(target: Target, speed: float) -> float:
    """Validated desired length in metres of a target (time targets scale by ``speed`` m/s)."""
    if target.kind == "time":
        return speed * convert.positive_finite(target.value, "desired_arrival_time", "s")
    return convert.positive_finite(target.value, "desired_length", "m")


def plan_request(start: PoseStamped, goal: PoseStamped, target: Target, cfg: Config, objective: str) -> PlanResult:
    """Validate the inputs and plan; raises InvalidInputError / FrameMismatchError / UnreachableLengthError."""
    if objective not in OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}")
    start_pose, goal_pose, frame = convert.poses_from_stamped(start, goal, cfg.global_frame)
    length = desired_length_of(target, cfg.speed)
    try:
        traj, reach = plan_with_reachability(start_pose, goal_pose, length, r_min=cfg.r_min, objective=objective)
    except UnreachableLengthError as exc:
        if target.kind == "time":
            raise UnreachableLengthError(
                length, exc.reachable, what="arrival time", unit="s", scale=cfg.speed
            ) from None
        raise
    return PlanResult(traj, frame, tuple(reach.intervals), target, start.header.stamp)


# --------------------------------------------------------------------------- the node


class CCCPlannerNode(Node):
    """ROS 2 node ``ccc_planner``: plans CCC paths of a desired length from topics or services."""

    def __init__(self, **kwargs: Any) -> None:
        """Create the node; ``kwargs`` go to ``rclpy.node.Node`` (e.g. ``context``, ``parameter_overrides``).

        Raises:
            InvalidInputError: a parameter's initial value (e.g. from a params file) is invalid.
        """
        super().__init__(NODE_NAME, **kwargs)
        self._declare_parameters()
        self._start: PoseStamped | None = None
        self._goal: PoseStamped | None = None
        self._target: Target | None = None
        self._last_frame = ""
        self._clock_poll = None
        self._status = self._make_status(
            DiagnosticStatus.OK, "waiting for start_pose, goal_pose and desired_length", {}
        )

        # the topic's Path is written as CDR bytes when that encoding round-trips exactly through this middleware
        self._path_as_cdr = convert.path_cdr_is_exact()
        self._path_pub = self.create_publisher(Path, "path", LATCHED_QOS)
        self._marker_pub = self.create_publisher(MarkerArray, "changeover_markers", LATCHED_QOS)
        self._traj_pub = self.create_publisher(CCCTrajectory, "trajectory", LATCHED_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)

        self._subscribe(PoseStamped, "start_pose", self._on_start)
        self._subscribe(PoseWithCovarianceStamped, "initialpose", self._on_initialpose)
        self._subscribe(PoseStamped, "goal_pose", self._on_goal)
        self._subscribe(Float64, "desired_length", self._on_length)
        self._subscribe(Float64, "desired_arrival_time", self._on_arrival_time)

        self.create_service(ComputePath, "~/compute_path", self._on_compute_path)
        self.create_service(GetReachableLengths, "~/get_reachable_lengths", self._on_get_reachable_lengths)
        self._replan_guard = self.create_guard_condition(self._guarded(self._replan))
        self.create_timer(DIAGNOSTIC_PERIOD, self._guarded(self._publish_status))
        self.get_logger().info(
            f"ready: r_min={self.config.r_min:g} m, path_resolution={self.config.path_resolution:g} m, "
            f"objective={self.config.objective}, path serialized {'directly' if self._path_as_cdr else 'from messages'}"
        )

    # ----------------------------------------------------------------- parameters

    def _declare_parameters(self) -> None:
        for name, spec in PARAMETERS.items():
            self.declare_parameter(name, spec.default, _descriptor(name, spec))
            param = self.get_parameter(name)
            problem = parameter_problem(name, param.type_.value, param.value)
            if problem:
                raise InvalidInputError(name, param.value, problem)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if hasattr(self, "add_post_set_parameters_callback"):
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
            r_min=float(v["minimum_turning_radius"]),
            path_resolution=float(v["path_resolution"]),
            global_frame=str(v["global_frame"]),
            objective=str(v["objective"]),
            clear_on_failure=bool(v["clear_on_failure"]),
            speed=float(v["speed"]),
        )

    # ----------------------------------------------------------------- topic inputs

    def _subscribe(self, msg_type: type, topic: str, callback: Callable[[Any], None]) -> None:
        self.create_subscription(msg_type, topic, self._guarded(callback), INPUT_QOS)

    def _guarded(self, callback: Callable[..., None]) -> Callable[..., None]:
        """Wrap a callback so an unexpected exception is logged and reported (UNKNOWN), never propagated."""

        def run(*args: Any) -> None:
            try:
                callback(*args)
            except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
                self.get_logger().error(
                    f"unexpected error in {getattr(callback, '__name__', 'callback')}:\n{traceback.format_exc()}"
                )
                try:
                    self._set_status(
                        DiagnosticStatus.WARN, convert.error_text(exc), {"last_error": convert.error_text(exc)}
                    )
                except Exception:  # noqa: BLE001
                    pass

        return run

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
        stamps = [s for s in input_stamps if _stamp_ns(s) > 0]
        return max(stamps, key=_stamp_ns) if stamps else None

    def _replan(self) -> None:
        """Plan from the latest topic inputs and publish the plan or the failure."""
        if not self._inputs_complete():
            missing = [
                n
                for n, v in (
                    ("start_pose", self._start),
                    ("goal_pose", self._goal),
                    ("desired_length (or desired_arrival_time)", self._target),
                )
                if v is None
            ]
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
            outputs = self._plan_outputs(result, stamp, cfg)
        except Exception as exc:  # noqa: BLE001 - every failure is reported, none propagates
            self._publish_failure(exc, stamp, cfg)
            return
        self._publish_plan(result, outputs)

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

    def _plan_outputs(self, result: PlanResult, stamp: TimeMsg, cfg: Config) -> PlanOutputs:
        """Build every output message of a plan (nothing is published if one of them fails)."""
        header = Header(frame_id=result.frame, stamp=stamp)
        path, count, coarsened = self._path_msg(result, header, cfg, serialized=self._path_as_cdr)
        return PlanOutputs(
            path=path,
            pose_count=count,
            markers=convert.markers_from_trajectory(result.trajectory, header),
            trajectory=convert.trajectory_to_msg(result.trajectory, header),
            coarsened_step=coarsened,
        )

    def _publish_plan(self, result: PlanResult, out: PlanOutputs) -> None:
        self._path_pub.publish(out.path)
        self._marker_pub.publish(out.markers)
        self._traj_pub.publish(out.trajectory)
        self._last_frame = result.frame
        traj = result.trajectory
        values = self._plan_values(traj.word, traj.length, traj.desired_length, result.reachable, result.target)
        values["last_error"] = ""
        message = f"planned {traj.word} of length {traj.length:.6g} m"
        if out.coarsened_step:
            message += f" (Path sampled every {out.coarsened_step:.6g} m to stay within {MAX_PATH_POSES} poses)"
        self._set_status(DiagnosticStatus.OK, message, values)
        self.get_logger().info(f"{message} from {out.pose_count} poses in frame {result.frame!r}")

    def _publish_failure(self, exc: BaseException, stamp: TimeMsg, cfg: Config) -> None:
        text = convert.error_text(exc)
        if convert.error_code(exc) == convert.ERROR_UNKNOWN:
            self.get_logger().error(f"planning failed unexpectedly:\n{''.join(traceback.format_exception(exc))}")
        else:
            self.get_logger().warning(f"planning failed: {text}")
        reachable = getattr(exc, "reachable", ())
        values = {"reachable": format_intervals(reachable) if reachable else "", "last_error": text}
        self._set_status(DiagnosticStatus.WARN, text, values)
        if not cfg.clear_on_failure:
            return
        frame = self._failure_frame(cfg)
        header = Header(frame_id=frame, stamp=stamp)
        self._path_pub.publish(Path(header=header))
        self._marker_pub.publish(convert.clear_markers(header))
        self._traj_pub.publish(convert.cleared_trajectory_msg(header, self._requested_length(cfg), cfg.r_min))

    def _requested_length(self, cfg: Config) -> float:
        """The desired length in metres of the current topic target (NaN if none; may be invalid)."""
        if self._target is None:
            return math.nan
        return self._target.value * cfg.speed if self._target.kind == "time" else self._target.value

    def _failure_frame(self, cfg: Config) -> str:
        """Frame for the clearing messages: the last published one, else a valid input frame, else global_frame."""
        if self._last_frame:
            return self._last_frame
        for msg in (self._start, self._goal):
            frame = msg.header.frame_id if msg is not None else ""
            if frame and not frame.startswith("/"):
                return frame
        return cfg.global_frame

    def _path_msg(self, result: PlanResult, header: Header, cfg: Config, serialized: bool = False
                  ) -> tuple[Path | bytes, int, float | None]:
        """Sampled Path (as CDR bytes if ``serialized``), its pose count, and the coarsened step (metres)
        if MAX_PATH_POSES forced one."""
        traj = result.trajectory
        step = cfg.path_resolution
        coarsened = None
        if traj.length / step > MAX_PATH_POSES - 4:  # grid points + the two joins + the end
            step = coarsened = traj.length / (MAX_PATH_POSES - 4)
        samples = sample_trajectory(traj, step)
        stamps_ns = None
        if result.target.kind == "time":
            t0 = _stamp_ns(result.start_stamp) or _stamp_ns(header.stamp)
            stamps_ns = [t0 + round(float(s) / cfg.speed * 1e9) for s in samples.s]
        if serialized:
            stamps = None if stamps_ns is None else np.array(stamps_ns, dtype=np.int64)
            return convert.path_cdr(samples, header, stamps), len(samples.s), coarsened
        pose_stamps = None if stamps_ns is None else [_time_msg(ns) for ns in stamps_ns]
        return convert.path_from_samples(samples, header, pose_stamps), len(samples.s), coarsened

    # ----------------------------------------------------------------- diagnostics

    def _plan_values(
        self, word: str, length: float, desired: float, reachable: Sequence[tuple[float, float]], target: Target
    ) -> dict[str, str]:
        values = {
            "word": word,
            "length": repr(float(length)),
            "desired_length": repr(float(desired)),
            "reachable": format_intervals(reachable),
        }
        if target.kind == "time":
            values["desired_arrival_time"] = repr(float(target.value))
        return values

    def _make_status(self, level: bytes, message: str, values: dict[str, str]) -> DiagnosticStatus:
        keys = ("word", "length", "desired_length", "reachable", "last_error")
        merged = {k: "" for k in keys} | values
        return DiagnosticStatus(
            level=level,
            name=DIAGNOSTIC_NAME,
            message=message,
            hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=str(v)) for k, v in merged.items()],
        )

    def _set_status(self, level: bytes, message: str, values: dict[str, str]) -> None:
        self._status = self._make_status(level, message, values)
        self._publish_status()

    def _publish_status(self) -> None:
        """Publish the current status on /diagnostics (skipped while there is no time to stamp it with)."""
        stamp = self._output_stamp(*(m.header.stamp for m in (self._start, self._goal) if m is not None))
        if stamp is not None:
            self._diag_pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=[self._status]))

    # ----------------------------------------------------------------- services

    def _on_compute_path(self, request: ComputePath.Request, response: ComputePath.Response) -> ComputePath.Response:
        """Plan the requested path; never raises (errors become error_code / error_msg)."""
        cfg = self.config
        try:
            stamp = self._output_stamp(request.start.header.stamp, request.goal.header.stamp)
            if stamp is None:
                raise RuntimeError(
                    "no time source: the clock reads 0 (no /clock yet) and the request poses carry no stamp"
                )
            result = plan_request(
                request.start,
                request.goal,
                Target("length", request.desired_length),
                cfg,
                request.objective or cfg.objective,
            )
            header = Header(frame_id=result.frame, stamp=stamp)
            response.path, _, _ = self._path_msg(result, header, cfg)
            response.trajectory = convert.trajectory_to_msg(result.trajectory, header)
            response.reachable = convert.intervals_to_msg(result.reachable)
            response.error_code = convert.ERROR_NONE
        except Exception as exc:  # noqa: BLE001 - a service must always answer
            self._fill_error(response, exc, "compute_path")
        return response

    def _on_get_reachable_lengths(
        self, request: GetReachableLengths.Request, response: GetReachableLengths.Response
    ) -> GetReachableLengths.Response:
        """Reachable-length set of a start/goal pair; never raises."""
        cfg = self.config
        try:
            start, goal, _ = convert.poses_from_stamped(request.start, request.goal, cfg.global_frame)
            r_min = cfg.r_min if request.r_min == 0.0 else convert.positive_finite(request.r_min, "r_min", "m")
            reach = reachable_lengths(start, goal, r_min=r_min)
            response.reachability_class = str(reach.reachability_class)
            response.sets = [str(s) for s in reach.sets]
            shortest = reach.shortest
            response.shortest_length = math.nan if shortest is None else float(shortest.length)
            response.shortest_word = "" if shortest is None else str(shortest.word)
            response.l1 = math.nan if reach.l1 is None else float(reach.l1)
            response.l2 = math.nan if reach.l2 is None else float(reach.l2)
            response.reachable = convert.intervals_to_msg(reach.intervals)
            response.error_code = convert.ERROR_NONE
        except Exception as exc:  # noqa: BLE001 - a service must always answer
            self._fill_error(response, exc, "get_reachable_lengths")
        return response

    def _fill_error(self, response: Any, exc: BaseException, service: str) -> None:
        response.error_code = convert.error_code(exc)
        response.error_msg = convert.error_text(exc)
        if isinstance(exc, UnreachableLengthError):
            response.reachable = convert.intervals_to_msg(exc.reachable)
        if response.error_code == convert.ERROR_UNKNOWN:
            self.get_logger().error(f"{service} failed unexpectedly:\n{''.join(traceback.format_exception(exc))}")
        else:
            self.get_logger().info(f"{service} refused: {response.error_msg}")


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ccc_planner_node``: spin until SIGINT/SIGTERM; exit status 0 on a clean stop.

    Returns 1 (after a FATAL log line, no traceback) if a parameter's initial value is invalid.
    """
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        # the executor first: a signal after the node exists must not find a half-built executor
        executor = SingleThreadedExecutor()
        node = CCCPlannerNode()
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
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
