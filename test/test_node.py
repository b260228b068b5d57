"""In-process tests of the ccc_planner node: topics, services, bad input, parameters, QoS, sim time.

Every planner node runs in its own namespace inside one module-wide Context (see ros_helpers), spun by a
SingleThreadedExecutor in a background thread; the test thread publishes, calls and waits with timeouts.
"""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from ccc_planner_msgs.srv import ComputePath, GetReachableLengths  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rcl_interfaces.msg import Parameter as RclParameter  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy  # noqa: E402
from ros_helpers import (  # noqa: E402
    VOLATILE_QOS,
    RosEnv,
    TrajectoryView,
    check_path_from_inputs,
    check_sampled_path,
    pose_msg,
    pose_tuple,
    stamp_ns,
    unique_namespace,
    wait_for,
    wait_for_publishers,
)
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64, Header  # noqa: E402
from validator import assert_valid_path  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402
from ccc_planner.arrival import ArrivalSettings  # noqa: E402
from ccc_planner.errors import InvalidInputError, format_intervals  # noqa: E402
from ccc_planner.ros import node as node_module  # noqa: E402
from ccc_planner.ros import planning as planning_module  # noqa: E402
from ccc_planner.ros.node import DIAGNOSTIC_NAME, CCCPlannerNode  # noqa: E402

pytestmark = pytest.mark.ros

R = ComputePath.Response
START = (0.0, 0.0, 0.0)
GOAL = (3.0, 2.0, math.pi / 2)
STEP = 0.05


def reachable_length(start: tuple = START, goal: tuple = GOAL, r_min: float = 1.0, extra: float = 3.0) -> float:
    """A length (m) in the unbounded reachable interval: its lower end + ``extra``."""
    return reachable_lengths(start, goal, r_min).intervals[-1][0] + extra


LENGTH = reachable_length()


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


class Planner:
    """A planner node under test in a unique namespace, with probe publishers and collectors around it."""

    def __init__(self, ros: RosEnv, params: dict | None = None, sim_time: bool = False) -> None:
        self.ros = ros
        self.ns = unique_namespace()
        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        if sim_time:
            overrides.append(Parameter("use_sim_time", value=True))
        # the node's /clock is remapped into its namespace: no other test's clock can reach it
        self.clock_topic = f"{self.ns}/clock"
        self.node = CCCPlannerNode(
            context=ros.context,
            namespace=self.ns,
            parameter_overrides=overrides,
            cli_args=["--ros-args", "-r", f"/clock:={self.clock_topic}"],
        )
        ros.add_node(self.node)
        self.fqn = self.node.get_fully_qualified_name()
        self.path = ros.collect(Path, f"{self.ns}/path")
        self.markers = ros.collect(MarkerArray, f"{self.ns}/changeover_markers")
        self.traj = ros.collect(CCCTrajectory, f"{self.ns}/trajectory")
        self.diag = ros.collect(DiagnosticArray, "/diagnostics", VOLATILE_QOS)
        for c in (self.path, self.markers, self.traj, self.diag):
            assert wait_for_publishers(c.subscription)
        self._pubs: dict[str, object] = {}
        # everything sent and every accepted r_min / path_resolution, for the audit of received Paths
        self.sent_starts: list[tuple] = []
        self.sent_goals: list[tuple] = []
        self.sent_lengths: list[float] = []
        cfg = self.node.config
        self.r_mins, self.steps = [cfg.r_min], [cfg.path_resolution]
        self.node.add_post_set_parameters_callback(self._record_parameters)

    def _record_parameters(self, params: list[Parameter]) -> None:
        cfg = self.node.config
        self.r_mins.append(cfg.r_min)
        self.steps.append(cfg.path_resolution)

    def _record(self, topic: str, msg: object) -> None:
        if topic in ("start_pose", "initialpose", "goal_pose"):
            stamped = msg if isinstance(msg, PoseStamped) else PoseStamped(header=msg.header, pose=msg.pose.pose)
            pose = pose_tuple(stamped)
            if pose is not None:
                (self.sent_goals if topic == "goal_pose" else self.sent_starts).append(pose)
        elif topic == "desired_length":
            self.sent_lengths.append(msg.data)
        elif topic == "desired_arrival_time":
            self.sent_lengths.append(msg.data * self.node.config.speed)

    def pub(self, topic: str, msg: object) -> None:
        """Publish ``msg`` on the node's relative ``topic`` (publisher created and matched on first use)."""
        if topic not in self._pubs:
            msg_type = type(msg)
            self._pubs[topic] = self.ros.publisher(msg_type, f"{self.ns}/{topic}")
        self._record(topic, msg)
        self._pubs[topic].publish(msg)

    def audit_paths(self) -> int:
        """Check every non-empty Path received so far (start, goal, desired length within the sampling bound,
        heading orientations) against the inputs sent; returns how many were checked."""
        checked = 0
        for path in self.path.snapshot():
            if path.poses:
                check_path_from_inputs(
                    path, self.sent_starts, self.sent_goals, self.sent_lengths, min(self.r_mins), max(self.steps)
                )
                checked += 1
        return checked

    def send(
        self, start: PoseStamped | None = None, goal: PoseStamped | None = None, length: float | None = None
    ) -> None:
        """Publish whichever of start, goal and length are given."""
        if start is not None:
            self.pub("start_pose", start)
        if goal is not None:
            self.pub("goal_pose", goal)
        if length is not None:
            self.pub("desired_length", Float64(data=float(length)))

    def status(self, predicate=lambda s: True, after: int = 0) -> DiagnosticStatus:
        """The first of this node's diagnostic statuses (from message index ``after``) matching ``predicate``."""

        def mine(arr: DiagnosticArray) -> bool:
            return any(s.hardware_id == self.fqn and predicate(s) for s in arr.status)

        arr = self.diag.wait_for(mine, after=after)
        return next(s for s in arr.status if s.hardware_id == self.fqn and predicate(s))

    def wait_plan(self, length: float, after: int = 0) -> tuple[Path, MarkerArray, CCCTrajectory]:
        """Wait for a path, markers and trajectory of the given desired length (metres)."""
        traj = self.traj.wait_for(lambda m: m.segments and abs(m.desired_length - length) < 1e-9, after=after)
        path = self.path.wait_for(lambda m: m.poses and stamp_ns(m.header.stamp) == stamp_ns(traj.header.stamp))
        markers = self.markers.wait_for(
            lambda m: len(m.markers) > 1 and stamp_ns(m.markers[0].header.stamp) == stamp_ns(traj.header.stamp)
        )
        return path, markers, traj

    def close(self) -> None:
        """Audit every received Path, then destroy the planner node and this harness's probe entities."""
        try:
            self.audit_paths()
        finally:
            self._destroy()

    def _destroy(self) -> None:
        probe = self.ros.probe

        def destroy() -> None:
            for c in (self.path, self.markers, self.traj, self.diag):
                probe.destroy_subscription(c.subscription)
            for pub in self._pubs.values():
                probe.destroy_publisher(pub)

        self.ros.run_in_executor(destroy)
        self.ros.remove_node(self.node)


