"""The node's ``~/plan_fleet`` service (ccc_planner_msgs/srv/PlanFleet), free of node state.

:func:`fleet_request` validates a request with the checks of ``~/compute_path`` (frames first, then poses,
numbers, the objective), each error naming the vehicle (index and id) and the field; :func:`fill_plan_fleet`
calls :func:`ccc_planner.fleet.plan_fleet` and fills the response.  Times are seconds after the departure
``t0`` (the vehicles' common start stamp, else the node clock's now); each Path pose is stamped with the
time the vehicle reaches it at its speed, ``t0 + s / speed``, as in the node's arrival-time mode.

Raises only the refusals of :data:`ccc_planner.ros.planning.PLANNING_ERRORS` (``InfeasibleArrivalError``
is an ``UnreachableLengthError``); :func:`ccc_planner.ros.convert.error_code` maps them to error codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from ccc_planner_msgs.msg import FleetVehicle as FleetVehicleMsg
from ccc_planner_msgs.srv import PlanFleet
from std_msgs.msg import Header

from ccc_planner.errors import InvalidInputError
from ccc_planner.fleet import FleetPlan, FleetVehicle, plan_fleet
from ccc_planner.ros import convert
from ccc_planner.ros.parameters import Config
from ccc_planner.ros.planning import MAX_PATH_POSES, stamp_ns, time_msg
from ccc_planner.sampling import sample_trajectory
from ccc_planner.tracking import arrival_stamps_ns

#: Most vehicles one request may hold (one request must not take the node down).
MAX_FLEET_VEHICLES = 1000
#: Most characters of a vehicle id (it is repeated in every error message and in the response).
MAX_ID_LENGTH = 256
#: Most poses of all the Paths of one response together (as many as one ``~/compute_path`` Path may hold);
#: beyond, every Path is sampled more coarsely (the response's ``path_step`` says so).
MAX_FLEET_PATH_POSES = MAX_PATH_POSES
#: Poses of a Path beyond its length / step: the two joins and the end (as in planning.path_message).
EXTRA_POSES_PER_PATH = 4


@dataclass(frozen=True)
class FleetRequest:
    """A validated PlanFleet request: core vehicles (ids as strings), the common frame, the departure stamp
    (integer ns; 0 when every start stamp is 0), the window (s; ``latest`` ``None`` = unbounded), the
    desired time (s or ``None``) and the objective."""

    vehicles: tuple[FleetVehicle, ...]
    frame: str
    departure_ns: int
    earliest: float
    latest: float | None
    desired_time: float | None
    objective: str


def vehicle_label(index: int, ident: str) -> str:
    """How errors name a vehicle, e.g. ``vehicles[2] (id 'b')``."""
    return f"vehicles[{index}] (id {ident!r})"


def _labelled(exc: InvalidInputError, label: str) -> InvalidInputError:
    """The same refusal (same type: FrameMismatchError stays one) with ``label`` before the field name."""
    return type(exc)(f"{label}.{exc.name}", exc.value, exc.reason)


def _finite(value: float, name: str) -> float:
    if not math.isfinite(value):
        raise InvalidInputError(name, value, "must be a finite number of s")
    return float(value)


def _optional(flag: bool, value: float, name: str) -> float | None:
    """``value`` (finite, seconds) when ``flag`` is set, else ``None`` (``value`` must then be 0)."""
    if flag:
        if not math.isfinite(value):
            raise InvalidInputError(name, value, f"must be a finite number of s (has_{name} false: none)")
        return float(value)
    if value != 0.0:
        raise InvalidInputError(name, value, f"is used only when has_{name} is true (set it, or leave {name} 0)")
    return None


def _vehicle_id(index: int, msg: FleetVehicleMsg) -> str:
    if len(msg.id) > MAX_ID_LENGTH:
        raise InvalidInputError(f"vehicles[{index}].id", msg.id, f"has {len(msg.id)} characters; at most "
                                f"{MAX_ID_LENGTH} are accepted")
    return msg.id or str(index)


def _frame(index: int, ident: str, msg: FleetVehicleMsg, first_frame: str | None, global_frame: str) -> str:
    """The frame of vehicle ``index``: its start and goal agree, and agree with vehicle 0 (and global_frame)."""
    label = vehicle_label(index, ident)
    try:
        frame = convert.resolve_frame(msg.start.header.frame_id, msg.goal.header.frame_id, global_frame)
    except InvalidInputError as exc:
        raise _labelled(exc, label) from None
    if first_frame is not None and frame != first_frame:
        raise convert.FrameMismatchError(f"{label}.start.header.frame_id", frame,
                                         f"vehicles[0] is in frame {first_frame!r}; every vehicle must be in "
                                         "one frame (transforming is not supported)")
    return frame


def _vehicle(index: int, ident: str, msg: FleetVehicleMsg, cfg: Config) -> FleetVehicle:
    """The core vehicle of a message: poses checked as compute_path does; r_min and speed 0 = the parameters."""
    label = vehicle_label(index, ident)
    start = convert.pose_from_msg(msg.start.pose, f"{label}.start.pose")
    goal = convert.pose_from_msg(msg.goal.pose, f"{label}.goal.pose")
    r_min = cfg.r_min if msg.r_min == 0.0 else convert.positive_finite(msg.r_min, f"{label}.r_min", "m")
    speed = cfg.speed if msg.speed == 0.0 else convert.positive_finite(msg.speed, f"{label}.speed", "m/s")
    offset = _finite(msg.offset, f"{label}.offset")
    return FleetVehicle(tuple(start), tuple(goal), r_min=r_min, speed=speed, offset=offset, id=ident)


def _departure_ns(vehicles: list[FleetVehicleMsg], ids: list[str]) -> int:
    """The common start stamp (ns), 0 when every start stamp is 0; unequal stamps are refused."""
    stamps = [stamp_ns(v.start.header.stamp) for v in vehicles]
    for index, ns in enumerate(stamps):
        if ns != stamps[0]:
            raise InvalidInputError(
                f"{vehicle_label(index, ids[index])}.start.header.stamp", ns / 1e9,
                f"every vehicle departs together: the start stamps must be equal (or all 0); vehicles[0] "
                f"departs at {stamps[0] / 1e9:.9f} s",
            )
    return stamps[0]


def fleet_request(request: PlanFleet.Request, cfg: Config) -> FleetRequest:
    """Validate a PlanFleet request (``objective`` "" = the parameter); raises InvalidInputError (or
    FrameMismatchError) naming the vehicle and the field. Frames are checked before any pose value."""
    vehicles = list(request.vehicles)
    if not vehicles:
        raise InvalidInputError("vehicles", [], "needs at least one vehicle")
    if len(vehicles) > MAX_FLEET_VEHICLES:
        raise InvalidInputError("vehicles", f"{len(vehicles)} vehicles",
                                f"at most {MAX_FLEET_VEHICLES} vehicles per request")
    ids = [_vehicle_id(index, v) for index, v in enumerate(vehicles)]
    frame = None
    for index, v in enumerate(vehicles):
        frame = _frame(index, ids[index], v, frame, cfg.global_frame)
    assert frame is not None
    departure = _departure_ns(vehicles, ids)
    core = tuple(_vehicle(index, ids[index], v, cfg) for index, v in enumerate(vehicles))
    return FleetRequest(
        vehicles=core, frame=frame, departure_ns=departure,
        earliest=_finite(request.earliest, "earliest"),
        latest=_optional(request.has_latest, request.latest, "latest"),
        desired_time=_optional(request.has_desired_time, request.desired_time, "desired_time"),
        objective=request.objective or cfg.objective,
    )


def reset_response(response: PlanFleet.Response) -> None:
    """NaN for the numbers a failed request leaves without a value (a 0 would look like an answer)."""
    response.arrival_time = math.nan
    response.path_step = math.nan
    response.min_separation = math.nan
    response.separation_time = math.nan
    response.separation_time_step = math.nan


def path_step(plan: FleetPlan, resolution: float) -> float:
    """Arc-length step (m) of the Paths: ``resolution``, coarser if the Paths would hold more than
    ``MAX_FLEET_PATH_POSES`` poses together (about length / step + ``EXTRA_POSES_PER_PATH`` each)."""
    total = sum(p.length for p in plan.paths)
    return max(resolution, total / (MAX_FLEET_PATH_POSES - EXTRA_POSES_PER_PATH * len(plan.paths)))


def _check_stamps_fit(plan: FleetPlan, departure_ns: int) -> None:
    """The last pose stamp of every Path (t0 + T + offset) must fit builtin_interfaces/Time."""
    index = int(np.argmax(plan.arrival_times))
    arrival = plan.arrival_times[index]
    convert.checked_stamp_ns(departure_ns + arrival * 1e9, f"{vehicle_label(index, plan.ids[index])} arrival stamp",
                             departure_ns / 1e9 + arrival,
                             f"t0 {departure_ns / 1e9:.9g} s + arrival time {arrival:.9g} s")


def fill_plan_fleet(fleet: FleetRequest, response: PlanFleet.Response, cfg: Config, stamp: TimeMsg) -> None:
    """Plan the fleet and fill ``response``: headers stamped ``stamp``, departure = the request's start
    stamp or, when that is 0, ``stamp``. Raises the PLANNING_ERRORS (InfeasibleArrivalError: no common time)."""
    plan = plan_fleet(list(fleet.vehicles), fleet.earliest, fleet.latest, fleet.desired_time, fleet.objective,
                      resolution=cfg.path_resolution)
    departure_ns = fleet.departure_ns or stamp_ns(stamp)
    _check_stamps_fit(plan, departure_ns)
    header = Header(frame_id=fleet.frame, stamp=stamp)
    step = path_step(plan, cfg.path_resolution)
    paths = []
    for traj, speed in zip(plan.paths, plan.speeds):
        samples = sample_trajectory(traj, step)
        stamps = arrival_stamps_ns(samples.s, speed, departure_ns)
        paths.append(convert.path_from_samples(samples, header, [time_msg(int(ns)) for ns in stamps]))
    response.departure = time_msg(departure_ns)
    response.arrival_time = float(plan.arrival_time)
    response.desired_time_met = plan.desired_time_met is not False
    response.note = plan.note
    response.feasible_times = convert.time_intervals_to_msg(plan.feasible_times)
    response.ids = [str(i) for i in plan.ids]
    response.arrival_times = [float(t) for t in plan.arrival_times]
    response.lengths = [float(p.length) for p in plan.paths]
    response.paths = paths
    response.trajectories = [convert.trajectory_to_msg(p, header) for p in plan.paths]
    response.path_step = float(step)
    if plan.min_separation is not None and plan.separation_pair is not None:
        response.min_separation = float(plan.min_separation)
        response.separation_ids = [str(i) for i in plan.separation_pair]
        response.separation_time = float(plan.separation_time)
        response.separation_time_step = float(plan.separation_time_step)
    response.error_code = convert.ERROR_NONE
