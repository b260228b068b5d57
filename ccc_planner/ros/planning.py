"""One planning request of the node, free of node state: validate the inputs, plan, build the output messages.

Raises only the documented refusals (:class:`~ccc_planner.errors.InvalidInputError`, its subclass
``FrameMismatchError``, :class:`~ccc_planner.errors.UnreachableLengthError`); the node maps them to
service error codes with :func:`ccc_planner.ros.convert.error_code`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from ccc_planner_msgs.msg import CCCTrajectory
from ccc_planner_msgs.srv import ComputePath, GetReachableLengths
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from ccc_planner import plan, plan_with_reachability, reachable_lengths
from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.geometry import Pose, Trajectory
from ccc_planner.ros import convert, fast_path
from ccc_planner.ros.parameters import REQUEST_OBJECTIVES, Config
from ccc_planner.sampling import arrival_times, sample_trajectory

#: A Path holds at most this many poses; longer paths are sampled more coarsely (and the
#: diagnostic says so) so that a huge desired length cannot exhaust memory.
MAX_PATH_POSES = 50_000
#: builtin_interfaces/Time holds int32 seconds: the latest representable stamp, in seconds.
MAX_STAMP_SECONDS = 2**31 - 1
#: The refusals of a planning request (anything else is a bug, reported as UNKNOWN).
PLANNING_ERRORS = (InvalidInputError, UnreachableLengthError)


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

    path: Path | bytes  # bytes: the serialized Path (see fast_path.path_from_samples)
    pose_count: int
    markers: MarkerArray
    trajectory: CCCTrajectory
    coarsened_step: float | None


def stamp_ns(stamp: TimeMsg) -> int:
    """builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def checked_time_ns(stamp: TimeMsg, name: str) -> int:
    """A builtin_interfaces Time or Duration as integer nanoseconds, refusing a non-normalised one.

    Raises:
        InvalidInputError: ``nanosec`` >= 1e9 (named ``name.nanosec``; it would shift the time silently).
    """
    if not 0 <= int(stamp.nanosec) < 1_000_000_000:
        raise InvalidInputError(f"{name}.nanosec", int(stamp.nanosec), "must be < 1000000000 (a normalised time)")
    return stamp_ns(stamp)


def time_msg(ns: int) -> TimeMsg:
    """builtin_interfaces/Time of integer nanoseconds."""
    return TimeMsg(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def desired_length_of(target: Target, speed: float, start_stamp: TimeMsg | None = None) -> float:
    """Validated desired length in metres of a target (time targets scale by ``speed`` m/s).

    Raises:
        InvalidInputError: not a finite positive number, or (time targets) an arrival time whose stamp
            (``start_stamp`` + time) does not fit builtin_interfaces/Time.
    """
    if target.kind != "time":
        return convert.positive_finite(target.value, "desired_length", "m")
    seconds = convert.positive_finite(target.value, "desired_arrival_time", "s")
    start_s = 0 if start_stamp is None else stamp_ns(start_stamp) / 1e9
    if start_s + seconds > MAX_STAMP_SECONDS:
        raise InvalidInputError(
            "desired_arrival_time", target.value,
            f"the arrival stamp (start stamp {start_s:.9g} s + time) must fit builtin_interfaces/Time "
            f"(at most {MAX_STAMP_SECONDS} s)",
        )
    return speed * seconds


def plan_poses(start: Pose, goal: Pose, length: float, r_min: float, objective: str,
               reference: Trajectory | None = None) -> tuple[Trajectory, tuple[tuple[float, float], ...]]:
    """The core's plan of ``length`` m and the reachable lengths (m), for every objective of
    ``REQUEST_OBJECTIVES`` (``nearest`` keeps ``reference``'s family; the core refuses a missing one)."""
    if objective not in REQUEST_OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(REQUEST_OBJECTIVES)}")
    if objective in ("continuous", "nearest"):
        traj = plan(start, goal, length, r_min=r_min, objective=objective, reference=reference)
        return traj, tuple(reachable_lengths(start, goal, r_min=r_min).intervals)
    traj, reach = plan_with_reachability(start, goal, length, r_min=r_min, objective=objective)
    return traj, tuple(reach.intervals)


def plan_request(start: PoseStamped, goal: PoseStamped, target: Target, cfg: Config, objective: str,
                 reference: Trajectory | None = None) -> PlanResult:
    """Validate the inputs and plan; raises InvalidInputError / FrameMismatchError / UnreachableLengthError."""
    if objective not in REQUEST_OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(REQUEST_OBJECTIVES)}")
    start_pose, goal_pose, frame = convert.poses_from_stamped(start, goal, cfg.global_frame)
    length = desired_length_of(target, cfg.speed, start.header.stamp)
    try:
        traj, reach = plan_poses(start_pose, goal_pose, length, cfg.r_min, objective, reference)
    except UnreachableLengthError as exc:
        if target.kind == "time":
            raise UnreachableLengthError(
                length, exc.reachable, what="arrival time", unit="s", scale=cfg.speed
            ) from None
        raise
    except InvalidInputError as exc:
        if target.kind == "time" and exc.name == "length":
            raise InvalidInputError(
                "desired_arrival_time", target.value, f"{exc.reason} (length = speed {cfg.speed:g} m/s x time)"
            ) from None
        raise
    return PlanResult(traj, frame, reach, target, start.header.stamp)


