"""One planning request of the node, free of node state: validate the inputs, plan, build the output messages.

Raises only the documented refusals (:class:`~ccc_planner.errors.InvalidInputError`, its subclass
``FrameMismatchError``, :class:`~ccc_planner.errors.UnreachableLengthError`); the node maps them to
service error codes with :func:`ccc_planner.ros.convert.error_code`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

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
from ccc_planner.sampling import sample_trajectory
from ccc_planner.tracking import arrival_stamps_ns

if TYPE_CHECKING:
    from ccc_planner.arrival import ArrivalPlan

#: A Path holds at most this many poses; longer paths are sampled more coarsely (and the
#: diagnostic says so) so that a huge desired length cannot exhaust memory.
MAX_PATH_POSES = 50_000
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
    start_ns = 0 if start_stamp is None else stamp_ns(start_stamp)
    # in float nanoseconds (inf for 1e300 s): a check before planning; the Path's own stamps are checked exactly
    convert.checked_stamp_ns(start_ns + seconds * 1e9, "desired_arrival_time", target.value,
                             f"the arrival stamp (start stamp {start_ns / 1e9:.9g} s + time)")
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


def sampled_path(traj: Trajectory, header: Header, cfg: Config, serialized: bool = False,
                 stamps_of: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[Path | bytes, int, float | None]:
    """Sampled Path (as CDR bytes if ``serialized``), its pose count, and the coarsened step (metres) if
    MAX_PATH_POSES forced one. With ``stamps_of`` each pose is stamped ``stamps_of(its arc lengths, m)`` (int64 ns),
    else with ``header``'s stamp."""
    step = cfg.path_resolution
    coarsened = None
    if traj.length / step > MAX_PATH_POSES - 4:  # grid points + the two joins + the end
        step = coarsened = traj.length / (MAX_PATH_POSES - 4)
    samples = sample_trajectory(traj, step)
    stamps = None if stamps_of is None else stamps_of(samples.s)
    if serialized:
        return fast_path.path_from_samples(samples, header, stamps), len(samples.s), coarsened
    pose_stamps = None if stamps is None else [time_msg(ns) for ns in stamps.tolist()]
    return convert.path_from_samples(samples, header, pose_stamps), len(samples.s), coarsened


def path_message(
    result: PlanResult, header: Header, cfg: Config, serialized: bool = False
) -> tuple[Path | bytes, int, float | None]:
    """:func:`sampled_path` of a plan. In arrival-time mode each pose is stamped with its arrival time at ``speed``
    from the start stamp (the header's if that is 0): :func:`ccc_planner.tracking.arrival_stamps_ns`."""
    stamps_of = None
    if result.target.kind == "time":
        t0 = stamp_ns(result.start_stamp) or stamp_ns(header.stamp)

        def stamps_of(s: np.ndarray) -> np.ndarray:
            stamps = arrival_stamps_ns(s, cfg.speed, t0)
            convert.checked_stamp_ns(int(stamps[-1]), "desired_arrival_time", result.target.value, "the arrival stamp")
            return stamps

    return sampled_path(result.trajectory, header, cfg, serialized, stamps_of)


def _outputs(traj: Trajectory, header: Header, path: Path | bytes, count: int, coarsened: float | None) -> PlanOutputs:
    return PlanOutputs(
        path=path,
        pose_count=count,
        markers=convert.markers_from_trajectory(traj, header),
        trajectory=convert.trajectory_to_msg(traj, header),
        coarsened_step=coarsened,
    )


def plan_outputs(result: PlanResult, stamp: TimeMsg, cfg: Config, serialized: bool) -> PlanOutputs:
    """Build every output message of a plan (nothing is published if one of them fails)."""
    header = Header(frame_id=result.frame, stamp=stamp)
    return _outputs(result.trajectory, header, *path_message(result, header, cfg, serialized=serialized))


def scheduled_outputs(plan: ArrivalPlan, frame: str, stamp: TimeMsg, cfg: Config, serialized: bool) -> PlanOutputs:
    """The output messages of an arrival plan: each Path pose stamped with the time it is due,
    :meth:`ccc_planner.arrival.ArrivalPlan.stamps_ns` (``start_ns`` + s / the plan's speed); the header stamped
    ``stamp``."""

    def stamps_of(s: np.ndarray) -> np.ndarray:
        stamps = plan.stamps_ns(s)
        last = int(stamps[-1])
        convert.checked_stamp_ns(last, "the plan's arrival time", last / 1e9, "the arrival stamp",
                                 "give an earlier deadline")
        return stamps

    header = Header(frame_id=frame, stamp=stamp)
    return _outputs(plan.path, header, *sampled_path(plan.path, header, cfg, serialized, stamps_of))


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
