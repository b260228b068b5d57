"""Message <-> core conversion and validation (ccc_planner.ros.convert); no ROS graph needed."""

from __future__ import annotations

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from builtin_interfaces.msg import Time as TimeMsg  # noqa: E402
from geometry_msgs.msg import Quaternion  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from visualization_msgs.msg import Marker  # noqa: E402

from ccc_planner.errors import InvalidInputError, UnreachableLengthError  # noqa: E402
from ccc_planner.geometry import Pose, Trajectory, arc_segment, straight_segment  # noqa: E402
from ccc_planner.ros import convert, fast_path  # noqa: E402

pytestmark = pytest.mark.ros


def _q(x: float, y: float, z: float, w: float) -> Quaternion:
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def _axis_angle(axis: tuple[float, float, float], angle: float) -> Quaternion:
    s = math.sin(0.5 * angle)
    return _q(axis[0] * s, axis[1] * s, axis[2] * s, math.cos(0.5 * angle))


@pytest.mark.parametrize("theta", [0.0, 0.5, -2.0, math.pi - 1e-9, -math.pi + 1e-9, 3.0])
def test_yaw_roundtrip(theta: float) -> None:
    assert convert.yaw_from_quaternion(convert.quaternion_from_yaw(theta), "q") == pytest.approx(theta, abs=1e-12)


def test_yaw_of_negative_w_and_small_norm_error_is_normalised() -> None:
    q = convert.quaternion_from_yaw(1.0)
    scaled = _q(0.0, 0.0, -q.z * 1.004, -q.w * 1.004)  # same rotation, |q|^2 = 1.008 < 1 + 1e-2
    assert convert.yaw_from_quaternion(scaled, "q") == pytest.approx(1.0, abs=1e-12)


def test_tiny_tilt_is_accepted() -> None:
    assert convert.yaw_from_quaternion(_axis_angle((1.0, 0.0, 0.0), 1e-4), "q") == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(
    ("q", "reason"),
    [
        (_q(0, 0, 0, 0), "zero quaternion"),
        (_q(0, 0, 0, 1.01), "not normalised"),  # |q|^2 = 1.0201
        (_q(0, 0, 0, 0.99), "not normalised"),  # |q|^2 = 0.9801
        (_q(0, 0, math.nan, 1), "finite"),
        (_q(0, 0, 0, math.inf), "finite"),
        (_axis_angle((1.0, 0.0, 0.0), 0.2), "not planar"),  # roll
        (_axis_angle((0.0, 1.0, 0.0), -0.05), "not planar"),  # pitch
        (_axis_angle((1.0, 0.0, 0.0), math.pi), "not planar"),  # upside down
    ],
)
def test_bad_quaternions_are_refused(q: Quaternion, reason: str) -> None:
    with pytest.raises(InvalidInputError, match=reason):
        convert.yaw_from_quaternion(q, "start.pose.orientation")


@pytest.mark.parametrize(
    ("frame", "reason"), [("", "empty"), ("/map", "leading slash"), ("m" * 4097, "4097 characters; at most 4096")]
)
def test_bad_frames(frame: str, reason: str) -> None:
    with pytest.raises(InvalidInputError, match=reason):
        convert.validate_frame_id(frame, "start.header.frame_id")


def test_longest_frame_id_is_accepted() -> None:
    frame = "m" * convert.MAX_FRAME_ID_LENGTH
    assert convert.resolve_frame(frame, frame) == frame


def test_resolve_frame() -> None:
    assert convert.resolve_frame("map", "map") == "map"
    assert convert.resolve_frame("odom", "odom", "odom") == "odom"
    with pytest.raises(convert.FrameMismatchError):
        convert.resolve_frame("map", "odom")
    with pytest.raises(convert.FrameMismatchError):
        convert.resolve_frame("odom", "odom", "map")
    assert convert.validate_global_frame("") == ""
    with pytest.raises(InvalidInputError):
        convert.validate_global_frame("/map")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 0.0, -1.0])
def test_positive_finite_refuses(value: float) -> None:
    with pytest.raises(InvalidInputError):
        convert.positive_finite(value, "desired_length", "m")