def path_message(
    result: PlanResult, header: Header, cfg: Config, serialized: bool = False
) -> tuple[Path | bytes, int, float | None]:
    """Sampled Path (as CDR bytes if ``serialized``), its pose count, and the coarsened step (metres) if
    MAX_PATH_POSES forced one. In arrival-time mode each pose is stamped with its arrival time at ``speed``."""
    traj = result.trajectory
    step = cfg.path_resolution
    coarsened = None
    if traj.length / step > MAX_PATH_POSES - 4:  # grid points + the two joins + the end
        step = coarsened = traj.length / (MAX_PATH_POSES - 4)
    samples = sample_trajectory(traj, step)
    stamps_ns = None
    if result.target.kind == "time":
        t0 = stamp_ns(result.start_stamp) or stamp_ns(header.stamp)
        stamps_ns = [t0 + round(seconds * 1e9) for seconds in arrival_times(samples, cfg.speed).tolist()]
        if stamps_ns and stamps_ns[-1] >= (MAX_STAMP_SECONDS + 1) * 1_000_000_000:
            raise InvalidInputError(
                "desired_arrival_time", result.target.value,
                f"the arrival stamp must fit builtin_interfaces/Time (at most {MAX_STAMP_SECONDS} s)",
            )
    if serialized:
        stamps = None if stamps_ns is None else np.array(stamps_ns, dtype=np.int64)
        return fast_path.path_from_samples(samples, header, stamps), len(samples.s), coarsened
    pose_stamps = None if stamps_ns is None else [time_msg(ns) for ns in stamps_ns]
    return convert.path_from_samples(samples, header, pose_stamps), len(samples.s), coarsened


def plan_outputs(result: PlanResult, stamp: TimeMsg, cfg: Config, serialized: bool) -> PlanOutputs:
    """Build every output message of a plan (nothing is published if one of them fails)."""
    header = Header(frame_id=result.frame, stamp=stamp)
    path, count, coarsened = path_message(result, header, cfg, serialized=serialized)
    return PlanOutputs(
        path=path,
        pose_count=count,
        markers=convert.markers_from_trajectory(result.trajectory, header),
        trajectory=convert.trajectory_to_msg(result.trajectory, header),
        coarsened_step=coarsened,
    )


def scheduled_outputs(traj: Trajectory, frame: str, start_ns: int, stamp: TimeMsg, cfg: Config,
                      serialized: bool) -> PlanOutputs:
    """The output messages of a path the vehicle starts at ``start_ns`` (ns of ROS time): each Path pose
    stamped with the time it is due, ``start_ns`` + s / ``speed``; the header stamped ``stamp``."""
    seconds = max(float(traj.length), 0.0) / cfg.speed
    arrival_s = start_ns / 1e9 + seconds
    if arrival_s >= MAX_STAMP_SECONDS + 1:
        raise InvalidInputError("the plan's arrival time", arrival_s, f"must fit builtin_interfaces/Time (at most "
                                f"{MAX_STAMP_SECONDS} s): give an earlier deadline")
    result = PlanResult(traj, frame, (), Target("time", seconds), time_msg(start_ns))
    return plan_outputs(result, stamp, cfg, serialized)


def fill_compute_path(
    request: ComputePath.Request, response: ComputePath.Response, cfg: Config, stamp: TimeMsg
) -> None:
    """Answer a ``~/compute_path`` request (outputs stamped ``stamp``); raises the PLANNING_ERRORS."""
    target = Target("length", request.desired_length)
    reference = convert.trajectory_from_msg(request.reference, "reference")
    result = plan_request(request.start, request.goal, target, cfg, request.objective or cfg.objective, reference)
    reference_frame = request.reference.header.frame_id
    if reference is not None and reference_frame and reference_frame != result.frame:
        raise convert.FrameMismatchError("reference.header.frame_id", reference_frame,
                                         f"start and goal are in frame {result.frame!r}; transforming is not supported")
    header = Header(frame_id=result.frame, stamp=stamp)
    response.path, _, _ = path_message(result, header, cfg)
    response.trajectory = convert.trajectory_to_msg(result.trajectory, header)
    response.reachable = convert.intervals_to_msg(result.reachable)
    response.error_code = convert.ERROR_NONE


def fill_reachable_lengths(
    request: GetReachableLengths.Request, response: GetReachableLengths.Response, cfg: Config
) -> None:
    """Answer a ``~/get_reachable_lengths`` request (``r_min`` exactly 0 = the parameter); raises the
    PLANNING_ERRORS."""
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
