"""Conversion between ROS messages and the ccc_planner core, with validation of poses and frames.

Everything here is free of node state: functions take messages or core objects and return the
other kind, raising :class:`~ccc_planner.errors.InvalidInputError` (or its subclass
:class:`FrameMismatchError`) for input the planner must refuse. Units: metres, radians, seconds.

Orientation rules (the planner is planar):

* a quaternion with a NaN/inf component, the zero quaternion, or one whose squared norm is off
  from 1 by ``QUATERNION_NORM2_TOLERANCE`` (tf2's tolerance) or more is refused; smaller
  deviations are normalised;
* an orientation whose body z axis is tilted from the world z axis by more than
  ``PLANAR_TILT_TOLERANCE`` radians (roll/pitch) is refused;
* the heading is the yaw of the body x axis.

Frame rules: a frame id must be non-empty, must not start with ``/`` (ROS 2 frame ids have no
leading slash) and may have at most ``MAX_FRAME_ID_LENGTH`` characters (each Path pose repeats it);
start and goal must be in the same frame, and in ``global_frame`` when that is set.
There is no tf2 here, so nothing is transformed.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from ccc_planner_msgs.msg import CCCSegment, CCCTrajectory, LengthInterval, TimeInterval
from ccc_planner_msgs.srv import ComputePath, PlanFleet
from geometry_msgs.msg import Point, PoseStamped, Quaternion
from geometry_msgs.msg import Pose as PoseMsg
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.fleet import InfeasibleArrivalError
from ccc_planner.geometry import Pose, Segment, Trajectory, trajectory_from_dict

if TYPE_CHECKING:
    from ccc_planner.sampling import Samples

#: |q|^2 may differ from 1 by less than this and is then normalised (tf2's tolerance).
QUATERNION_NORM2_TOLERANCE = 1e-2
#: Largest accepted tilt (radians) of the pose's z axis from the world z axis (roll/pitch).
PLANAR_TILT_TOLERANCE = 1e-2
#: Longest accepted frame id (characters): every Path pose repeats it, so a 1 MB frame id with a
#: 50 000-pose Path would need 50 GB.
MAX_FRAME_ID_LENGTH = 4096
#: Points on one drawn circle marker (the first is repeated at the end to close it).
CIRCLE_MARKER_POINTS = 73
#: Marker sizes relative to the minimum turning radius (metres per metre of r_min).
SPHERE_DIAMETER_PER_R_MIN = 0.15
LINE_WIDTH_PER_R_MIN = 0.02

CHANGEOVER_NS = "changeover_points"
CIRCLES_NS = "circles"

ERROR_NONE = ComputePath.Response.NONE
ERROR_UNKNOWN = ComputePath.Response.UNKNOWN
ERROR_INVALID_INPUT = ComputePath.Response.INVALID_INPUT
ERROR_FRAME_MISMATCH = ComputePath.Response.FRAME_MISMATCH
ERROR_INFEASIBLE_LENGTH = ComputePath.Response.INFEASIBLE_LENGTH
#: ``~/plan_fleet`` only: no common arrival time in the window.
ERROR_INFEASIBLE_TIME = PlanFleet.Response.INFEASIBLE_TIME
#: builtin_interfaces/Time (and Duration) holds int32 seconds: the latest representable stamp, in whole seconds.
MAX_STAMP_SECONDS = 2**31 - 1
#: The first integer nanosecond time a builtin_interfaces/Time cannot hold (2**31 s).
STAMP_END_NS = (MAX_STAMP_SECONDS + 1) * 1_000_000_000
#: The times a builtin_interfaces/Time (or Duration) holds, as the refusals word it.
TIME_MSG_RANGE = f"at most {MAX_STAMP_SECONDS} s and 999999999 ns, not negative"


def fits_time_msg(ns: int | float) -> bool:
    """Whether nanoseconds ``ns`` (a ROS time or a duration; integer, or a float for a check before the exact
    stamps exist) fit a builtin_interfaces/Time (or Duration): 0 <= ns < 2**31 s (int32 sec, nanosec below 1e9)."""
    return 0 <= ns < STAMP_END_NS


def checked_stamp_ns(ns: int | float, name: str, value: object, what: str, hint: str = "") -> None:
    """Refuse a time ``ns`` (nanoseconds) that does not fit a builtin_interfaces/Time (:func:`fits_time_msg`).

    Raises:
        InvalidInputError: naming ``name`` and ``value``: ``what`` (e.g. "the arrival stamp") at ``ns`` must be
            ``TIME_MSG_RANGE`` to fit builtin_interfaces/Time, then ``hint`` (what to change), if any.
    """
    if not fits_time_msg(ns):
        raise InvalidInputError(name, value, f"{what} ({ns / 1e9:.9g} s) must be {TIME_MSG_RANGE} to fit "
                                             f"builtin_interfaces/Time{'; ' + hint if hint else ''}")


class FrameMismatchError(InvalidInputError):
    """Start and goal (or an input and ``global_frame``) are in different frames; nothing is transformed."""


def error_code(exc: BaseException | None) -> int:
    """The service error code (``ComputePath.Response`` constants, and ``PlanFleet.Response.INFEASIBLE_TIME``)
    for an exception (``None`` = success)."""
    if exc is None:
        return ERROR_NONE
    if isinstance(exc, FrameMismatchError):
        return ERROR_FRAME_MISMATCH
    if isinstance(exc, InfeasibleArrivalError):
        return ERROR_INFEASIBLE_TIME
    if isinstance(exc, UnreachableLengthError):
        return ERROR_INFEASIBLE_LENGTH
    if isinstance(exc, InvalidInputError):
        return ERROR_INVALID_INPUT
    return ERROR_UNKNOWN


def error_text(exc: BaseException) -> str:
    """One-line human-readable description of an error for logs, diagnostics and ``error_msg``."""
    if isinstance(exc, (InvalidInputError, UnreachableLengthError)):
        return str(exc)
    return f"unexpected {type(exc).__name__}: {exc}"


# --------------------------------------------------------------------------- orientation


def _finite(value: float) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def yaw_from_quaternion(q: Quaternion, name: str) -> float:
    """Heading (radians, CCW from +X) of a planar orientation; refuses malformed or tilted ones.

    Raises:
        InvalidInputError: non-finite component, zero quaternion, |q|^2 off from 1 by
            ``QUATERNION_NORM2_TOLERANCE`` or more, or tilt beyond ``PLANAR_TILT_TOLERANCE``.
    """
    comps = (q.x, q.y, q.z, q.w)
    value = {"x": q.x, "y": q.y, "z": q.z, "w": q.w}
    if not all(_finite(c) for c in comps):
        raise InvalidInputError(name, value, "quaternion components must be finite")
    norm2 = sum(c * c for c in comps)
    if norm2 == 0.0:
        raise InvalidInputError(name, value, "zero quaternion is not a rotation")
    if abs(norm2 - 1.0) >= QUATERNION_NORM2_TOLERANCE:
        raise InvalidInputError(
            name, value, f"quaternion is not normalised (|q|^2 = {norm2:.6g}, tolerance {QUATERNION_NORM2_TOLERANCE:g})"
        )
    n = math.sqrt(norm2)
    x, y, z, w = (c / n for c in comps)
    tilt = 2.0 * math.asin(min(1.0, math.sqrt(x * x + y * y)))
    if tilt > PLANAR_TILT_TOLERANCE:
        raise InvalidInputError(
            name,
            value,
            f"orientation is not planar: roll/pitch tilt {tilt:.6g} rad > {PLANAR_TILT_TOLERANCE:g} rad",
        )
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(theta: float) -> Quaternion:
    """Quaternion of a rotation by ``theta`` radians about +Z."""
    half = 0.5 * float(theta)
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


# --------------------------------------------------------------------------- poses and frames


def validate_frame_id(frame_id: str, name: str) -> str:
    """Return ``frame_id`` if it is usable: non-empty, no leading ``/``, at most ``MAX_FRAME_ID_LENGTH`` characters.

    Raises:
        InvalidInputError: empty frame id, one starting with ``/``, or a longer one.
    """
    if not frame_id:
        raise InvalidInputError(name, frame_id, "frame_id is empty")
    if len(frame_id) > MAX_FRAME_ID_LENGTH:
        raise InvalidInputError(
            name, frame_id, f"frame_id has {len(frame_id)} characters; at most {MAX_FRAME_ID_LENGTH} are accepted"
        )
    if frame_id.startswith("/"):
        raise InvalidInputError(
            name, frame_id, "frame_id must not start with '/' (ROS 2 frame ids have no leading slash)"
        )
    return frame_id


def validate_global_frame(frame_id: str) -> str:
    """Return a ``global_frame`` parameter value if valid: empty (no constraint) or a valid frame id."""
    return frame_id if frame_id == "" else validate_frame_id(frame_id, "global_frame")


def resolve_frame(start_frame: str, goal_frame: str, global_frame: str = "") -> str:
    """The common frame of start and goal.

    Raises:
        InvalidInputError: a frame id is empty or starts with ``/``.
        FrameMismatchError: start and goal differ, or differ from a non-empty ``global_frame``.
    """
    validate_frame_id(start_frame, "start.header.frame_id")
    validate_frame_id(goal_frame, "goal.header.frame_id")
    if start_frame != goal_frame:
        raise FrameMismatchError(
            "goal.header.frame_id", goal_frame, f"start is in frame {start_frame!r}; transforming is not supported"
        )
    if global_frame and start_frame != global_frame:
        raise FrameMismatchError("header.frame_id", start_frame, f"inputs must be in global_frame {global_frame!r}")
    return start_frame


def pose_from_msg(msg: PoseMsg, name: str) -> Pose:
    """Core pose (x m, y m, heading rad) of a geometry_msgs/Pose; z must be finite and is ignored.

    Raises:
        InvalidInputError: non-finite position or a refused orientation (see the module doc).
    """
    p = msg.position
    for label, v in (("x", p.x), ("y", p.y), ("z", p.z)):
        if not _finite(v):
            raise InvalidInputError(f"{name}.position.{label}", v, "must be finite")
    theta = yaw_from_quaternion(msg.orientation, f"{name}.orientation")
    return Pose(float(p.x), float(p.y), float(theta))


def poses_from_stamped(start: PoseStamped, goal: PoseStamped, global_frame: str = "") -> tuple[Pose, Pose, str]:
    """Validate a start/goal pair: returns ``(start pose, goal pose, common frame id)``.

    Frames are checked first, so a pose in a wrong frame reports FRAME_MISMATCH even if its values are odd.
    """
    frame = resolve_frame(start.header.frame_id, goal.header.frame_id, global_frame)
    return pose_from_msg(start.pose, "start.pose"), pose_from_msg(goal.pose, "goal.pose"), frame


def positive_finite(value: float, name: str, unit: str) -> float:
    """Return ``value`` as float if finite and > 0 (``unit`` only phrases the error).

    Raises:
        InvalidInputError: NaN, infinite, zero or negative.
    """
    if not _finite(value) or value <= 0.0:
        raise InvalidInputError(name, value, f"must be a finite number of {unit} > 0")
    return float(value)


# --------------------------------------------------------------------------- outputs


def intervals_to_msg(intervals: Iterable[tuple[float, float]]) -> list[LengthInterval]:
    """LengthInterval messages (metres; ``upper`` = inf when unbounded)."""
    return [LengthInterval(lower=float(lo), upper=float(hi)) for lo, hi in intervals]


def time_intervals_to_msg(intervals: Iterable[tuple[float, float]]) -> list[TimeInterval]:
    """TimeInterval messages (seconds; ``upper`` = inf when unbounded)."""
    return [TimeInterval(lower=float(lo), upper=float(hi)) for lo, hi in intervals]


def _point(xy: Sequence[float]) -> Point:
    return Point(x=float(xy[0]), y=float(xy[1]), z=0.0)


def segment_to_msg(seg: Segment) -> CCCSegment:
    """CCCSegment of a core Segment (signed_radius 0 and center (0, 0) for a straight)."""
    radius, center, start, end = seg.signed_radius, seg.center, seg.start, seg.end
    return CCCSegment(
        signed_radius=0.0 if radius is None else float(radius),
        center=Point() if center is None else _point(center),
        start_x=float(start[0]),
        start_y=float(start[1]),
        start_heading=float(start[2]),
        end_x=float(end[0]),
        end_y=float(end[1]),
        end_heading=float(end[2]),
        angle=float(seg.angle),
        length=float(seg.length),
    )


def trajectory_to_msg(traj: Trajectory, header: Header) -> CCCTrajectory:
    """CCCTrajectory of a core Trajectory (``r2`` = inf for a straight middle piece, ``k`` may be NaN)."""
    return CCCTrajectory(
        header=header,
        word=traj.word,
        length=float(traj.length),
        desired_length=float(traj.desired_length),
        r_min=float(traj.r_min),
        r1=float(traj.r1),
        r2=float(traj.r2),
        r3=float(traj.r3),
        k=float(traj.k),
        segments=[segment_to_msg(s) for s in traj.segments],
        changeover_points=[_point(p) for p in traj.changeover_points],
    )


def trajectory_from_msg(msg: CCCTrajectory, name: str) -> Trajectory | None:
    """The core Trajectory a CCCTrajectory describes (its segments); ``None`` if it has none (no path).

    Read by the core's one reader, :func:`ccc_planner.geometry.trajectory_from_dict` (a straight is
    ``signed_radius`` 0 here): it names the bad field, e.g. ``reference.segments[1].start`` for segments that do
    not join, or a non-finite number.
    """
    if not msg.segments:
        return None

    def finite_or_none(value: float) -> float | None:
        return value if math.isfinite(value) else None

    segments = [{"signed_radius": None if seg.signed_radius == 0.0 else seg.signed_radius,
                 "center": [seg.center.x, seg.center.y], "start": [seg.start_x, seg.start_y, seg.start_heading],
                 "end": [seg.end_x, seg.end_y, seg.end_heading], "angle": seg.angle, "length": seg.length}
                for seg in msg.segments]
    return trajectory_from_dict({"segments": segments, "r_min": msg.r_min, "r1": finite_or_none(msg.r1),
                                 "r2": finite_or_none(msg.r2), "r3": finite_or_none(msg.r3),
                                 "k": finite_or_none(msg.k), "desired_length": msg.desired_length}, name)


def cleared_trajectory_msg(header: Header, desired_length: float, r_min: float) -> CCCTrajectory:
    """The "no plan" trajectory published on failure: no segments, word "", length 0, radii NaN."""
    nan = math.nan
    return CCCTrajectory(
        header=header,
        word="",
        length=0.0,
        desired_length=float(desired_length) if _finite(desired_length) else nan,
        r_min=float(r_min),
        r1=nan,
        r2=nan,
        r3=nan,
        k=nan,
    )


def path_from_samples(samples: Samples, header: Header, pose_stamps: Sequence[TimeMsg] | None = None) -> Path:
    """nav_msgs/Path of sampled poses; orientations are the path heading.

    Args:
        samples: arrays ``.x``, ``.y`` (metres) and ``.theta`` (radians).
        header: frame and stamp of the path; every pose shares it unless ``pose_stamps`` is given.
        pose_stamps: optional per-pose stamps (e.g. the arrival time at each pose).
    """
    half = 0.5 * np.asarray(samples.theta, dtype=float)
    xs, ys = np.asarray(samples.x, dtype=float).tolist(), np.asarray(samples.y, dtype=float).tolist()
    qz, qw = np.sin(half).tolist(), np.cos(half).tolist()
    poses = []
    for i in range(len(xs)):  # fill the default sub-messages in place: 4x faster than nested constructors
        stamped = PoseStamped()
        stamped.header = header if pose_stamps is None else Header(frame_id=header.frame_id, stamp=pose_stamps[i])
        position, orientation = stamped.pose.position, stamped.pose.orientation
        position.x, position.y = xs[i], ys[i]
        orientation.z, orientation.w = qz[i], qw[i]
        poses.append(stamped)
    return Path(header=header, poses=poses)


def delete_all_marker(header: Header) -> Marker:
    """A DELETEALL marker with empty namespace (clears every marker of this publisher)."""
    return Marker(header=header, ns="", id=0, action=Marker.DELETEALL)


def _marker(header: Header, ns: str, marker_id: int, marker_type: int, color: ColorRGBA) -> Marker:
    m = Marker(header=header, ns=ns, id=marker_id, type=marker_type, action=Marker.ADD, color=color)
    m.pose.orientation.w = 1.0
    return m


def _circle_points(center: Sequence[float], radius: float) -> list[Point]:
    """``CIRCLE_MARKER_POINTS`` points (metres) closing the circle, a new list of shared ``Point`` messages:
    a node replanning one start and goal for new lengths draws the same terminal circles every time, and
    building the Points again each time would cost more than the rest of the markers (they are only
    serialized, never changed)."""
    return list(_cached_circle_points(float(center[0]), float(center[1]), float(radius)))


@functools.lru_cache(maxsize=32)
def _cached_circle_points(cx: float, cy: float, radius: float) -> tuple[Point, ...]:
    return tuple(Point(x=cx + radius * c, y=cy + radius * s) for c, s in _UNIT_CIRCLE)


#: cos and sin of the ``CIRCLE_MARKER_POINTS`` angles 2 pi i / (n - 1), i = 0 .. n - 1 (the last closes it).
_UNIT_CIRCLE = tuple((math.cos(2 * math.pi * i / (CIRCLE_MARKER_POINTS - 1)),
                      math.sin(2 * math.pi * i / (CIRCLE_MARKER_POINTS - 1))) for i in range(CIRCLE_MARKER_POINTS))


def markers_from_trajectory(traj: Trajectory, header: Header) -> MarkerArray:
    """Markers of a plan: DELETEALL (empty ns), then one sphere per changeover point (ns ``changeover_points``)
    and one LINE_STRIP circle per arc segment (ns ``circles``); sizes scale with r_min (metres)."""
    markers = [delete_all_marker(header)]
    size = SPHERE_DIAMETER_PER_R_MIN * float(traj.r_min)
    for i, p in enumerate(traj.changeover_points):
        m = _marker(header, CHANGEOVER_NS, i, Marker.SPHERE, ColorRGBA(r=1.0, g=0.5, b=0.0, a=1.0))
        m.pose.position = _point(p)
        m.scale.x = m.scale.y = m.scale.z = size
        markers.append(m)
    arcs = [s for s in traj.segments if s.signed_radius is not None and s.center is not None]
    for i, seg in enumerate(arcs):
        m = _marker(header, CIRCLES_NS, i, Marker.LINE_STRIP, ColorRGBA(r=0.6, g=0.6, b=0.6, a=0.6))
        m.scale.x = LINE_WIDTH_PER_R_MIN * float(traj.r_min)
        m.points = _circle_points(seg.center, abs(float(seg.signed_radius)))
        markers.append(m)
    return MarkerArray(markers=markers)


def clear_markers(header: Header) -> MarkerArray:
    """A MarkerArray holding a lone DELETEALL."""
    return MarkerArray(markers=[delete_all_marker(header)])