@pytest.fixture
def planner(ros):
    p = Planner(ros)
    yield p
    p.close()


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def check_plan(
    path: Path,
    markers: MarkerArray,
    traj: CCCTrajectory,
    start: tuple,
    goal: tuple,
    length: float,
    r_min: float = 1.0,
    frame: str = "map",
    step: float = STEP,
) -> None:
    """Full check of one plan: sampled path, validator on the trajectory, markers."""
    check_sampled_path(path, start, goal, length, r_min, step, frame)
    assert traj.header.frame_id == frame and traj.r_min == r_min
    assert_valid_path(TrajectoryView(traj), start, goal, length, r_min, tol=1e-9)
    first = markers.markers[0]
    assert first.action == Marker.DELETEALL and first.ns == ""
    spheres = [m for m in markers.markers[1:] if m.ns == "changeover_points"]
    circles = [m for m in markers.markers[1:] if m.ns == "circles"]
    assert len(spheres) == len(traj.changeover_points)
    assert all(m.type == Marker.SPHERE and m.action == Marker.ADD for m in spheres)
    assert len(circles) == sum(1 for s in traj.segments if s.signed_radius != 0.0)
    assert all(m.header.frame_id == frame for m in markers.markers)


# --------------------------------------------------------------------------- topics


@pytest.mark.parametrize(
    ("start", "goal", "extra"),
    [
        (START, GOAL, 3.0),
        ((1.0, -2.0, 0.5), (1.5, -1.0, -2.5), 0.7),  # close poses: a CCC path
        ((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), 6.0),
    ],
)
def test_topics_plan_valid_path(planner: Planner, start: tuple, goal: tuple, extra: float) -> None:
    length = reachable_length(start, goal, extra=extra)
    planner.send(pose_msg(*start), pose_msg(*goal), length)
    path, markers, traj = planner.wait_plan(length)
    check_plan(path, markers, traj, start, goal, length)
    st = planner.status(lambda s: s.level == DiagnosticStatus.OK and values(s)["word"])
    v = values(st)
    assert st.name == DIAGNOSTIC_NAME
    assert v["word"] == traj.word and float(v["length"]) == pytest.approx(length)
    assert (
        float(v["desired_length"]) == length
        and v["reachable"] == format_intervals(reachable_lengths(start, goal, 1.0).intervals)
        and v["last_error"] == ""
    )


def test_every_new_input_replans(planner: Planner) -> None:
    planner.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
    planner.wait_plan(LENGTH)
    longer = LENGTH + 2.5
    planner.send(length=longer)
    check_plan(*planner.wait_plan(longer), START, GOAL, longer)
    new_goal = (4.0, 3.0, 1.0)
    n = len(planner.traj.snapshot())
    planner.send(goal=pose_msg(*new_goal))
    traj = planner.traj.wait_for(lambda m: m.segments and m.segments[-1].end_x == pytest.approx(4.0), after=n)
    assert_valid_path(TrajectoryView(traj), START, new_goal, longer, 1.0)
    new_start = (-1.0, 0.5, 2.0)
    n = len(planner.traj.snapshot())
    estimate = PoseWithCovarianceStamped(header=pose_msg(*new_start).header)
    estimate.pose.pose = pose_msg(*new_start).pose
    planner.pub("initialpose", estimate)
    traj = planner.traj.wait_for(lambda m: m.segments and m.segments[0].start_x == -1.0, after=n)
    assert_valid_path(TrajectoryView(traj), new_start, new_goal, longer, 1.0)
    path = planner.path.wait_for(lambda m: m.poses and stamp_ns(m.header.stamp) == stamp_ns(traj.header.stamp))
    check_sampled_path(path, new_start, new_goal, longer, 1.0, STEP, "map")
    assert planner.audit_paths() >= 4  # one Path per input once all were known


