"""Fleet arrival: paths of lengths that make several vehicles arrive together (or in a fixed order).

Vehicle ``i`` has start ``A_i``, goal ``B_i`` (one frame for all), minimum turning radius ``r_i``
(metres), constant speed ``v_i > 0`` (m/s) and arrival offset ``d_i`` (seconds): it arrives at
``T + d_i``; all depart at ``t = 0``.  With ``R_i`` its reachable-length set (Chen et al.; the
paper's Theorem on maximal reachable lengths), the feasible common times are

    ``F = { T : T + d_i >= 0 and v_i (T + d_i) in R_i for every i }``,

a union of closed intervals (isolated points where poses coincide: length 0).  :func:`plan_fleet`
checks the fleet vectorised (:class:`FleetColumns`), computes every ``R_i`` once, vectorised
(:func:`ccc_planner.reachability.intervals_and_pieces_unchecked`, as :func:`ccc_planner.batch.plan_batch`
does), intersects them exactly (:mod:`ccc_planner.time_sets`), picks ``T`` (the earliest in the window, or
``desired_time`` / the nearest feasible time to it) and plans every path of length ``v_i (T + d_i)`` with one
vectorised search over the whole fleet from those very sets (:func:`plan_reachable`; on a Dask cluster
:func:`~ccc_planner.batch.plan_batch`, the same paths).  It also reports the smallest distance between two
vehicles at equal times (:func:`ccc_planner.separation.min_separation`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from . import time_sets
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError, format_intervals
from .geometry import (
    MAX_LENGTH_RATIO,
    MAX_UNREDUCED_HEADING,
    TWO_PI,
    Trajectory,
    as_number,
    as_pose,
    check_supported,
    check_supported_rows,
    positive_finite,
    reduced_heading,
)
from .reachability import (
    ReachableIntervals,
    intervals_and_pieces_unchecked,
    reachable_intervals,
)
from .separation import SEPARATION_RESOLUTION, min_separation
from .solver import OBJECTIVES, plan, validated_query
from .tolerances import ACCEPT_TOL

#: Queries :func:`plan_reachable` searches together (each is searched independently of the others: this only
#: trades numpy's per-call cost against cache misses); as many as a task of ``plan_batch`` on a cluster.
PLAN_CHUNK = 1024


@dataclass(frozen=True)
class FleetVehicle:
    """One vehicle of a fleet.

    Attributes:
        start, goal: poses ``(x m, y m, heading rad)``, all vehicles in one frame.
        r_min: minimum turning radius, metres (> 0).
        speed: constant speed, m/s (> 0).
        offset: arrival offset ``d``, seconds: the vehicle arrives at ``T + offset``.
        id: a label echoed in results and errors (default: the vehicle's index).
    """

    start: Sequence[float]
    goal: Sequence[float]
    r_min: float = 1.0
    speed: float = 1.0
    offset: float = 0.0
    id: Any = None


@dataclass(frozen=True)
class FleetPlan:
    """The result of :func:`plan_fleet`.

    Attributes:
        arrival_time: the common time ``T``, seconds.
        feasible_times: ``F`` within the window, sorted closed intervals ``(lo, hi)`` in seconds
            (``hi = inf`` for the unbounded one; ``lo == hi`` an isolated point).
        paths: each vehicle's path of length ``speed * (T + offset)``, in input order.
        ids: each vehicle's id (its index where none was given).
        arrival_times: ``T + offset`` per vehicle, seconds.
        speeds, offsets: per vehicle, m/s and seconds.
        desired_time: the requested ``T`` (seconds) or ``None``.
        desired_time_met: ``True`` when ``T == desired_time``; ``False`` when ``T`` is the nearest feasible
            time instead (``note`` says so); ``None`` without a desired time.
        note: a sentence when the desired time was moved, else ``""``.
        min_separation: the smallest distance (metres) between two vehicles at equal sample times while
            both travel (``None`` for one vehicle or when not computed); ``separation_pair``: their ids,
            ``separation_time``: when (seconds), ``separation_time_step``: the sampling step (seconds).
        window: ``(earliest, latest)`` seconds (``latest = inf`` when unbounded).
        vehicle_times: each vehicle's own feasible times ``T`` (seconds; ``F`` is their intersection), as
            closed intervals.
    """

    arrival_time: float
    feasible_times: tuple[tuple[float, float], ...]
    paths: tuple[Trajectory, ...]
    ids: tuple[Any, ...]
    arrival_times: tuple[float, ...]
    speeds: tuple[float, ...]
    offsets: tuple[float, ...]
    desired_time: float | None = None
    desired_time_met: bool | None = None
    note: str = ""
    min_separation: float | None = None
    separation_pair: tuple[Any, Any] | None = None
    separation_time: float | None = None
    separation_time_step: float | None = None
    window: tuple[float, float] = field(default=(0.0, math.inf))
    vehicle_times: tuple[tuple[tuple[float, float], ...], ...] = ()


class InfeasibleArrivalError(UnreachableLengthError):
    """No common arrival time satisfies every vehicle within the window (or none at all).

    Attributes:
        feasible_times: ``F`` without the window (seconds), so a caller can widen the window.
        window: ``(earliest, latest)`` seconds (``latest = inf`` when unbounded).
        Also those of :class:`UnreachableLengthError`, in seconds: ``reachable`` (= ``feasible_times``),
        ``nearest_below``, ``nearest_above`` of ``desired_length`` (the desired time, else ``earliest``).
    """

    def __init__(self, feasible_times: Sequence[tuple[float, float]], window: tuple[float, float],
                 desired_time: float | None = None) -> None:
        self.window = (float(window[0]), float(window[1]))
        self.desired_time = desired_time
        reference = self.window[0] if desired_time is None else desired_time
        super().__init__(reference, feasible_times, what="common arrival time", unit="s")
        self.feasible_times = self.reachable
        shown = format_intervals(self.feasible_times) if self.feasible_times else "none"
        message = (f"no common arrival time in the window [{self.window[0]:.9g}, {self.window[1]:.9g}] s; "
                   f"feasible common arrival times: {shown} s")
        self.args = (message,)

    def __str__(self) -> str:
        return self.args[0]

    def __reduce__(self):  # picklable (a cluster worker sends it back): rebuilt from its arguments
        return type(self), (self.feasible_times, self.window, self.desired_time)


# ---------------------------------------------------------------------------------------------
# Input


def _finite(value: object, name: str) -> float:
    """A finite real number (not a bool or text: :func:`ccc_planner.geometry.as_number`), as a float."""
    v = as_number(value, name)
    if not math.isfinite(v):
        raise InvalidInputError(name, value, "must be finite")
    return v


VEHICLE_FIELDS = ("start", "goal", "r_min", "speed", "offset", "id")


_FIELD_SET = frozenset(VEHICLE_FIELDS)
_DEFAULTS = {item.name: item.default for item in fields(FleetVehicle) if item.name in VEHICLE_FIELDS[2:]}


def vehicle_fields(value: object, index: int) -> tuple:
    """The raw fields ``(start, goal, r_min, speed, offset, id)`` of a :class:`FleetVehicle` or of a mapping with
    its field names (defaults as :class:`FleetVehicle`; not yet validated); raises InvalidInputError."""
    if isinstance(value, FleetVehicle):
        return value.start, value.goal, value.r_min, value.speed, value.offset, value.id
    if not isinstance(value, Mapping):
        raise InvalidInputError(f"vehicles[{index}]", value, "a vehicle is a FleetVehicle or a mapping")
    if not _FIELD_SET.issuperset(value):
        unknown = sorted(set(value) - _FIELD_SET, key=str)
        raise InvalidInputError(f"vehicles[{index}]", dict(value), f"unknown field(s) {', '.join(map(str, unknown))}")
    missing = [key for key in ("start", "goal") if key not in value]
    if missing:
        raise InvalidInputError(f"vehicles[{index}]", dict(value), f"missing {', '.join(missing)}")
    return (value["start"], value["goal"], *(value.get(name, default) for name, default in _DEFAULTS.items()))


class FleetColumns:
    """A validated fleet as columns: ``ids``, (N, 3) ``starts`` and ``goals`` (metres, radians), (N,) ``r_mins``
    (m), ``speeds`` (m/s), ``offsets`` (s).  Raises :class:`InvalidInputError` naming the vehicle and field.

    Plain input (every field a float or int, every pose a 3-list or 3-tuple) is checked vectorised
    (:func:`plain_table`); anything else, and any fleet with a bad value, goes through the per-vehicle checks,
    which name the first bad vehicle and field."""

    def __init__(self, vehicles: object) -> None:
        if isinstance(vehicles, (str, bytes, Mapping)) or not isinstance(vehicles, Sequence):
            raise InvalidInputError("vehicles", vehicles, "must be a list of vehicles")
        if not vehicles:
            raise InvalidInputError("vehicles", vehicles, "needs at least one vehicle")
        plain = plain_table(vehicles)
        ids, table = plain if plain is not None else checked_table(vehicles)
        seen: dict[Any, int] = {}
        for index, ident in enumerate(ids):
            try:
                first = seen.setdefault(ident, index)
            except TypeError:
                raise InvalidInputError(f"vehicles[{index}].id", ident, "must be hashable (e.g. a string)") from None
            if first != index:
                raise InvalidInputError(f"vehicles[{index}].id", ident, f"repeats the id of vehicles[{first}]")
        self.ids = tuple(ids)
        # contiguous copies: numpy's loops over strided views may round differently from those over the arrays
        # plan_batch builds (the paths must not depend on whether a cluster searched them)
        self.starts, self.goals = np.ascontiguousarray(table[:, 0:3]), np.ascontiguousarray(table[:, 3:6])
        self.r_mins, self.speeds, self.offsets = (np.ascontiguousarray(table[:, k]) for k in (6, 7, 8))


def checked_table(vehicles: Sequence) -> tuple[list, np.ndarray]:
    """The ids and the (N, 9) table ``start, goal, r_min, speed, offset`` of ``vehicles``, each vehicle checked on
    its own (:func:`ccc_planner.geometry.as_pose`, ...): the first bad field raises, naming vehicle and field."""
    ids, rows = [], []
    for index, raw in enumerate(vehicles):
        start, goal, r_min, speed, offset, ident = vehicle_fields(raw, index)
        try:  # the field names get the vehicle's label only on an error (per vehicle it costs)
            start, goal = as_pose(start, "start"), as_pose(goal, "goal")
            r_min, speed = positive_finite(r_min, "r_min"), positive_finite(speed, "speed")
            offset = _finite(offset, "offset")
            check_supported(start, goal, r_min)
        except InvalidInputError as exc:
            label = f"vehicles[{index}]" + ("" if ident is None else f" (id {ident!r})")
            raise InvalidInputError(f"{label}.{exc.name}", exc.value, exc.reason) from None
        rows.append((*start, *goal, r_min, speed, offset))
        ids.append(index if ident is None else ident)
    return ids, np.array(rows, dtype=float)


#: Field values :func:`plain_table` converts itself (``bool`` is not one: it is refused by the checks).
_PLAIN_NUMBERS = frozenset({float, int})
_PLAIN_POSES = frozenset({list, tuple})


def plain_table(vehicles: Sequence) -> tuple[list, np.ndarray] | None:
    """:func:`checked_table` of plain vehicles, vectorised: ``None`` (the caller checks vehicle by vehicle) unless
    every vehicle is a :class:`FleetVehicle` or a mapping of known fields with a start and a goal that are lists
    or tuples of three floats or ints, every number is a float or an int, and every row passes the checks of
    :func:`checked_table` (finite; r_min, speed > 0; :func:`ccc_planner.geometry.check_supported_rows`).  Headings
    beyond ``MAX_UNREDUCED_HEADING`` are reduced as :func:`ccc_planner.geometry.as_pose` does."""
    ids, rows = [], []
    for index, raw in enumerate(vehicles):
        try:
            start, goal, r_min, speed, offset, ident = vehicle_fields(raw, index)
        except InvalidInputError:
            return None
        if type(start) not in _PLAIN_POSES or type(goal) not in _PLAIN_POSES or len(start) != 3 or len(goal) != 3:
            return None
        rows.append((*start, *goal, r_min, speed, offset))
        ids.append(index if ident is None else ident)
    if not _PLAIN_NUMBERS.issuperset(map(type, itertools.chain.from_iterable(rows))):
        return None
    try:
        table = np.array(rows, dtype=float)
    except OverflowError:  # an int beyond the float range: the per-vehicle checks name it
        return None
    starts, goals, r_mins, speeds = table[:, 0:3], table[:, 3:6], table[:, 6], table[:, 7]
    if not (np.isfinite(table).all() and (r_mins > 0.0).all() and (speeds > 0.0).all()):
        return None
    for column in (2, 5):
        wide = np.flatnonzero(np.abs(table[:, column]) > MAX_UNREDUCED_HEADING)
        table[wide, column] = [reduced_heading(theta) for theta in table[wide, column].tolist()]
    try:
        check_supported_rows(starts, goals, r_mins)
    except InvalidInputError:
        return None
    return ids, table


def _window(earliest: object, latest: object) -> tuple[float, float]:
    lo = as_number(earliest, "earliest")
    if math.isnan(lo) or lo == math.inf:
        raise InvalidInputError("earliest", earliest, "must be finite (or -inf: no lower bound)")
    if latest is None or as_number(latest, "latest") == math.inf:
        return lo, math.inf
    hi = _finite(latest, "latest")
    if hi < lo:
        raise InvalidInputError("latest", latest, f"must be >= earliest = {lo!r}")
    return lo, hi


# ---------------------------------------------------------------------------------------------
# Feasible times


def vehicle_time_sets(starts: np.ndarray, goals: np.ndarray, r_mins: np.ndarray, speeds: np.ndarray,
                      offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each vehicle's arrival-time set (seconds) ``[first, inf)`` minus the open gap ``(gap_lo, gap_hi)``
    where ``has_gap``: :func:`arrival_time_sets` of the vectorised
    :func:`ccc_planner.reachability.reachable_intervals`.  Arrays of N validated vehicles: poses (N, 3) in metres
    and radians, r_mins (m), speeds (m/s), offsets (s)."""
    return arrival_time_sets(reachable_intervals(starts, goals, r_mins), r_mins, speeds, offsets)


def arrival_time_sets(reach: ReachableIntervals, r_mins: np.ndarray, speeds: np.ndarray, offsets: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrival-time sets (seconds) of N vehicles with reachable-length sets ``reach`` (the bounds of
    :func:`ccc_planner.reachability.length_intervals`, vectorised): ``(first, gap_lo, gap_hi, has_gap)``, each
    length divided by the speed (m/s), less the offset (s)."""
    coincident = reach.class_code == 0
    with np.errstate(invalid="ignore"):  # l1, l2 are nan where there is no gap
        upper = np.where(coincident, reach.l_m, np.maximum(reach.l1, reach.l_m))
        has_gap = reach.has_gap & (coincident | (upper < reach.l2))
    lower = np.where(coincident, TWO_PI * r_mins, reach.l2)
    return reach.l_m / speeds - offsets, upper / speeds - offsets, lower / speeds - offsets, has_gap


def _common(sets: tuple[np.ndarray, ...], earliest: float = -math.inf, latest: float = math.inf
            ) -> tuple[tuple[float, float], ...]:
    """F (seconds) within ``[earliest, latest]`` of the vehicles' time sets."""
    first, gap_lo, gap_hi, has_gap = sets
    return time_sets.common_times(first, gap_lo[has_gap], gap_hi[has_gap], earliest, latest)


def _as_intervals(sets: tuple[np.ndarray, ...]) -> tuple[tuple[tuple[float, float], ...], ...]:
    """Each vehicle's time set (seconds) as closed intervals."""
    out = []
    for first, gap_lo, gap_hi, has_gap in zip(*(column.tolist() for column in sets)):
        out.append(((first, gap_lo), (gap_hi, math.inf)) if has_gap else ((first, math.inf),))
    return tuple(out)


def feasible_arrival_times(vehicles: Sequence[FleetVehicle | Mapping], earliest: float = 0.0,
                           latest: float | None = None) -> tuple[tuple[float, float], ...]:
    """The feasible common arrival times ``F`` (seconds) within ``[earliest, latest]`` (``None``: unbounded)."""
    fleet = FleetColumns(vehicles)
    window = _window(earliest, latest)
    reach = intervals_and_pieces_unchecked(fleet.starts, fleet.goals, fleet.r_mins)[0]
    return _common(arrival_time_sets(reach, fleet.r_mins, fleet.speeds, fleet.offsets), *window)


# ---------------------------------------------------------------------------------------------
# Planning


def _plan_each(requests: list[dict]) -> list[Trajectory | CCCPlannerError]:
    """:func:`ccc_planner.plan` of every request, each result the path or its error (objectives other than
    ``paper``, which :func:`~ccc_planner.batch.plan_batch` also plans one by one)."""
    out: list[Trajectory | CCCPlannerError] = []
    for request in requests:
        try:
            out.append(plan(**request))
        except CCCPlannerError as error:
            out.append(error)
    return out


def plan_reachable(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                   reach: ReachableIntervals, pieces: np.ndarray) -> list[Trajectory | CCCPlannerError]:
    """Paper-objective paths of N queries whose poses (N, 3) and r_mins (N,) (metres, radians) are validated and
    whose reachable sets ``reach`` and Dubins pieces ``pieces`` (8, 3, N) are computed already
    (:func:`ccc_planner.reachability.intervals_and_pieces_unchecked` of the same arrays): what
    :func:`~ccc_planner.batch.plan_batch` does in this process (the same checks of the lengths, in metres, then
    :func:`ccc_planner.batch.solve_reachable`: the same snapping into the set and vectorised search, so the same
    paths and errors), without parsing each request or computing the sets again.  Each result is the path or
    its error."""
    from .batch import solve_reachable  # here: importing this module does not pay for the process pools

    checked = np.isfinite(lengths) & (lengths >= 0.0) & (lengths <= MAX_LENGTH_RATIO * r_mins)
    if checked.all():
        return solve_reachable(starts, goals, lengths, r_mins, reach, pieces, chunk=PLAN_CHUNK)  # type: ignore[return-value]
    results: list[Trajectory | CCCPlannerError | None] = [None] * lengths.size
    for j in np.flatnonzero(~checked).tolist():  # as plan_batch: validated_query names the length
        try:
            validated_query(starts[j].tolist(), goals[j].tolist(), float(lengths[j]), float(r_mins[j]), "paper")
        except InvalidInputError as error:
            results[j] = error
    rows = np.flatnonzero(checked)
    solved = solve_reachable(starts[rows], goals[rows], lengths[rows], r_mins[rows],
                             ReachableIntervals(*(field[rows] for field in reach)), pieces[:, :, rows],
                             chunk=PLAN_CHUNK)
    for j, result in zip(rows.tolist(), solved):
        results[j] = result  # type: ignore[assignment]
    return results  # type: ignore[return-value]


def _vehicle_label(fleet: FleetColumns, index: int) -> str:
    return f"vehicles[{index}]" + ("" if fleet.ids[index] == index else f" (id {fleet.ids[index]!r})")


def _check_offset_precision(fleet: FleetColumns, arrival: float, lengths: np.ndarray) -> None:
    """Refuse an offset so large that ``arrival + offset`` (s) is known only to more than the length tolerance:
    its length (m) would be decided by round-off (the first such vehicle; raises InvalidInputError)."""
    rounding = fleet.speeds * np.spacing(np.maximum(abs(arrival), np.abs(fleet.offsets)))  # metres of length
    tolerance = ACCEPT_TOL * np.maximum(1.0, np.maximum(lengths, fleet.r_mins))
    lost = np.flatnonzero(rounding > tolerance)
    if lost.size:
        i = int(lost[0])
        offset, speed = float(fleet.offsets[i]), float(fleet.speeds[i])
        raise InvalidInputError(f"{_vehicle_label(fleet, i)}.offset", offset, (
            f"is too large for this fleet: at the common time {arrival!r} s, time + offset = {arrival + offset!r} s "
            f"is known only to {rounding[i] / speed:.3g} s, {rounding[i]:.3g} m of length at {speed!r} m/s, more than "
            f"the length tolerance {tolerance[i]:.3g} m; use offsets of the size of the travel times"))


def _refuse(fleet: FleetColumns, index: int, arrival: float, length: float, error: CCCPlannerError) -> None:
    """Raise for vehicle ``index`` whose length (m) at the common time ``arrival`` (s) got ``error`` instead of a path:
    InvalidInputError for a bad length (beyond the supported range), else PlanningFailure (a bug: every vehicle's
    length at a feasible time is reachable)."""
    if isinstance(error, InvalidInputError):
        raise InvalidInputError(f"{_vehicle_label(fleet, index)}.{error.name}", error.value,
                                f"{error.reason} (at the feasible time {arrival!r} s)")
    raise PlanningFailure(f"vehicle {fleet.ids[index]!r}: length {length!r} m at the feasible time {arrival!r} s "
                          f"got no path ({error})")


def plan_fleet(vehicles: Sequence[FleetVehicle | Mapping], earliest: float = 0.0, latest: float | None = None,
               desired_time: float | None = None, objective: str = "paper",
               resolution: float | None = SEPARATION_RESOLUTION, client: object = None) -> FleetPlan:
    """Paths that make every vehicle arrive at ``T + offset``: the earliest feasible ``T`` in
    ``[earliest, latest]`` seconds, or ``desired_time`` when feasible, else the feasible time nearest to it
    (ties: the later one; ``desired_time_met`` and ``note`` say so).

    ``vehicles``: :class:`FleetVehicle` objects or mappings with their fields.  ``objective``: as
    :func:`ccc_planner.plan`.  ``resolution``: metres the fastest vehicle moves between separation samples
    (``None``: no separation).  ``client``: a ``distributed.Client`` to search the paths on (as
    :func:`~ccc_planner.batch.plan_batch`).

    Raises:
        InvalidInputError: a bad field, naming the vehicle and the field.
        InfeasibleArrivalError: no feasible time in the window (it carries ``feasible_times``, ``F``
            without the window).
        PlanningFailure: a vehicle's reachable length got no path (a bug).
    """
    fleet = FleetColumns(vehicles)
    window = _window(earliest, latest)
    desired = None if desired_time is None else _finite(desired_time, "desired_time")
    if not isinstance(objective, str) or objective not in OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}")
    if desired is not None and not window[0] <= desired <= window[1]:
        raise InvalidInputError("desired_time", desired_time,
                                f"must lie in the window [earliest, latest] = [{window[0]!r}, {window[1]!r}]")
    if resolution is not None:
        resolution = _finite(resolution, "resolution")
        if resolution <= 0.0:
            raise InvalidInputError("resolution", resolution, "must be > 0 (or None: no separation)")
    reach, pieces = intervals_and_pieces_unchecked(fleet.starts, fleet.goals, fleet.r_mins)  # once: F and paths
    sets = arrival_time_sets(reach, fleet.r_mins, fleet.speeds, fleet.offsets)
    everywhere = _common(sets)
    feasible = time_sets.clipped(everywhere, *window)
    if not feasible:
        raise InfeasibleArrivalError(everywhere, window, desired)
    met, note = None, ""
    if desired is None:
        arrival = feasible[0][0]
    else:
        arrival = time_sets.nearest_time(feasible, desired)
        met = arrival == desired
        if not met:
            note = (f"desired time {desired:.9g} s is not feasible; planned the nearest feasible time "
                    f"{arrival:.9g} s")
    arrivals = np.maximum(arrival + fleet.offsets, 0.0)  # T >= -offset: only round-off can go below 0
    lengths = fleet.speeds * arrivals
    _check_offset_precision(fleet, arrival, lengths)
    if client is None and objective == "paper":
        paths = plan_reachable(fleet.starts, fleet.goals, lengths, fleet.r_mins, reach, pieces)
    else:
        requests = [{"start": a, "goal": b, "length": length, "r_min": r, "objective": objective}
                    for a, b, length, r in zip(fleet.starts.tolist(), fleet.goals.tolist(), lengths.tolist(),
                                               fleet.r_mins.tolist())]
        if client is None:
            paths = _plan_each(requests)
        else:
            from .batch import plan_batch  # here: importing ccc_planner does not pay for the process pools

            paths = plan_batch(requests, client=client)
    for index, path in enumerate(paths):
        if isinstance(path, CCCPlannerError):
            _refuse(fleet, index, arrival, float(lengths[index]), path)
    separation = None
    if resolution is not None:
        separation = min_separation(paths, fleet.speeds, arrivals, resolution)
    extra: dict[str, Any] = {}
    if separation is not None:
        distance, i, j, when, step = separation
        extra = {"min_separation": distance, "separation_pair": (fleet.ids[i], fleet.ids[j]),
                 "separation_time": when, "separation_time_step": step}
    return FleetPlan(arrival, feasible, tuple(paths), fleet.ids, tuple(arrivals.tolist()),
                     tuple(fleet.speeds.tolist()), tuple(fleet.offsets.tolist()), desired, met, note,
                     window=window, vehicle_times=_as_intervals(sets), **extra)


__all__ = ["FleetColumns", "FleetPlan", "FleetVehicle", "InfeasibleArrivalError", "arrival_time_sets", "checked_table",
           "feasible_arrival_times", "plain_table", "plan_fleet", "plan_reachable", "vehicle_time_sets"]
