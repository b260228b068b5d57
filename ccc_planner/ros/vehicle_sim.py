"""``ccc_vehicle_sim``: a kinematic vehicle that drives the latest ``path`` by its pose stamps and publishes ``odom``.

A thin ROS shell around :class:`ccc_planner.tracking.Follower` (the kinematics, see that module):

* ``path`` (nav_msgs/Path, reliable, transient_local, depth 1, as the planner publishes it): the vehicle
  follows the latest one by arc length, on the schedule of its pose stamps; a Path whose poses all share
  one stamp (the planner's length mode) or have none is driven at ``speed``. A new Path replaces the old
  one and is joined at its point nearest the vehicle (a warning when that is more than ``join_tolerance``
  away, or the heading there differs by more than ``JOIN_HEADING_TOLERANCE``); an empty Path (the
  planner's ``clear_on_failure``) stops the vehicle where it is. A Path that cannot be driven (stamps going
  back, a bad quaternion, ...) is refused with a warning naming the value, and the old one is kept.
* ``trajectory`` (ccc_planner_msgs/CCCTrajectory, same QoS): when one with the Path's header describes the
  same curve (every pose within ``TRAJECTORY_MATCH_TOLERANCE``), positions and headings come from its exact
  arcs instead of the interpolated poses.
* ``odom`` (nav_msgs/Odometry, reliable, volatile, depth 10, so best-effort subscribers match too) every
  1/``rate`` s of ROS time: pose, twist.linear.x = speed along the path (m/s), twist.angular.z = speed x
  curvature (rad/s), header stamp = ROS time now, covariances 0. Before the first Path it is published only
  when ``initial_pose`` is set; never at time 0 (sim time before the first ``/clock``).
* With ``publish_clock`` the simulator's time is its own: it starts at 0 and runs ``time_scale`` sim seconds
  per wall second, published on ``/clock`` at ``clock_rate`` wall Hz (``use_sim_time`` is then ignored for
  its own stamps; the other nodes set ``use_sim_time:=true``).

Parameters are declared with descriptors and ranges; a refused value leaves the old one in place with the
reason in the SetParametersResult. Exit status 0 on SIGINT/SIGTERM, 1 for an invalid start-up value.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from ccc_planner_msgs.msg import CCCTrajectory
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from ccc_planner.errors import InvalidInputError
from ccc_planner.geometry import Pose
from ccc_planner.ros import convert
from ccc_planner.ros.parameters import integer_as_double
from ccc_planner.ros.runtime import try_shutdown_quietly
from ccc_planner.tracking import NS_PER_S, Curve, Follower

NODE_NAME = "ccc_vehicle_sim"
#: Odometry frame before the first Path when ``frame_id`` is empty.
FALLBACK_FRAME = "odom"
#: A trajectory describes the Path's curve if every pose is within this (metres, relative to max(1, length)).
TRAJECTORY_MATCH_TOLERANCE = 1e-6
#: A join whose heading differs from the vehicle's by more than this (radians) is warned about.
JOIN_HEADING_TOLERANCE = 0.1

PATH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
ODOM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

_DOUBLE = ParameterType.PARAMETER_DOUBLE
_STRING = ParameterType.PARAMETER_STRING
_BOOL = ParameterType.PARAMETER_BOOL
_DOUBLE_ARRAY = ParameterType.PARAMETER_DOUBLE_ARRAY

#: name: (default, type, description, closed range or None, read only, must be > 0)
PARAMETERS: dict[str, tuple[Any, int, str, tuple[float, float] | None, bool, bool]] = {
    "rate": (50.0, _DOUBLE, "odometry rate, Hz of ROS time", (0.0, 1000.0), False, True),
    "initial_pose": (None, _DOUBLE_ARRAY, "[x m, y m, yaw rad] before the first path; unset: the first path's "
                                          "start (no odometry until then)", None, True, False),
    "frame_id": ("", _STRING, "odometry header frame; empty: the path's frame", None, False, False),
    "child_frame_id": ("base_link", _STRING, "odometry child frame", None, False, False),
    "speed": (1.0, _DOUBLE, "m/s on paths without pose stamps", (0.0, 1000.0), False, True),
    "speed_scale": (1.0, _DOUBLE, "driven speed / scheduled speed (e.g. 0.97)", (0.0, 10.0), False, True),
    "stall_at": (0.0, _DOUBLE, "stall start, s of ROS time after the first path's first stamp", (0.0, 1e9),
                 False, False),
    "stall_duration": (0.0, _DOUBLE, "stall length, s of ROS time (0: no stall)", (0.0, 1e9), False, False),
    "join_tolerance": (0.05, _DOUBLE, "warn when a new path's nearest point is farther than this, m", (0.0, 1e9),
                       False, False),
    "publish_clock": (False, _BOOL, "publish /clock (sim time starting at 0) and use it", None, True, False),
    "time_scale": (1.0, _DOUBLE, "sim seconds per wall second with publish_clock", (0.0, 1000.0), False, True),
    "clock_rate": (100.0, _DOUBLE, "/clock messages per wall second with publish_clock", (0.0, 1000.0), True, True),
}


def _descriptor(name: str) -> ParameterDescriptor:
    _, type_, text, range_, read_only, positive = PARAMETERS[name]
    desc = ParameterDescriptor(name=name, type=type_, description=text, read_only=read_only)
    if range_ is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=range_[0], to_value=range_[1], step=0.0)]
        desc.additional_constraints = ("> 0; " if positive else "") + "an integer is accepted as a double"
    return desc


def _as_declared_type(param: Parameter) -> Parameter:
    """An INTEGER (array) for a double (array) parameter as the same DOUBLE (array)."""
    spec = PARAMETERS.get(param.name)
    return param if spec is None else integer_as_double(param, spec[1])


def parameter_problem(name: str, value: Any) -> str | None:
    """Why ``value`` is refused for parameter ``name`` (beyond rclpy's type and range checks); ``None`` if fine."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    expected = _TYPE_NAMES[spec[1]]
    if not _has_type(value, spec[1]):
        return f"wrong type: expected {expected}; got {value!r}"
    if spec[5] and not (isinstance(value, float) and math.isfinite(value) and value > 0.0):
        return f"must be > 0; got {value!r}"
    if name == "frame_id" and value != "":
        return _frame_problem(value)
    if name == "child_frame_id":
        return _frame_problem(value)
    if name == "initial_pose" and value is not None:
        values = list(value)
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            return f"must be three finite numbers [x m, y m, yaw rad]; got {values!r}"
    return None


_TYPE_NAMES = {_DOUBLE: "double (an integer is accepted)", _STRING: "string", _BOOL: "bool",
               _DOUBLE_ARRAY: "double array"}


def _has_type(value: Any, type_: int) -> bool:
    if type_ == _DOUBLE:
        return isinstance(value, float)
    if type_ == _STRING:
        return isinstance(value, str)
    if type_ == _BOOL:
        return isinstance(value, bool)
    return value is None or (not isinstance(value, (str, bytes)) and all(isinstance(v, float) for v in value))


def _frame_problem(frame: str) -> str | None:
    try:
        convert.validate_frame_id(frame, "frame")
    except InvalidInputError as exc:
        return exc.reason
    return None


class SimClock:
    """Sim time (ns) starting at 0, advancing ``scale`` sim seconds per second of the steady clock."""

    def __init__(self, scale: float) -> None:
        self._scale = scale
        self._wall_anchor = time.monotonic_ns()
        self._sim_anchor = 0

    def now_ns(self) -> int:
        """Sim time now, ns."""
        return self._sim_anchor + round((time.monotonic_ns() - self._wall_anchor) * self._scale)

    def set_scale(self, scale: float) -> None:
        """Run at ``scale`` from now on (sim time stays continuous)."""
        self._sim_anchor, self._wall_anchor = self.now_ns(), time.monotonic_ns()
        self._scale = scale


def path_poses(msg: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """x, y (m), yaw (rad) and stamps (ns) of a Path's poses, checked by the rules of
    :func:`ccc_planner.ros.convert.pose_from_msg` (vectorised; the poses near or beyond a tolerance go through
    it one by one). Raises InvalidInputError for a non-finite position or a refused orientation."""
    poses = [stamped.pose for stamped in msg.poses]
    raw = np.array([(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
                     p.orientation.w) for p in poses], dtype=float).reshape(-1, 7)
    stamps = [int(stamped.header.stamp.sec) * NS_PER_S + int(stamped.header.stamp.nanosec) for stamped in msg.poses]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # the poses it flags are checked below
        q = raw[:, 3:]
        norm2 = np.sum(q * q, axis=1)
        unit = q / np.sqrt(norm2)[:, None]
        tilt = 2.0 * np.arcsin(np.minimum(1.0, np.hypot(unit[:, 0], unit[:, 1])))
        clearly_fine = (np.all(np.isfinite(raw), axis=1)
                        & (np.abs(norm2 - 1.0) < 0.5 * convert.QUATERNION_NORM2_TOLERANCE)
                        & (tilt < 0.5 * convert.PLANAR_TILT_TOLERANCE))
        x, y, z, w = unit[:, 0], unit[:, 1], unit[:, 2], unit[:, 3]
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    for i in np.flatnonzero(~clearly_fine):  # raises for the first refused pose
        yaw[i] = convert.pose_from_msg(poses[i], f"poses[{i}].pose").theta
    return raw[:, 0].copy(), raw[:, 1].copy(), yaw, stamps


def trajectory_curve(msg: CCCTrajectory) -> Curve:
    """The exact curve of a CCCTrajectory message (signed_radius 0 = straight)."""
    if not msg.segments:
        raise InvalidInputError("trajectory.segments", [], "empty (no plan)")
    last = msg.segments[-1]
    return Curve.from_pieces(
        [(s.start_x, s.start_y, s.start_heading) for s in msg.segments],
        [0.0 if s.signed_radius == 0.0 else 1.0 / s.signed_radius for s in msg.segments],
        [s.length for s in msg.segments],
        Pose(last.end_x, last.end_y, last.end_heading),
    )


def same_curve(exact: Curve, sampled: Curve) -> bool:
    """Whether ``exact`` passes through every pose of ``sampled`` at the same arc length (and ends with it),
    within ``TRAJECTORY_MATCH_TOLERANCE``."""
    tol = TRAJECTORY_MATCH_TOLERANCE * max(1.0, sampled.length)
    if abs(exact.length - sampled.length) > tol:
        return False
    s = sampled.offsets * (exact.length / sampled.length) if sampled.length > 0 else sampled.offsets
    ex, ey, _, _ = exact.poses_at(s)
    px, py, _, _ = sampled.poses_at(sampled.offsets)
    return bool(np.max(np.hypot(ex - px, ey - py)) <= tol)


def _same_header(a: Any, b: Any) -> bool:
    return a.frame_id == b.frame_id and a.stamp.sec == b.stamp.sec and a.stamp.nanosec == b.stamp.nanosec


class VehicleSimNode(Node):
    """The simulator node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        """``kwargs`` go to ``rclpy.node.Node`` (e.g. ``context``, ``namespace``, ``parameter_overrides``).

        Raises:
            InvalidInputError: an invalid start-up parameter value (named, with the reason).
        """
        super().__init__(NODE_NAME, **kwargs)
        try:
            values = self._declare_parameters()
        except (InvalidInputError, ParameterException):
            self.destroy_node()  # nothing half-built stays in the context
            raise
        self._frame_id: str = values["frame_id"]
        self._child_frame_id: str = values["child_frame_id"]
        self._join_tolerance: float = values["join_tolerance"]
        self._time_scale: float = values["time_scale"]
        self._stall: tuple[float, float] = (values["stall_at"], values["stall_duration"])
        initial = values["initial_pose"]
        self._follower = Follower(None if initial is None else Pose(*initial), values["speed"],
                                  values["speed_scale"], values["stall_at"], values["stall_duration"])
        self._sim_clock = SimClock(values["time_scale"]) if values["publish_clock"] else None
        self._path_frame: str | None = None
        self._path_header: Any = None
        self._path_sampled: Curve | None = None
        self._path_is_exact = False
        self._pending_path: Path | None = None
        self._trajectory: CCCTrajectory | None = None
        self._odom = Odometry()
        self._odom_pub = self.create_publisher(Odometry, "odom", ODOM_QOS)
        self.create_subscription(Path, "path", self._on_path, PATH_QOS)
        self.create_subscription(CCCTrajectory, "trajectory", self._on_trajectory, PATH_QOS)
        self._rate = values["rate"]
        if self._sim_clock is None:
            self._clock_pub = None
            self._odom_timer = self.create_timer(1.0 / self._rate, self._publish_odom)
        else:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
            self.create_timer(1.0 / values["clock_rate"], self._publish_clock, clock=steady)
            self._odom_timer = self.create_timer(self._odom_period(values["time_scale"]), self._publish_odom,
                                                 clock=steady)
        self.add_pre_set_parameters_callback(lambda params: [_as_declared_type(p) for p in params])
        self.add_on_set_parameters_callback(self._on_set_parameters)
        clock_text = f"publishing /clock at time scale {values['time_scale']:g}" if self._sim_clock else "ROS time"
        self.get_logger().info(f"vehicle simulator ready: odom at {self._rate:g} Hz, {clock_text}")

    def _declare_parameters(self) -> dict[str, Any]:
        # rclpy gives no public view of the start-up overrides; an INTEGER one for a double becomes a double
        overrides = getattr(self, "_parameter_overrides", {})
        values = {}
        for name, (default, type_, *_rest) in PARAMETERS.items():
            override = overrides.get(name)
            value = default if override is None else _as_declared_type(override).value
            problem = parameter_problem(name, value)
            if problem is not None:
                raise InvalidInputError(name, value, problem)
            initial = Parameter.Type.DOUBLE_ARRAY if value is None and type_ == _DOUBLE_ARRAY else value
            values[name] = self.declare_parameter(name, initial, _descriptor(name), ignore_override=True).value
        return values

    def _odom_period(self, time_scale: float) -> float:
        """Wall seconds between odometry messages with publish_clock (``rate`` Hz of sim time)."""
        return 1.0 / (self._rate * time_scale)

    def now_ns(self) -> int:
        """The simulator's ROS time, ns (its own sim clock with publish_clock)."""
        return self._sim_clock.now_ns() if self._sim_clock is not None else self.get_clock().now().nanoseconds

    # ------------------------------------------------------------------ parameters

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            problem = parameter_problem(p.name, p.value)
            if problem is not None:
                return SetParametersResult(successful=False, reason=f"{p.name}: {problem}")
        now = self.now_ns()
        for p in params:
            self._apply(p.name, p.value, now)
        return SetParametersResult(successful=True)

    def _apply(self, name: str, value: Any, now_ns: int) -> None:
        follower = self._follower
        if name == "rate":
            self._rate = value
            self._odom_timer.timer_period_ns = round(NS_PER_S / value if self._sim_clock is None
                                                     else NS_PER_S * self._odom_period(self._time_scale))
        elif name == "speed_scale":
            follower.set_speed_scale(value, now_ns)
        elif name in ("stall_at", "stall_duration"):
            self._stall = (value, self._stall[1]) if name == "stall_at" else (self._stall[0], value)
            follower.set_stall(*self._stall, now_ns)
        elif name == "speed":
            follower.set_speed(value, now_ns)
        elif name == "frame_id":
            self._frame_id = value
        elif name == "child_frame_id":
            self._child_frame_id = value
        elif name == "join_tolerance":
            self._join_tolerance = value
        elif name == "time_scale":
            self._time_scale = value
            if self._sim_clock is not None:
                self._sim_clock.set_scale(value)
                self._odom_timer.timer_period_ns = round(NS_PER_S * self._odom_period(value))

    # ------------------------------------------------------------------ inputs

    def _on_path(self, msg: Path) -> None:
        now = self.now_ns()
        if now <= 0:  # sim time before the first /clock: schedules need a time
            self._pending_path = msg
            return
        self._follow(msg, now)

    def _follow(self, msg: Path, now_ns: int) -> None:
        if not msg.poses:
            self._follower.hold(now_ns)
            self._path_sampled = None
            self.get_logger().info("empty path: stopping where the vehicle is")
            return
        try:
            convert.validate_frame_id(msg.header.frame_id, "path.header.frame_id")
            xs, ys, yaws, stamps = path_poses(msg)
            if len(xs) < 2:
                raise InvalidInputError("path.poses", len(xs), "a path to drive needs two or more poses")
            sampled = Curve.from_poses(xs, ys, yaws)
            if sampled.length <= 0.0:
                raise InvalidInputError("path.poses", len(xs), "all poses are at one point (length 0)")
            exact = self._matching_trajectory(msg.header, sampled)
            shared_stamp = all(t == stamps[0] for t in stamps)
            join = self._follower.follow(exact or sampled, sampled.offsets, None if shared_stamp else stamps, now_ns)
        except InvalidInputError as exc:
            self.get_logger().warning(f"path refused, keeping the previous one: {exc}")
            return
        self._path_frame, self._path_header, self._path_sampled = msg.header.frame_id, msg.header, sampled
        self._path_is_exact = exact is not None
        if join.distance > self._join_tolerance or abs(join.heading_difference) > JOIN_HEADING_TOLERANCE:
            self.get_logger().warning(
                f"the new path passes {join.distance:.6g} m from the vehicle (join_tolerance {self._join_tolerance:g} "
                f"m), heading differing by {join.heading_difference:.6g} rad: following it from its nearest point, "
                f"s = {join.arc_length:.6g} m of {sampled.length:.6g} m")
        schedule = "at speed" if shared_stamp else "by its stamps"
        self.get_logger().info(f"following a path of {len(xs)} poses, {sampled.length:.6g} m, {schedule}, "
                               f"{'exact arcs' if exact else 'interpolated poses'}")

    def _matching_trajectory(self, header: Any, sampled: Curve) -> Curve | None:
        traj = self._trajectory
        if traj is None or not _same_header(traj.header, header) or not traj.segments:
            return None
        try:
            exact = trajectory_curve(traj)
        except InvalidInputError:
            return None
        return exact if same_curve(exact, sampled) else None

    def _on_trajectory(self, msg: CCCTrajectory) -> None:
        self._trajectory = msg
        if self._path_sampled is None or self._path_is_exact or not _same_header(msg.header, self._path_header):
            return
        exact = self._matching_trajectory(self._path_header, self._path_sampled)
        if exact is not None:
            self._follower.replace_curve(exact)
            self._path_is_exact = True

    # ------------------------------------------------------------------ outputs

    def _publish_clock(self) -> None:
        assert self._sim_clock is not None and self._clock_pub is not None
        ns = self._sim_clock.now_ns()
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = ns // NS_PER_S, ns % NS_PER_S
        self._clock_pub.publish(msg)

    def _publish_odom(self) -> None:
        now = self.now_ns()
        if now <= 0:
            return
        if self._pending_path is not None:
            pending, self._pending_path = self._pending_path, None
            self._follow(pending, now)
        state = self._follower.state_at(now)
        if state is None:
            return
        msg = self._odom
        msg.header.stamp.sec, msg.header.stamp.nanosec = now // NS_PER_S, now % NS_PER_S
        msg.header.frame_id = self._frame_id or self._path_frame or FALLBACK_FRAME
        msg.child_frame_id = self._child_frame_id
        msg.pose.pose.position.x, msg.pose.pose.position.y = state.pose.x, state.pose.y
        msg.pose.pose.orientation = convert.quaternion_from_yaw(state.pose.theta)
        msg.twist.twist.linear.x = state.speed
        msg.twist.twist.angular.z = state.yaw_rate
        self._odom_pub.publish(msg)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``ccc_vehicle_sim``: spin until SIGINT/SIGTERM (status 0); 1 for an invalid start-up value."""
    try:
        return _run(args)
    except KeyboardInterrupt:  # the Python-level part of a SIGINT that already stopped the start (node.main)
        try_shutdown_quietly()
        return 0


def _run(args: Sequence[str] | None) -> int:
    node = None
    status = 0
    try:
        rclpy.init(args=args)
        node = VehicleSimNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidInputError, ParameterException) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f"invalid configuration: {exc}")
        status = 1
    except rclpy_implementation.RCLError:
        if rclpy.ok():
            raise
        # a signal shut the context down while the executor built its wait set: a clean stop too
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the clean-up
        if node is not None:
            node.destroy_node()
        try_shutdown_quietly()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