def test_path_audit_rejects_a_wrong_path(service_planner: Planner) -> None:
    """The shared checker every received Path goes through does catch a wrong start, goal or length."""
    resp = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH))
    start, goal = (*START, "map"), (*GOAL, "map")
    assert check_path_from_inputs(resp.path, [start], [goal], [LENGTH + 1.0, LENGTH], 1.0, STEP)[2] == LENGTH
    for bad in (
        ([(0.1, 0.0, 0.0, "map")], [goal], [LENGTH]),
        ([start], [(3.0, 2.0, 0.0, "map")], [LENGTH]),
        ([start], [goal], [LENGTH + 0.01]),
        ([start], [goal], [LENGTH - 0.01]),
        ([(*START, "odom")], [(*GOAL, "odom")], [LENGTH]),
    ):
        with pytest.raises(AssertionError, match="matches none"):
            check_path_from_inputs(resp.path, *bad, 1.0, STEP)


def test_waiting_status_before_inputs_complete(planner: Planner) -> None:
    planner.send(goal=pose_msg(*GOAL))
    st = planner.status(lambda s: "start_pose" in s.message and "goal_pose" not in s.message)
    assert st.level == DiagnosticStatus.OK and "desired_length" in st.message


def test_qos_volatile_inputs_and_late_subscriber_gets_latched_plan(ros: RosEnv, planner: Planner) -> None:
    planner.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
    planner.wait_plan(LENGTH)
    inputs = {
        "start_pose": "geometry_msgs/msg/PoseStamped",
        "initialpose": "geometry_msgs/msg/PoseWithCovarianceStamped",
        "goal_pose": "geometry_msgs/msg/PoseStamped",
        "desired_length": "std_msgs/msg/Float64",
        "desired_arrival_time": "std_msgs/msg/Float64",
        "arrival_deadline": "builtin_interfaces/msg/Time",
    }
    (odom,) = ros.probe.get_subscriptions_info_by_topic(f"{planner.ns}/odom")
    assert odom.topic_type == "nav_msgs/msg/Odometry" and odom.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert odom.qos_profile.durability == DurabilityPolicy.VOLATILE
    outputs = {
        "path": "nav_msgs/msg/Path",
        "changeover_markers": "visualization_msgs/msg/MarkerArray",
        "trajectory": "ccc_planner_msgs/msg/CCCTrajectory",
    }
    for topic, msg_type in inputs.items():
        (info,) = ros.probe.get_subscriptions_info_by_topic(f"{planner.ns}/{topic}")
        assert info.topic_type == msg_type
        assert info.qos_profile.durability == DurabilityPolicy.VOLATILE
        assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    for topic, msg_type in outputs.items():
        (info,) = ros.probe.get_publishers_info_by_topic(f"{planner.ns}/{topic}")
        assert info.topic_type == msg_type
        assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    # depth is not carried by discovery: read it from the node's own endpoints
    subs = {s.topic_name.rsplit("/", 1)[-1]: s.qos_profile for s in planner.node.subscriptions}
    pubs = {p.topic_name.rsplit("/", 1)[-1]: p.qos_profile for p in planner.node.publishers}
    for topic in inputs:
        assert (subs[topic].history, subs[topic].depth) == (HistoryPolicy.KEEP_LAST, 10), topic
    for topic in outputs:
        assert (pubs[topic].history, pubs[topic].depth) == (HistoryPolicy.KEEP_LAST, 1), topic
    diag = pubs["diagnostics"]
    assert (diag.reliability, diag.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    late_path = ros.collect(Path, f"{planner.ns}/path")
    late_markers = ros.collect(MarkerArray, f"{planner.ns}/changeover_markers")
    late_traj = ros.collect(CCCTrajectory, f"{planner.ns}/trajectory")
    check_plan(late_path.wait_for(), late_markers.wait_for(), late_traj.wait_for(), START, GOAL, LENGTH)
    for c in (late_path, late_markers, late_traj):
        ros.destroy_subscription(c.subscription)


def test_path_resolution_and_r_min_parameters(ros: RosEnv) -> None:
    p = Planner(ros, {"minimum_turning_radius": 0.5, "path_resolution": 0.2})
    try:
        length = reachable_length(r_min=0.5)
        p.send(pose_msg(*START), pose_msg(*GOAL), length)
        check_plan(*p.wait_plan(length), START, GOAL, length, r_min=0.5, step=0.2)
        # an accepted parameter change replans
        n = len(p.traj.snapshot())
        assert p.node.set_parameters([Parameter("minimum_turning_radius", value=0.8)])[0].successful
        traj = p.traj.wait_for(lambda m: m.r_min == 0.8 and m.segments, after=n)
        assert_valid_path(TrajectoryView(traj), START, GOAL, length, 0.8)
    finally:
        p.close()


def test_smoothest_objective(ros: RosEnv) -> None:
    p = Planner(ros, {"objective": "smoothest"})
    try:
        p.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
        check_plan(*p.wait_plan(LENGTH), START, GOAL, LENGTH)
    finally:
        p.close()


# --------------------------------------------------------------------------- bad input


def _set(msg: PoseStamped, **fields: float | str) -> PoseStamped:
    for dotted, value in fields.items():
        obj = msg
        *parents, last = dotted.split("__")
        for name in parents:
            obj = getattr(obj, name)
        setattr(obj, last, value)
    return msg


def _tilted(theta: float, axis: str, angle: float) -> PoseStamped:
    """Pose at GOAL rotated by ``angle`` about body ``axis`` ('x' roll, 'y' pitch) after yaw ``theta``."""
    msg = pose_msg(*GOAL[:2], theta)
    cz, sz = math.cos(theta / 2), math.sin(theta / 2)
    ca, sa = math.cos(angle / 2), math.sin(angle / 2)
    # q = q_yaw * q_axis
    if axis == "x":
        q = (cz * sa, sz * sa, sz * ca, cz * ca)
    else:
        q = (-sz * sa, cz * sa, sz * ca, cz * ca)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(c) for c in q)
    return msg