def test_error_codes() -> None:
    assert convert.error_code(None) == convert.ERROR_NONE
    assert convert.error_code(InvalidInputError("x", 1, "bad")) == convert.ERROR_INVALID_INPUT
    assert convert.error_code(convert.FrameMismatchError("f", "a", "bad")) == convert.ERROR_FRAME_MISMATCH
    assert convert.error_code(UnreachableLengthError(1.0, [(2.0, math.inf)])) == convert.ERROR_INFEASIBLE_LENGTH
    assert convert.error_code(RuntimeError("boom")) == convert.ERROR_UNKNOWN
    assert "RuntimeError" in convert.error_text(RuntimeError("boom"))


def _hand_made_trajectory() -> Trajectory:
    """L (quarter turn, r=1), S (1 m), R (quarter turn, r=2): positions follow from geometry.py only."""
    a = arc_segment(Pose(0.0, 0.0, 0.0), 1.0, math.pi / 2)
    b = straight_segment(a.end, 1.0)
    c = arc_segment(b.end, -2.0, math.pi / 2)
    segs = (a, b, c)
    return Trajectory(
        word="LSR",
        segments=segs,
        start=a.start,
        goal=c.end,
        length=sum(s.length for s in segs),
        desired_length=sum(s.length for s in segs),
        r_min=1.0,
        r1=1.0,
        r2=math.inf,
        r3=-2.0,
        k=math.pi / 2,
        changeover_points=(a.end[:2], b.end[:2]),
    )


def test_trajectory_to_msg() -> None:
    traj = _hand_made_trajectory()
    msg = convert.trajectory_to_msg(traj, Header(frame_id="map"))
    assert msg.word == "LSR" and msg.header.frame_id == "map"
    assert msg.length == pytest.approx(traj.length) and msg.r2 == math.inf and msg.r3 == -2.0
    assert [s.signed_radius for s in msg.segments] == [1.0, 0.0, -2.0]
    assert msg.segments[0].center.y == pytest.approx(1.0)
    assert (msg.segments[2].end_x, msg.segments[2].end_y) == pytest.approx(traj.goal[:2])
    assert [(p.x, p.y) for p in msg.changeover_points] == [pytest.approx(p) for p in traj.changeover_points]


def test_markers() -> None:
    traj = _hand_made_trajectory()
    arr = convert.markers_from_trajectory(traj, Header(frame_id="map"))
    first, rest = arr.markers[0], arr.markers[1:]
    assert first.action == Marker.DELETEALL and first.ns == ""
    spheres = [m for m in rest if m.ns == convert.CHANGEOVER_NS]
    circles = [m for m in rest if m.ns == convert.CIRCLES_NS]
    assert len(spheres) == 2 and all(m.type == Marker.SPHERE for m in spheres)
    assert len(circles) == 2 and all(m.type == Marker.LINE_STRIP for m in circles)  # the straight has none
    assert all(m.pose.orientation.w == 1.0 for m in rest)
    arcs = [traj.segments[0], traj.segments[2]]
    for marker, arc in zip(circles, arcs):
        dists = [math.dist((q.x, q.y), arc.center) for q in marker.points]
        assert dists == pytest.approx([abs(arc.signed_radius)] * len(dists))
    assert len(convert.clear_markers(Header()).markers) == 1


def test_cleared_trajectory() -> None:
    msg = convert.cleared_trajectory_msg(Header(frame_id="map"), math.inf, 1.0)
    assert msg.word == "" and not msg.segments and msg.length == 0.0 and math.isnan(msg.desired_length)


def test_intervals_to_msg() -> None:
    out = convert.intervals_to_msg([(1.0, 2.0), (3, math.inf)])
    assert [(i.lower, i.upper) for i in out] == [(1.0, 2.0), (3.0, math.inf)]


@pytest.mark.parametrize(("norm2", "accepted"), [(1.0099, True), (0.9901, True), (1.0101, False), (0.9899, False)])
def test_quaternion_norm_tolerance_boundary(norm2: float, accepted: bool) -> None:
    """|q|^2 - 1 >= 1e-2 (tf2's tolerance) is refused, anything closer to 1 is normalised."""
    q = convert.quaternion_from_yaw(0.7)
    s = math.sqrt(norm2)
    scaled = _q(0.0, 0.0, q.z * s, q.w * s)
    if accepted:
        assert convert.yaw_from_quaternion(scaled, "q") == pytest.approx(0.7, abs=1e-12)
    else:
        with pytest.raises(InvalidInputError, match="not normalised"):
            convert.yaw_from_quaternion(scaled, "q")