def _bad(start=None, goal=None, length=LENGTH):
    return (start or pose_msg(*START), goal or pose_msg(*GOAL), length)


BAD_INPUTS = {
    "start_x_nan": (
        *_bad(start=_set(pose_msg(*START), pose__position__x=math.nan)),
        R.INVALID_INPUT,
        "start.pose.position.x",
    ),
    "goal_y_inf": (
        *_bad(goal=_set(pose_msg(*GOAL), pose__position__y=math.inf)),
        R.INVALID_INPUT,
        "goal.pose.position.y",
    ),
    "start_zero_quaternion": (
        *_bad(start=_set(pose_msg(*START), pose__orientation__w=0.0)),
        R.INVALID_INPUT,
        "zero quaternion",
    ),
    "goal_quaternion_not_normalised": (
        *_bad(
            goal=_set(
                pose_msg(*GOAL),
                pose__orientation__w=1.02 * math.cos(GOAL[2] / 2),
                pose__orientation__z=1.02 * math.sin(GOAL[2] / 2),
            )
        ),
        R.INVALID_INPUT,
        "not normalised",
    ),
    "goal_quaternion_nan": (
        *_bad(goal=_set(pose_msg(*GOAL), pose__orientation__x=math.nan)),
        R.INVALID_INPUT,
        "finite",
    ),
    "goal_roll": (*_bad(goal=_tilted(GOAL[2], "x", 0.3)), R.INVALID_INPUT, "not planar"),
    "goal_pitch": (*_bad(goal=_tilted(GOAL[2], "y", -0.05)), R.INVALID_INPUT, "not planar"),
    "start_frame_empty": (*_bad(start=pose_msg(*START, frame="")), R.INVALID_INPUT, "empty"),
    "goal_frame_leading_slash": (*_bad(goal=pose_msg(*GOAL, frame="/map")), R.INVALID_INPUT, "leading slash"),
    "frames_differ": (*_bad(goal=pose_msg(*GOAL, frame="odom")), R.FRAME_MISMATCH, "odom"),
    "length_nan": (*_bad(length=math.nan), R.INVALID_INPUT, "desired_length"),
    "length_inf": (*_bad(length=math.inf), R.INVALID_INPUT, "desired_length"),
    "length_zero": (*_bad(length=0.0), R.INVALID_INPUT, "desired_length"),
    "length_negative": (*_bad(length=-1.0), R.INVALID_INPUT, "desired_length"),
    "length_unreachable": (
        *_bad(length=reachable_lengths(START, GOAL, 1.0).l_m * 0.5),
        R.INFEASIBLE_LENGTH,
        format_intervals(reachable_lengths(START, GOAL, 1.0).intervals),
    ),
}


def _request(start: PoseStamped, goal: PoseStamped, length: float, objective: str = "") -> ComputePath.Request:
    return ComputePath.Request(start=start, goal=goal, desired_length=float(length), objective=objective)


@pytest.fixture(scope="module")
def service_planner(ros):
    """One planner for the stateless service tests."""
    p = Planner(ros, {"minimum_turning_radius": 1.0})
    yield p
    p.close()


def compute(p: Planner, request: ComputePath.Request) -> ComputePath.Response:
    """Call ``~/compute_path``; a successful response's Path is checked against the request (shared checker)."""
    resp = p.ros.call(ComputePath, f"{p.fqn}/compute_path", request)
    if resp.error_code == R.NONE:
        cfg = p.node.config
        step = max(cfg.path_resolution, request.desired_length / (planning_module.MAX_PATH_POSES - 4))
        start, goal = pose_tuple(request.start), pose_tuple(request.goal)
        check_path_from_inputs(resp.path, [start], [goal], [request.desired_length], cfg.r_min, step)
    return resp


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_service(service_planner: Planner, case: str) -> None:
    start, goal, length, code, text = BAD_INPUTS[case]
    resp = compute(service_planner, _request(start, goal, length))
    assert resp.error_code == code, resp.error_msg
    assert text in resp.error_msg
    assert not resp.path.poses and not resp.trajectory.segments
    if code == R.INFEASIBLE_LENGTH:
        intervals = reachable_lengths(START, GOAL, 1.0).intervals
        assert [(i.lower, i.upper) for i in resp.reachable] == [pytest.approx(iv) for iv in intervals]


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_topics_clear_and_recover(planner: Planner, case: str) -> None:
    start, goal, length, _code, text = BAD_INPUTS[case]
    planner.send(start, goal, length)
    st = planner.status(lambda s: s.level == DiagnosticStatus.WARN)
    assert text in values(st)["last_error"] and text in st.message
    assert planner.path.wait_for(lambda m: not m.poses).header.frame_id in ("map", "")
    lone = planner.markers.wait_for(lambda m: len(m.markers) == 1)
    assert lone.markers[0].action == Marker.DELETEALL and lone.markers[0].ns == ""
    assert planner.traj.wait_for(lambda m: not m.segments).word == ""
    assert stamp_ns(lone.markers[0].header.stamp) > 0
    # the next good input is planned normally
    planner.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
    check_plan(*planner.wait_plan(LENGTH), START, GOAL, LENGTH)
    planner.status(lambda s: s.level == DiagnosticStatus.OK and values(s)["word"] != "")


def test_huge_frame_id_is_refused_not_planned(service_planner: Planner) -> None:
    """A 100 000-character frame id on start and goal (each Path pose would repeat it: 25 MB for 250 poses,
    5 GB for the 50 000 of a huge length) is refused with its length, and the node keeps answering."""
    frame = "m" * 100_000
    resp = compute(service_planner, _request(pose_msg(*START, frame=frame), pose_msg(*GOAL, frame=frame), LENGTH))
    assert resp.error_code == R.INVALID_INPUT and "100000 characters" in resp.error_msg, resp.error_msg[:200]
    assert compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH)).error_code == R.NONE


def test_slightly_unnormalised_quaternion_is_accepted(service_planner: Planner) -> None:
    goal = _set(
        pose_msg(*GOAL),
        pose__orientation__w=1.002 * math.cos(GOAL[2] / 2),
        pose__orientation__z=1.002 * math.sin(GOAL[2] / 2),
    )
    resp = compute(service_planner, _request(pose_msg(*START), goal, LENGTH))
    assert resp.error_code == R.NONE, resp.error_msg
    assert_valid_path(TrajectoryView(resp.trajectory), START, GOAL, LENGTH, 1.0)


def test_global_frame_mismatch(ros: RosEnv) -> None:
    p = Planner(ros, {"global_frame": "map"})
    try:
        odom = (pose_msg(*START, frame="odom"), pose_msg(*GOAL, frame="odom"))
        resp = compute(p, _request(*odom, LENGTH))
        assert resp.error_code == R.FRAME_MISMATCH and "global_frame" in resp.error_msg
        assert compute(p, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH)).error_code == R.NONE
        p.send(*odom, LENGTH)
        assert "global_frame" in values(p.status(lambda s: s.level == DiagnosticStatus.WARN))["last_error"]
        p.path.wait_for(lambda m: not m.poses)
    finally:
        p.close()


def test_clear_on_failure_false_keeps_last_plan(ros: RosEnv) -> None:
    p = Planner(ros, {"clear_on_failure": False})
    try:
        p.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
        p.wait_plan(LENGTH)
        p.send(length=-1.0)
        p.status(lambda s: s.level == DiagnosticStatus.WARN)
        p.send(length=LENGTH + 1.0)
        p.wait_plan(LENGTH + 1.0)
        assert all(m.poses for m in p.path.snapshot()), "an empty path was published"
        assert all(len(m.markers) > 1 for m in p.markers.snapshot())
    finally:
        p.close()


def test_unexpected_exception_is_unknown_and_node_survives(planner: Planner, monkeypatch) -> None:
    def boom(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(planning_module, "plan_with_reachability", boom)
    resp = compute(planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH))
    assert resp.error_code == R.UNKNOWN and "boom" in resp.error_msg
    planner.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
    assert "boom" in values(planner.status(lambda s: s.level == DiagnosticStatus.WARN))["last_error"]
    planner.path.wait_for(lambda m: not m.poses)
    # a failure outside the planning call (while publishing) is caught too
    monkeypatch.undo()
    monkeypatch.setattr(node_module.convert, "markers_from_trajectory", boom)
    n = len(planner.path.snapshot())
    planner.send(length=LENGTH + 0.5)
    planner.status(lambda s: "boom" in s.message)
    planner.path.wait_for(lambda m: not m.poses, after=n)  # nothing half-published: the path is cleared
    monkeypatch.undo()
    planner.send(length=LENGTH + 1.0)
    check_plan(*planner.wait_plan(LENGTH + 1.0), START, GOAL, LENGTH + 1.0)


# --------------------------------------------------------------------------- services


def test_compute_path_service(service_planner: Planner) -> None:
    resp = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH))
    assert resp.error_code == R.NONE and resp.error_msg == ""
    check_sampled_path(resp.path, START, GOAL, LENGTH, 1.0, STEP, "map")
    assert_valid_path(TrajectoryView(resp.trajectory), START, GOAL, LENGTH, 1.0)
    assert stamp_ns(resp.path.header.stamp) > 0
    intervals = reachable_lengths(START, GOAL, 1.0).intervals
    assert [(i.lower, i.upper) for i in resp.reachable] == [pytest.approx(iv) for iv in intervals]
    smooth = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH, "smoothest"))
    assert smooth.error_code == R.NONE
    assert_valid_path(TrajectoryView(smooth.trajectory), START, GOAL, LENGTH, 1.0)
    bogus = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH, "bogus"))
    assert bogus.error_code == R.INVALID_INPUT and "objective" in bogus.error_msg