_FRAME_CHARS = "abcdefghijklmnopqrstuvwxyz0123456789_/"


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    n=st.integers(0, 40),
    frame=st.text(_FRAME_CHARS, min_size=1, max_size=40),
    per_pose=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_fast_path_from_samples_parity(n: int, frame: str, per_pose: bool, seed: int) -> None:
    """The parity test of the twins: fast_path.path_from_samples's bytes deserialize (rclpy, this rmw) to exactly
    the Path convert.path_from_samples builds."""
    rng = np.random.default_rng(seed)
    samples = SimpleNamespace(x=rng.uniform(-1e4, 1e4, n), y=rng.uniform(-1e4, 1e4, n), theta=rng.uniform(-7, 7, n))
    header = Header(frame_id=frame, stamp=TimeMsg(sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9))))
    stamps_ns = np.sort(rng.integers(0, 2**31 * 10**9, n)) if per_pose else None
    stamps = None if stamps_ns is None else [TimeMsg(sec=int(t // 10**9), nanosec=int(t % 10**9)) for t in stamps_ns]
    wire = fast_path.path_from_samples(samples, header, stamps_ns)
    assert deserialize_message(wire, Path) == convert.path_from_samples(samples, header, stamps)


def test_start_up_check_holds_here_and_catches_a_wrong_encoding(monkeypatch: pytest.MonkeyPatch) -> None:
    assert fast_path.matches_middleware()
    monkeypatch.setattr(fast_path, "CDR_LITTLE_ENDIAN", b"\x00\x00\x00\x00")  # claims big endian
    assert not fast_path.matches_middleware()


def test_fast_path_refuses_stamps_beyond_builtin_time() -> None:
    samples = SimpleNamespace(x=np.zeros(2), y=np.zeros(2), theta=np.zeros(2))
    with pytest.raises(InvalidInputError, match="pose stamps"):
        fast_path.path_from_samples(samples, Header(frame_id="map"), np.array([0, 2**31 * 10**9]))


# --------------------------------------------------------------------------- interfaces and params files


def _interface_text(relative: str) -> str:
    from ament_index_python.packages import get_package_share_directory

    with open(os.path.join(get_package_share_directory("ccc_planner_msgs"), relative), encoding="utf-8") as f:
        return f.read()


def test_interface_comments_agree_with_the_node() -> None:
    """Issue 14, item 12: the installed .msg/.srv comments say what the node does."""
    from ccc_planner import OBJECTIVES

    compute = _interface_text("srv/ComputePath.srv")
    assert "min_turn" not in compute and all(f'"{o}"' in compute for o in OBJECTIVES)
    reach = _interface_text("srv/GetReachableLengths.srv")
    assert "<= 0" not in reach and "exactly 0" in reach
    traj = _interface_text("msg/CCCTrajectory.msg")
    assert "unsigned" not in traj and "r2 = +inf" in traj and "[rad]" in traj and "ratio" not in traj
    others = [_interface_text(f"msg/{name}.msg") for name in ("CCCSegment", "LengthInterval")]
    for text in (compute, reach, traj, *others):
        assert "[1]" not in text


@pytest.mark.parametrize(
    ("key", "fqn", "matches"),
    [
        ("/**", "/ccc_planner", True),
        ("/**", "/a/b/ccc_planner", True),
        ("ccc_planner", "/ccc_planner", True),
        ("/ccc_planner", "/ccc_planner", True),
        ("/robot1/ccc_planner", "/robot1/ccc_planner", True),
        ("/*/ccc_planner", "/robot1/ccc_planner", True),
        ("/**/ccc_planner", "/a/b/ccc_planner", True),
        ("ccc_planner_node", "/ccc_planner", False),
        ("ccc_planner", "/robot1/ccc_planner", False),
        ("/*/ccc_planner", "/ccc_planner", False),
    ],
)
def test_params_file_keys_are_matched_like_rcl(tmp_path, key: str, fqn: str, matches: bool) -> None:
    """Issue 14, item 10: a params-file key that reaches no node is reported with the node's real name."""
    from ccc_planner.ros.parameters import params_file_paths, params_file_problems

    params = tmp_path / "p.yaml"
    params.write_text(f"{key}:\n  ros__parameters:\n    speed: 2.0\n")
    problems = params_file_problems(str(params), fqn)
    assert (problems == []) == matches, problems
    if not matches:
        assert repr(fqn) in problems[0] and repr(key) in problems[0]
    argv = ["ccc_planner_node", "--ros-args", "-p", "a:=1", "--params-file", str(params), "--", "--params-file", "x"]
    assert params_file_paths(argv) == [str(params)]


def test_unexpected_errors_log_the_traceback_once_per_place() -> None:
    """An unexpected exception is logged with its traceback the first time, with one counted line after."""
    from ccc_planner.ros.runtime import UnexpectedErrors

    lines: list[str] = []
    errors = UnexpectedErrors(SimpleNamespace(error=lines.append))
    for where in ("clock", "clock", "clock", "other"):
        try:
            raise ValueError("seconds must not be negative") if where == "clock" else KeyError(where)
        except (ValueError, KeyError) as exc:
            errors.report(where, exc)
    assert "Traceback" in lines[0] and "ValueError: seconds must not be negative" in lines[0]
    assert "Traceback" not in lines[1] and "2 times" in lines[1] and "3 times" in lines[2]
    assert "Traceback" in lines[3] and "KeyError" in lines[3]


# --------------------------------------------------------------------------- time stamps


def test_a_time_fits_builtin_time_to_the_nanosecond() -> None:
    """One check of "fits a builtin_interfaces/Time" (int32 sec): [0, 2**31 s), exact in integer nanoseconds."""
    end = 2**31 * 10**9
    assert convert.fits_time_msg(0) and convert.fits_time_msg(end - 1) and convert.fits_time_msg(float(end - 2**10))
    assert not (convert.fits_time_msg(-1) or convert.fits_time_msg(end) or convert.fits_time_msg(math.inf))
    with pytest.raises(InvalidInputError, match="2147483647 s and 999999999 ns") as info:
        convert.checked_stamp_ns(end, "deadline", 7, "the deadline", "give an earlier one")
    assert info.value.name == "deadline" and info.value.value == 7 and str(info.value).endswith("give an earlier one")


def test_an_arrival_time_whose_stamp_fits_is_accepted_up_to_the_last_nanosecond() -> None:
    """Before: the arrival stamp was compared in whole seconds, so an arrival 0.5 s before the end of
    builtin_interfaces/Time (a stamp with sec = 2**31 - 1) was refused although it fits."""
    from ccc_planner.ros import planning

    start = TimeMsg(sec=2**31 - 10, nanosec=0)
    assert planning.desired_length_of(planning.Target("time", 9.5), 2.0, start) == 19.0
    for seconds in (10.0, 1e300):
        with pytest.raises(InvalidInputError, match="must be at most 2147483647 s") as info:
            planning.desired_length_of(planning.Target("time", seconds), 2.0, start)
        assert info.value.name == "desired_arrival_time"


@pytest.mark.parametrize("serialized", [False, True])
def test_an_arrival_plan_is_stamped_at_its_own_speed(serialized: bool) -> None:
    """The Path of an arrival plan is stamped by the plan's rule (ArrivalPlan.stamps_ns: its start and its speed),
    not by the node's speed parameter of the moment (before: cfg.speed, so a speed changed during a mission
    stamped the plan's poses for another speed than the plan's)."""
    from validator import assert_valid_path

    from ccc_planner.arrival import ArrivalController, ArrivalSettings
    from ccc_planner.ros.parameters import Config
    from ccc_planner.ros.planning import scheduled_outputs, stamp_ns, time_msg
    from ccc_planner.sampling import sample_trajectory

    start, goal, t0 = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0), 100 * 10**9
    controller = ArrivalController(Pose(*goal), t0 + 20 * 10**9, ArrivalSettings(r_min=1.0, speed=1.0))
    plan = controller.start(Pose(*start), t0)
    assert_valid_path(plan.path, start, goal, plan.desired_length, 1.0)
    cfg = Config(r_min=1.0, path_resolution=0.05, global_frame="", objective="paper", clear_on_failure=True,
                 speed=2.0)
    outputs = scheduled_outputs(plan, "map", time_msg(t0), cfg, serialized)
    path = deserialize_message(outputs.path, Path) if serialized else outputs.path
    stamps = [stamp_ns(pose.header.stamp) for pose in path.poses]
    s = sample_trajectory(plan.path, cfg.path_resolution).s
    assert stamps == plan.stamps_ns(s).tolist() and len(stamps) == outputs.pose_count
    assert stamps[0] == t0 and stamps[-1] == t0 + 20 * 10**9  # the deadline: length = 1 m/s x 20 s