def test_service_objectives_continuous_and_nearest(service_planner: Planner) -> None:
    """Issue 13: ``continuous`` (the paper's deformation) and ``nearest`` (keep the family of ``reference``)."""
    cont = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH, "continuous"))
    assert cont.error_code == R.NONE, cont.error_msg
    assert_valid_path(TrajectoryView(cont.trajectory), START, GOAL, LENGTH, 1.0)
    assert [(i.lower, i.upper) for i in cont.reachable] == [
        pytest.approx(iv) for iv in reachable_lengths(START, GOAL, 1.0).intervals]
    # nearest without a reference: refused, naming the field
    alone = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH, "nearest"))
    assert alone.error_code == R.INVALID_INPUT and "reference" in alone.error_msg, alone.error_msg
    # nearest with the previous path, 1 % longer: a valid path of the new length in the reference's family
    request = _request(pose_msg(*START), pose_msg(*GOAL), LENGTH * 1.01, "nearest")
    request.reference = cont.trajectory
    near = compute(service_planner, request)
    assert near.error_code == R.NONE, near.error_msg
    assert_valid_path(TrajectoryView(near.trajectory), START, GOAL, LENGTH * 1.01, 1.0)
    assert near.trajectory.word == cont.trajectory.word
    assert math.copysign(1, near.trajectory.r1) == math.copysign(1, cont.trajectory.r1)
    assert math.copysign(1, near.trajectory.r3) == math.copysign(1, cont.trajectory.r3)
    # the same length again: the reference itself
    request.desired_length = LENGTH
    same = compute(service_planner, request)
    for a, b in zip(same.trajectory.segments, cont.trajectory.segments, strict=True):
        assert (a.end_x, a.end_y, a.length) == pytest.approx((b.end_x, b.end_y, b.length), abs=1e-9)
    # a malformed reference: refused, naming it
    request.reference.segments[0].length = math.nan
    bad = compute(service_planner, request)
    assert bad.error_code == R.INVALID_INPUT and "reference.segments[0]" in bad.error_msg, bad.error_msg


def test_continuous_objective_parameter(ros: RosEnv) -> None:
    p = Planner(ros, {"objective": "continuous"})
    try:
        p.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
        check_plan(*p.wait_plan(LENGTH), START, GOAL, LENGTH)
    finally:
        p.close()


def test_long_path_is_sampled_coarser(service_planner: Planner, monkeypatch) -> None:
    monkeypatch.setattr(planning_module, "MAX_PATH_POSES", 40)
    resp = compute(service_planner, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH))
    assert resp.error_code == R.NONE and 3 <= len(resp.path.poses) <= 40
    step = LENGTH / (40 - 4)
    check_sampled_path(resp.path, START, GOAL, LENGTH, 1.0, step, "map")


def _reach_request(start=START, goal=GOAL, r_min=0.0, frame="map", goal_frame=None):
    return GetReachableLengths.Request(
        start=pose_msg(*start, frame=frame), goal=pose_msg(*goal, frame=goal_frame or frame), r_min=float(r_min)
    )


@pytest.mark.parametrize(
    ("start", "goal", "r_min"),
    [(START, GOAL, 0.0), (START, (0.5, 0.2, 3.0), 0.0), (START, (5.0, 0.0, 0.0), 2.0), (START, START, 0.0)],
)
def test_get_reachable_lengths_service(service_planner: Planner, start, goal, r_min) -> None:
    resp = service_planner.ros.call(
        GetReachableLengths, f"{service_planner.fqn}/get_reachable_lengths", _reach_request(start, goal, r_min)
    )
    assert resp.error_code == R.NONE, resp.error_msg
    expected = reachable_lengths(start, goal, r_min or 1.0)
    assert resp.reachability_class == expected.reachability_class
    assert list(resp.sets) == list(expected.sets)
    assert resp.shortest_word == expected.shortest.word
    assert resp.shortest_length == pytest.approx(expected.shortest.length)
    for got, want in ((resp.l1, expected.l1), (resp.l2, expected.l2)):
        assert math.isnan(got) if want is None else got == pytest.approx(want)
    assert [(i.lower, i.upper) for i in resp.reachable] == [pytest.approx(iv) for iv in expected.intervals]


@pytest.mark.parametrize(
    ("request_kwargs", "code"),
    [
        ({"r_min": -1.0}, R.INVALID_INPUT),
        ({"r_min": math.nan}, R.INVALID_INPUT),
        ({"frame": ""}, R.INVALID_INPUT),
        ({"goal_frame": "odom"}, R.FRAME_MISMATCH),
    ],
)
def test_get_reachable_lengths_refusals(service_planner: Planner, request_kwargs, code) -> None:
    resp = service_planner.ros.call(
        GetReachableLengths, f"{service_planner.fqn}/get_reachable_lengths", _reach_request(**request_kwargs)
    )
    assert resp.error_code == code and resp.error_msg


# --------------------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("minimum_turning_radius", -1.0),
        ("minimum_turning_radius", 0.0),
        ("minimum_turning_radius", math.nan),
        ("minimum_turning_radius", math.inf),
        ("minimum_turning_radius", "abc"),
        ("minimum_turning_radius", 0),  # an integer is accepted as a double, but still range-checked
        ("minimum_turning_radius", -3),
        ("minimum_turning_radius", 10**7),
        ("path_resolution", 0.0),
        ("path_resolution", -0.1),
        ("speed", 0.0),
        ("objective", "fastest"),
        ("objective", "nearest"),  # needs a previous path: only a request names it
        ("objective", 3.0),
        ("start_source", "gps"),
        ("replan_period", 0.0),
        ("feedback_rate", -1.0),
        ("autostart", "yes"),
        ("global_frame", "/map"),
        ("clear_on_failure", "yes"),
    ],
)
def test_invalid_parameters_are_refused(service_planner: Planner, name: str, value) -> None:
    node = service_planner.node
    before = node.get_parameter(name).value
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful and result.reason
    assert node.get_parameter(name).value == before
    assert node.config.r_min == 1.0


def test_parameter_descriptors_and_valid_change(ros: RosEnv) -> None:
    p = Planner(ros)
    try:
        node = p.node
        for name in ("minimum_turning_radius", "path_resolution", "speed"):
            desc = node.describe_parameter(name)
            assert desc.description and desc.floating_point_range and desc.floating_point_range[0].from_value > 0
        assert node.describe_parameter("objective").additional_constraints
        defaults = {n: node.get_parameter(n).value for n in node_module.PARAMETERS}
        assert defaults == {
            "minimum_turning_radius": 1.0,
            "path_resolution": 0.05,
            "global_frame": "",
            "objective": "paper",
            "clear_on_failure": True,
            "speed": 1.0,
            "autostart": True,
            "start_source": "topic",
            # the arrival controller's own defaults (one home: ArrivalSettings)
            "replan_period": ArrivalSettings.replan_period,
            "replan_distance": ArrivalSettings.replan_distance,
            "replan_time_tolerance": ArrivalSettings.replan_time_tolerance,
            "goal_tolerance": ArrivalSettings.goal_tolerance,
            "goal_heading_tolerance": ArrivalSettings.goal_heading_tolerance,
            "arrival_grace_time": ArrivalSettings.grace_time,
            "feedback_rate": 10.0,
            "odometry_timeout": 1.0,
        }
        ok = node.set_parameters(
            [
                Parameter("path_resolution", value=0.1),
                Parameter("global_frame", value="odom"),
                Parameter("objective", value="smoothest"),
            ]
        )
        assert all(r.successful for r in ok)
        assert node.config.path_resolution == 0.1 and node.config.global_frame == "odom"
    finally:
        p.close()


def test_integer_for_double_parameter_is_accepted_through_the_parameter_service(ros: RosEnv) -> None:
    """`ros2 param set /ccc_planner minimum_turning_radius 2`: an INTEGER value for a double parameter is
    stored as the same DOUBLE and planned with; an integer out of range is refused (issue 14, item 11)."""
    p = Planner(ros, {"speed": 3})  # an integer at start-up too
    try:
        assert p.node.get_parameter("speed").type_ == Parameter.Type.DOUBLE and p.node.config.speed == 3.0

        def set_int(name: str, value: int) -> object:
            param = RclParameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                                 integer_value=value))
            (result,) = ros.call(SetParameters, f"{p.fqn}/set_parameters", SetParameters.Request(parameters=[param]))\
                .results
            return result

        result = set_int("minimum_turning_radius", 2)
        assert result.successful, result.reason
        assert p.node.get_parameter("minimum_turning_radius").type_ == Parameter.Type.DOUBLE
        assert p.node.config.r_min == 2.0
        for bad in (0, -1, 10**7):
            result = set_int("minimum_turning_radius", bad)
            assert not result.successful and result.reason, bad
        assert p.node.config.r_min == 2.0
        length = reachable_length(r_min=2.0)
        p.send(pose_msg(*START), pose_msg(*GOAL), length)
        path, markers, traj = p.wait_plan(length)
        check_plan(path, markers, traj, START, GOAL, length, r_min=2.0)
    finally:
        p.close()


def test_invalid_initial_parameter_refuses_to_start(ros: RosEnv) -> None:
    with pytest.raises(Exception, match="objective"):
        CCCPlannerNode(
            context=ros.context,
            namespace=unique_namespace(),
            parameter_overrides=[Parameter("objective", value="fastest")],
        )


# --------------------------------------------------------------------------- time


def test_arrival_time(ros: RosEnv) -> None:
    speed = 2.0
    p = Planner(ros, {"speed": speed})
    try:
        t0 = 10_000_000_000
        arrival = LENGTH / speed
        p.pub("start_pose", pose_msg(*START, stamp_ns=t0))
        p.send(goal=pose_msg(*GOAL))
        p.pub("desired_arrival_time", Float64(data=arrival))
        path, markers, traj = p.wait_plan(LENGTH)
        check_plan(path, markers, traj, START, GOAL, LENGTH)
        stamps = [stamp_ns(ps.header.stamp) for ps in path.poses]
        assert stamps[0] == t0 and abs(stamps[-1] - (t0 + arrival * 1e9)) <= 2
        assert all(a < b for a, b in zip(stamps, stamps[1:]))
        # every pose: start stamp + s / speed, s the arc length so far (the chords under-estimate it by at most
        # step^3 / (24 r_min^2) each)
        s = 0.0
        for i, (prev, cur, t) in enumerate(zip(path.poses, path.poses[1:], stamps[1:]), start=1):
            s += math.dist((prev.pose.position.x, prev.pose.position.y), (cur.pose.position.x, cur.pose.position.y))
            assert -2e-9 <= (t - t0) / 1e9 - s / speed <= i * STEP**3 / 24 / speed + 2e-9, i
        assert stamp_ns(path.header.stamp) > 0 and path.header.frame_id == "map"
        assert float(values(p.status(lambda s: values(s)["word"]))["desired_arrival_time"]) == arrival
        # unreachable arrival time: the refusal speaks in seconds
        too_soon = reachable_lengths(START, GOAL, 1.0).l_m * 0.5 / speed
        p.pub("desired_arrival_time", Float64(data=too_soon))
        st = p.status(lambda s: s.level == DiagnosticStatus.WARN)
        assert "arrival time" in st.message and " s" in st.message
        # the reachable arrival times are the reachable lengths divided by the speed
        lowest = reachable_lengths(START, GOAL, 1.0).intervals[0][0] / speed
        assert f"reachable arrival times: [{lowest:.9g}, " in st.message, st.message
        p.pub("desired_arrival_time", Float64(data=-1.0))
        p.status(lambda s: "desired_arrival_time" in s.message)
    finally:
        p.close()


@pytest.mark.parametrize("arrival", [1e10, 1e300])
def test_huge_arrival_time_is_invalid_input(ros: RosEnv, arrival: float) -> None:
    """Issue 14, item 3: an arrival time whose stamp cannot be a builtin_interfaces/Time (1e10 s) or whose length
    is beyond the core's range (1e300 s) is refused as desired_arrival_time, not an unexpected error; the
    refused value is in the WARN status; the next good request plans."""
    p = Planner(ros)
    try:
        p.send(pose_msg(*START), pose_msg(*GOAL))
        p.pub("desired_arrival_time", Float64(data=arrival))
        st = p.status(lambda s: s.level == DiagnosticStatus.WARN)
        v = values(st)
        assert "desired_arrival_time" in v["last_error"] and "unexpected" not in v["last_error"], v["last_error"]
        assert float(v["desired_arrival_time"]) == arrival and float(v["desired_length"]) == arrival
        target = planning_module.Target("time", arrival)
        with pytest.raises(InvalidInputError, match="desired_arrival_time"):
            result = planning_module.plan_request(pose_msg(*START), pose_msg(*GOAL), target, p.node.config, "paper")
            planning_module.path_message(result, Header(frame_id="map", stamp=p.node.get_clock().now().to_msg()),
                                         p.node.config)
        p.pub("desired_arrival_time", Float64(data=LENGTH))
        check_plan(*p.wait_plan(LENGTH), START, GOAL, LENGTH)
    finally:
        p.close()


@pytest.mark.parametrize("length", [-1.0, math.nan, 0.5])
def test_refused_length_is_in_the_warn_status(planner: Planner, length: float) -> None:
    """Issue 14, item 13: the WARN status after a refused length names it in desired_length (-1, NaN, or an
    unreachable 0.5 m), next to last_error and, for an unreachable one, the reachable set."""
    planner.send(pose_msg(*START), pose_msg(*GOAL), length)
    v = values(planner.status(lambda s: s.level == DiagnosticStatus.WARN))
    assert v["desired_length"] == repr(length) and v["last_error"]
    if length == 0.5:
        assert v["reachable"] == format_intervals(reachable_lengths(START, GOAL, 1.0).intervals)


def _publish_clock(p: Planner, t_ns: int) -> None:
    """Publish /clock = ``t_ns`` until the node's clock reads it (the node's /clock subscription is best effort,
    so a single message may be lost right after matching; a simulator or bag publishes a stream anyway)."""
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000)

    def published_and_seen() -> bool:
        p.pub("clock", msg)
        return p.node.get_clock().now().nanoseconds == t_ns

    assert wait_for(published_and_seen, poll=0.02)


def test_sim_time_stamps_are_sim_time(ros: RosEnv) -> None:
    p = Planner(ros, sim_time=True)
    try:
        _publish_clock(p, 200_000_000_000)
        p.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
        path, markers, traj = p.wait_plan(LENGTH)
        assert stamp_ns(path.header.stamp) == 200_000_000_000
        assert all(stamp_ns(ps.header.stamp) == 200_000_000_000 for ps in path.poses)
        resp = compute(p, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH))
        assert stamp_ns(resp.path.header.stamp) == 200_000_000_000
    finally:
        p.close()


def test_sim_time_before_clock_uses_input_stamp(ros: RosEnv) -> None:
    p = Planner(ros, sim_time=True)
    try:
        t = 50_000_000_000
        p.send(pose_msg(*START, stamp_ns=t), pose_msg(*GOAL, stamp_ns=t - 5), LENGTH)
        path, _, _ = p.wait_plan(LENGTH)
        assert stamp_ns(path.header.stamp) == t
        resp = compute(p, _request(pose_msg(*START, stamp_ns=t), pose_msg(*GOAL), LENGTH))
        assert resp.error_code == R.NONE and stamp_ns(resp.path.header.stamp) == t
        # no time at all: the service refuses rather than stamping 0
        resp = compute(p, _request(pose_msg(*START), pose_msg(*GOAL), LENGTH))
        assert resp.error_code == R.UNKNOWN and "clock" in resp.error_msg
    finally:
        p.close()


def test_sim_time_without_any_time_waits_for_clock(ros: RosEnv) -> None:
    p = Planner(ros, sim_time=True)
    try:
        p.send(pose_msg(*START), pose_msg(*GOAL), LENGTH)
        assert wait_for(lambda: p.node.topics.inputs_complete() and p.node.topics.clock_poll is not None)
        assert not p.path.snapshot(), "planned although there is no time to stamp with"
        _publish_clock(p, 7_000_000_000)
        path, _, _ = p.wait_plan(LENGTH)
        assert stamp_ns(path.header.stamp) == 7_000_000_000
        assert all(stamp_ns(m.header.stamp) > 0 for m in p.path.snapshot())
        for arr in p.diag.snapshot():
            assert stamp_ns(arr.header.stamp) > 0 or all(s.hardware_id != p.fqn for s in arr.status)
    finally:
        p.close()
