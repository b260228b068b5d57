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
vehicles at equal times (:func:`min_separation`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np

from . import time_sets
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError, format_intervals
from .geometry import (
    MAX_LENGTH_RATIO,
    MAX_OFFSET_RATIO,
    MAX_UNREDUCED_HEADING,
    R_MIN_RANGE,
    TWO_PI,
    Pose,
    Trajectory,
    as_number,
    as_pose,
    check_supported,
    positive_finite,
    reduced_heading,
)
from .reachability import (
    ReachableIntervals,
    intervals_and_pieces_unchecked,
    reachable_intervals,
)
from .solver import OBJECTIVES, plan, validated_query
from .tolerances import SEPARATION_ROUND_OFF

#: Queries :func:`plan_reachable` searches together (each is searched independently of the others: this only
#: trades numpy's per-call cost against cache misses); as many as a task of ``plan_batch`` on a cluster.
PLAN_CHUNK = 1024
#: Default arc-length step (metres) of the fastest vehicle between separation samples (the node's
#: ``path_resolution`` default).
SEPARATION_RESOLUTION = 0.05
#: At most this many sample times for the separation; a coarser time step beyond (reported).
MAX_SEPARATION_STEPS = 100_000
#: Fleets up to this size screen every pair (:func:`_all_pairs`); larger ones screen pairs with a k-d tree.
ALL_PAIRS_VEHICLES = 40
#: (pair, block) candidates scanned at once, and pair distances at block middles computed at once (memory).
CANDIDATE_CHUNK = 32_768
MIDDLE_CHUNK = 1 << 18
#: Sample steps per k-d tree in large fleets (fewer trees, more pairs each); ``None``: chosen per fleet
#: (:func:`tree_span`).
TREE_SPAN: int | None = None
#: :func:`tree_span` counts the pairs a k-d tree finds for spans of ``PROBE_SPAN`` steps at ``PROBE_TIMES`` times.
PROBE_SPAN = 64
PROBE_TIMES = 4
#: What one k-d tree costs, in found pairs (refined) per vehicle: :func:`tree_span` balances the two.
TREE_COST_PAIRS = 1.4
#: The span :func:`tree_span` chooses lies in this range (sample steps; powers of two).
TREE_SPAN_RANGE = (8, 1024)
#: Vehicle positions at span middles computed at once in large fleets (spans times vehicles).
SPAN_GROUP_POINTS = 1 << 17
#: Block widths (sample steps) a large fleet's spans are refined through before the last is scanned; ``None``: the
#: halvings of the span down to ``REFINE_LAST`` steps.
REFINE_BLOCKS: tuple[int, ...] | None = None
REFINE_LAST = 4
#: Spans whose k-d tree pairs are refined together in large fleets (the bound tightens in between).
TREE_FLUSH = 16
#: Sample times per screened block: pairs farther apart at the block's middle than the best distance so far
#: plus what they can close in half a block are not compared at the block's sample times.
SCREEN_BLOCK = 16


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


#: :func:`plain_table` leaves rows beyond this fraction of a bound of the supported range (the start-goal distance
#: and the coordinates of :func:`ccc_planner.geometry.check_supported`) to the scalar check, so that the vectorised
#: arithmetic (``np.hypot``) never decides a case the scalar one would decide otherwise.
SUPPORT_SCREEN = 0.5
#: Field values :func:`plain_table` converts itself (``bool`` is not one: it is refused by the checks).
_PLAIN_NUMBERS = frozenset({float, int})
_PLAIN_POSES = frozenset({list, tuple})


def plain_table(vehicles: Sequence) -> tuple[list, np.ndarray] | None:
    """:func:`checked_table` of plain vehicles, vectorised: ``None`` (the caller checks vehicle by vehicle) unless
    every vehicle is a :class:`FleetVehicle` or a mapping of known fields with a start and a goal that are lists
    or tuples of three floats or ints, every number is a float or an int, and every row passes the checks of
    :func:`checked_table` (finite; r_min, speed > 0; :func:`ccc_planner.geometry.check_supported`).  Headings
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
    distance = np.hypot(goals[:, 0] - starts[:, 0], goals[:, 1] - starts[:, 1])
    coordinates = np.maximum(np.abs(starts[:, :2]).max(axis=1), np.abs(goals[:, :2]).max(axis=1))
    lo, hi = R_MIN_RANGE
    near_a_bound = ((r_mins < lo) | (r_mins > hi) | (distance > SUPPORT_SCREEN * MAX_LENGTH_RATIO * r_mins)
                    | (coordinates > SUPPORT_SCREEN * MAX_OFFSET_RATIO * np.maximum(1.0, np.maximum(distance,
                                                                                                        r_mins))))
    for i in np.flatnonzero(near_a_bound).tolist():  # the scalar check decides (its very float operations)
        try:
            check_supported(Pose(*table[i, 0:3].tolist()), Pose(*table[i, 3:6].tolist()), float(r_mins[i]))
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
# Separation


class PathTable(NamedTuple):
    """N paths as arrays over (path, segment slot) (N, 3), for :func:`positions_at`: the arc length where
    each slot starts (m), its curvature (1/m) and the complex coefficients (m) of its positions
    ``base + radial e^(i u kappa) + u direction`` at ``u`` metres into the slot (a straight from ``p0`` at
    heading ``theta0``: ``base = p0``, ``radial = 0``, ``direction = e^(i theta0)``; an arc of signed radius
    ``r`` and centre ``c``: ``base = c``, ``radial = -i r e^(i theta0)``, ``direction = 0``), and each path's
    length (N,) (m).  Missing slots are empty, at the path's end."""

    begin: np.ndarray
    kappa: np.ndarray
    base: np.ndarray
    radial: np.ndarray
    direction: np.ndarray
    length: np.ndarray


def path_table(paths: Sequence[Trajectory]) -> PathTable:
    """The :class:`PathTable` of ``paths``."""
    n = len(paths)
    rows = []  # per slot: x0, y0, theta0, kappa, length, cx, cy, arc (1.0) or straight (0.0)
    for path in paths:
        segments = path.segments[:3]
        for seg in segments:
            start, center = seg.start, seg.center
            if center is None:
                rows.append((start.x, start.y, start.theta, 0.0, seg.length, 0.0, 0.0, 0.0))
            else:
                rows.append((start.x, start.y, start.theta, 1.0 / seg.signed_radius, seg.length, *center, 1.0))
        end = path.end_pose
        rows.extend([(end.x, end.y, end.theta, 0.0, 0.0, 0.0, 0.0, 0.0)] * (3 - len(segments)))
    x0, y0, theta0, kappa, length, cx, cy, arc = np.array(rows, dtype=float).reshape(n, 3, 8).transpose(2, 0, 1)
    heading = np.cos(theta0) + 1j * np.sin(theta0)
    is_arc = arc == 1.0
    base = np.where(is_arc, cx + 1j * cy, x0 + 1j * y0)
    radial = np.where(is_arc, -1j * heading / np.where(is_arc, kappa, 1.0), 0.0)
    direction = np.where(is_arc, 0.0, heading)
    begin = np.concatenate([np.zeros((n, 1)), np.cumsum(length, axis=1)[:, :2]], axis=1)
    total = np.array([path.length for path in paths], dtype=float)
    return PathTable(begin, kappa, base, radial, direction, total)


def positions_at(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None = None) -> np.ndarray:
    """Positions (..., M) as complex numbers (metres) at arc lengths ``arc_length`` (..., M) in metres, clamped
    to each path, of the paths ``paths`` (M indices into ``table``; default all N): ``p0 + u e^(i theta0)`` on
    a straight, ``c - i r e^(i (theta0 + u / r))`` on an arc of signed radius ``r`` and centre ``c`` (the
    position ``u`` metres into the segment; :class:`PathTable`)."""
    return _evaluated(table, arc_length, paths, tangents=False)[0]


def motion_at(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`positions_at` and the unit tangents there (complex, the direction of travel: ``e^(i theta0)`` on a
    straight, ``e^(i (theta0 + u / r))`` on an arc), at the clamped arc lengths."""
    positions, tangents = _evaluated(table, arc_length, paths, tangents=True)
    return positions, tangents  # type: ignore[return-value]


def _evaluated(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None, tangents: bool
               ) -> tuple[np.ndarray, np.ndarray | None]:
    rows = np.arange(table.length.size) if paths is None else np.asarray(paths, dtype=np.intp)
    begin = table.begin[rows]
    s = np.clip(arc_length, 0.0, table.length[rows])
    flat = (s > begin[:, 1]).astype(np.intp)  # a join: the segment ending there
    flat += s > begin[:, 2]
    flat += 3 * rows
    u = s - table.begin.ravel()[flat]
    kappa = table.kappa.ravel()[flat]
    phase = u * kappa
    turn = np.empty(phase.shape, dtype=complex)
    np.cos(phase, out=turn.real)
    np.sin(phase, out=turn.imag)
    radial = table.radial.ravel()[flat] * turn
    direction = table.direction.ravel()[flat]
    out = radial + table.base.ravel()[flat]
    out += u * direction
    if not tangents:
        return out, None
    # d/du of radial e^(i u kappa) is i kappa radial e^(i u kappa); a straight's radial is 0, an arc's direction 0
    radial *= 1j * kappa
    radial += direction
    return out, radial


def min_separation(paths: Sequence[Trajectory], speeds: Sequence[float], travel_times: Sequence[float],
                   resolution: float = SEPARATION_RESOLUTION) -> tuple[float, int, int, float, float] | None:
    """The smallest distance between two vehicles at equal times while both travel.

    Vehicle ``i`` follows ``paths[i]`` at ``speeds[i]`` m/s from ``t = 0`` to ``travel_times[i]``
    seconds.  Sample times are ``t_k = k dt`` with ``dt = resolution / max(speeds)`` (each vehicle moves
    at most ``resolution`` metres between samples; coarser if that would exceed ``MAX_SEPARATION_STEPS``
    samples).  Returns ``(distance m, i, j, t s, dt s)``, or ``None`` for fewer than two vehicles; ties go to
    the earliest time, then the lowest pair ``(i, j)``.  Pairs are screened per block of ``SCREEN_BLOCK``
    samples in small fleets (every pair); in large ones a k-d tree per span of samples (:func:`tree_span`) finds the
    pairs within reach and their blocks are refined through halving widths; the result is that of comparing
    every pair at every sample time.
    """
    n = len(paths)
    if n < 2:
        return None
    speeds = np.asarray(speeds, dtype=float)
    ends = np.asarray(travel_times, dtype=float)
    horizon = float(ends.max())
    dt = resolution / float(speeds.max())
    if horizon / dt > MAX_SEPARATION_STEPS:
        dt = horizon / MAX_SEPARATION_STEPS
    steps = int(math.floor(horizon / dt)) + 1
    table = path_table(paths)

    best = _all_pairs(table, speeds, ends, dt, steps) if n <= ALL_PAIRS_VEHICLES else _tree_pairs(
        table, speeds, ends, dt, steps)
    distance, when, i, j = best
    return distance, i, j, when, dt


#: The best separation so far: (distance m, time s, i, j), ordered as ties are broken.
_Best = tuple[float, float, int, int]


def _scan(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, k0: np.ndarray, k1: np.ndarray,
          i: np.ndarray, j: np.ndarray, best: _Best, width: int | None = None) -> _Best:
    """The nearest of ``best`` and candidates ``c``: pair ``(i[c], j[c])`` at every sample step of
    ``[k0[c], k1[c])`` (at most ``width`` steps, default ``SCREEN_BLOCK``) while both travel; ``CANDIDATE_CHUNK``
    at a time."""
    offsets = np.arange(SCREEN_BLOCK if width is None else width)
    for lo in range(0, i.size, CANDIDATE_CHUNK):
        a, b = i[lo:lo + CANDIDATE_CHUNK], j[lo:lo + CANDIDATE_CHUNK]
        k = k0[lo:lo + CANDIDATE_CHUNK, None] + offsets
        valid = k < k1[lo:lo + CANDIDATE_CHUNK, None]
        times = np.where(valid, k, 0) * dt  # (C, B) seconds
        p_a = positions_at(table, (times * speeds[a][:, None]).T, a)
        p_b = positions_at(table, (times * speeds[b][:, None]).T, b)
        live = (valid & (times <= ends[a][:, None]) & (times <= ends[b][:, None])).T
        dist = np.where(live, np.abs(p_a - p_b), np.inf)  # (B, C)
        least = float(dist.min())
        if least > best[0]:
            continue
        step, column = np.nonzero(dist == least)
        pick = np.lexsort((b[column], a[column], k[column, step]))[0]  # ties: earliest time, then lowest pair
        step, column = step[pick], column[pick]
        best = min(best, (least, float(times[column, step]), int(a[column]), int(b[column])))
    return best


def _screen_pairs(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, starts: np.ndarray,
                  stops: np.ndarray, first: np.ndarray, second: np.ndarray, best: _Best) -> _Best:
    """The nearest of ``best`` and pairs ``(first, second)`` over the blocks ``[starts, stops)`` of sample steps:
    a pair's distance changes by at most ``(v_i + v_j) dt`` per step, so its distance at a block's middle
    bounds it over the block, and only (pair, block)s that can beat the nearest so far are scanned."""
    mids = starts + (stops - starts) // 2
    half = np.maximum(mids - starts, stops - 1 - mids)
    for p0 in range(0, first.size, MIDDLE_CHUNK):
        i, j = first[p0:p0 + MIDDLE_CHUNK], second[p0:p0 + MIDDLE_CHUNK]
        closing = (speeds[i] + speeds[j]) * dt  # per pair and step
        involved, inverse = np.unique(np.concatenate([i, j]), return_inverse=True)
        a, b = inverse[:i.size], inverse[i.size:]
        group = max(1, MIDDLE_CHUNK // i.size)
        for lo in range(0, starts.size, group):
            part = slice(lo, lo + group)
            t_mid = mids[part] * dt
            at_mid = positions_at(table, t_mid[:, None] * speeds[involved], involved)
            live = (t_mid[:, None] <= ends[involved])
            d_mid = np.abs(at_mid[:, a] - at_mid[:, b])  # (G, P)
            upper = min(best[0], float(np.min(np.where(live[:, a] & live[:, b], d_mid, np.inf))))
            block, pair = np.nonzero(d_mid - half[part, None] * closing <= _with_margin(upper))
            block += lo  # the margin keeps ties and covers round-off
            best = _scan(table, speeds, ends, dt, starts[block], stops[block], i[pair], j[pair], best)
    return best


def _all_pairs(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, steps: int) -> _Best:
    """:func:`min_separation` of a small fleet: every pair screened over blocks of ``SCREEN_BLOCK`` steps."""
    first, second = np.triu_indices(table.length.size, 1)
    starts = np.arange(0, steps, SCREEN_BLOCK)
    return _screen_pairs(table, speeds, ends, dt, starts, np.minimum(starts + SCREEN_BLOCK, steps), first, second,
                         (math.inf, 0.0, 0, 1))


class FleetMotion(NamedTuple):
    """What the large-fleet screens know of the fleet's motion: the paths, speeds (m/s), travel times ``ends``
    (s), the sample step ``dt`` (s), each vehicle's largest acceleration ``accel`` (m/s^2: speed^2 times the
    largest curvature of its path) and ``slack`` (m), what the bounds of :func:`may_come_within` give away for
    round-off."""

    table: PathTable
    speeds: np.ndarray
    ends: np.ndarray
    dt: float
    accel: np.ndarray
    slack: float


def fleet_motion(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float) -> FleetMotion:
    """The :class:`FleetMotion` of a fleet; ``slack`` is ``SEPARATION_ROUND_OFF`` times a bound of every
    coordinate of every position (m)."""
    accel = speeds ** 2 * np.abs(table.kappa).max(axis=1)
    scale = 1.0 + float(np.abs(table.base).max()) + float(np.abs(table.radial).max()) + float(table.length.max())
    return FleetMotion(table, speeds, ends, dt, accel, SEPARATION_ROUND_OFF * scale)


def may_come_within(motion: FleetMotion, a: np.ndarray, b: np.ndarray, t_mid: np.ndarray, t_lo: np.ndarray,
                    t_hi: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, limit: float) -> np.ndarray:
    """Indices ``c`` where vehicles ``a[c]`` and ``b[c]`` may come within ``limit`` (m) at the times
    ``[t_lo[c], t_hi[c]]`` (s), from their positions ``p`` (m) (and their unit tangents, :func:`motion_at`) at
    ``t_mid[c]``: where no lower bound of their distance there exceeds ``limit``.  The bounds, each less the
    round-off slack:

    * ``|d| - (v_a + v_b) tau`` (``d = p_a - p_b``, ``tau`` the largest ``|t - t_mid|``): the distance changes at
      most by the sum of the speeds;
    * ``min |d + w (t - t_mid)| - (g_a + g_b) tau^2 / 2`` over the times, with ``w`` the relative velocity and
      ``g`` the accelerations (:class:`FleetMotion`): each vehicle is off its straight-line motion by at most
      ``g tau^2 / 2`` (Taylor; the paths are G1, so the velocity is continuous); only where neither vehicle
      arrives within the times (one that has arrived stands still: ``w`` and ``g`` are 0 for it).

    The second is computed only where the first does not decide."""
    speeds, length = motion.speeds, motion.table.length
    d = p_a - p_b
    tau = np.maximum(t_mid - t_lo, t_hi - t_mid)
    near = np.flatnonzero(np.abs(d) - (speeds[a] + speeds[b]) * tau - motion.slack <= limit)
    a, b, d, tau = a[near], b[near], d[near], tau[near]
    t_lo, t_hi, lo, hi = t_lo[near], t_hi[near], t_lo[near] - t_mid[near], t_hi[near] - t_mid[near]
    moving_a, moving_b = speeds[a] * t_hi <= length[a], speeds[b] * t_hi <= length[b]
    smooth = (moving_a | (speeds[a] * t_lo >= length[a])) & (moving_b | (speeds[b] * t_lo >= length[b]))
    t_mid = t_mid[near]
    tangent_a = motion_at(motion.table, t_mid * speeds[a], a)[1]
    tangent_b = motion_at(motion.table, t_mid * speeds[b], b)[1]
    w = np.where(moving_a, speeds[a] * tangent_a, 0.0) - np.where(moving_b, speeds[b] * tangent_b, 0.0)
    accel = np.where(moving_a, motion.accel[a], 0.0) + np.where(moving_b, motion.accel[b], 0.0)
    w2 = w.real ** 2 + w.imag ** 2
    with np.errstate(divide="ignore", invalid="ignore"):  # w = 0: the nearest time is t_mid
        nearest = np.where(w2 > 0.0, np.clip(-(d.real * w.real + d.imag * w.imag) / w2, lo, hi), 0.0)
    second = np.abs(d + w * nearest) - 0.5 * accel * tau ** 2 - motion.slack
    return near[~(smooth & (second > limit))]


def _tree_pairs(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, steps: int) -> _Best:
    """:func:`min_separation` of a large fleet, coarse to fine.  Per span of sample steps (:func:`tree_span`; the
    positions at ``SPAN_GROUP_POINTS`` / N span middles computed at once), a k-d tree finds the pairs within
    reach at the span's middle (the bound so far plus what two vehicles can close in half a span); every
    ``TREE_FLUSH`` spans, those of them whose motion can close the gap to the bound (:func:`may_come_within`) are
    refined (:func:`_refine`).  The bound is the least live distance at any middle seen so far (a sample that
    the scan also evaluates) or the nearest found."""
    from scipy.spatial import cKDTree  # here: importing ccc_planner does not pay for scipy.spatial

    n = table.length.size
    motion = fleet_motion(table, speeds, ends, dt)
    closing = 2.0 * float(speeds.max()) * dt  # what a pair can close per sample step
    best = _nearest_at_start(table, n)  # every vehicle travels at t = 0: a distance that occurs
    bound = best[0]
    span = TREE_SPAN or tree_span(motion, steps, closing, bound)
    widths = REFINE_BLOCKS or _halvings(span)
    span_lo = np.arange(0, steps, span)
    span_hi = np.minimum(span_lo + span, steps)
    span_mid = span_lo + (span_hi - span_lo) // 2
    span_half = np.maximum(span_mid - span_lo, span_hi - 1 - span_mid)
    group = max(1, SPAN_GROUP_POINTS // n)
    for g0 in range(0, span_lo.size, group):
        t_mid = span_mid[g0:g0 + group] * dt
        middle = positions_at(table, t_mid[:, None] * speeds)  # (G, N); clamped: a vehicle that arrived stays
        points = np.stack([middle.real, middle.imag], axis=-1)
        found: list[np.ndarray] = []
        spans: list[int] = []
        count = 0
        for g, half in enumerate(span_half[g0:g0 + group].tolist()):
            tree = cKDTree(points[g], balanced_tree=False, compact_nodes=False)
            pairs = tree.query_pairs(_with_margin(bound + closing * half) + motion.slack, output_type="ndarray")
            if pairs.size:
                found.append(pairs)
                spans.append(g)
                count += len(pairs)
            if found and (count >= MIDDLE_CHUNK or len(spans) >= TREE_FLUSH or g == len(t_mid) - 1):
                best, bound = _screen_spans(motion, span_lo[g0:], span_hi[g0:], middle, t_mid, found, spans, best,
                                            bound, widths)
                found, spans, count = [], [], 0
    return best


def tree_span(motion: FleetMotion, steps: int, closing: float, bound: float) -> int:
    """Sample steps per k-d tree for :func:`_tree_pairs`: a span of ``S`` steps costs a tree and the refining of the
    pairs it finds, about ``P (S / PROBE_SPAN)^2`` where ``P`` is the mean count found for spans of ``PROBE_SPAN``
    steps at ``PROBE_TIMES`` times (the reach of the pairs grows with the span); per step, ``(TREE_COST_PAIRS N +
    P (S / PROBE_SPAN)^2) / S`` is least at ``S = PROBE_SPAN sqrt(TREE_COST_PAIRS N / P)``, rounded to a power of two
    in ``TREE_SPAN_RANGE``.  ``closing``: metres two vehicles can close per step; ``bound``: the nearest so far (m)."""
    from scipy.spatial import cKDTree

    n = motion.table.length.size
    times = np.floor(np.arange(1, PROBE_TIMES + 1) / (PROBE_TIMES + 1) * steps) * motion.dt
    where = positions_at(motion.table, times[:, None] * motion.speeds)
    reach = _with_margin(bound + closing * (PROBE_SPAN // 2)) + motion.slack
    found = [cKDTree(np.column_stack([p.real, p.imag])).query_pairs(reach, output_type="ndarray").shape[0]
             for p in where]
    ideal = PROBE_SPAN * math.sqrt(TREE_COST_PAIRS * n / max(1.0, float(np.mean(found))))
    lo, hi = TREE_SPAN_RANGE
    return int(2 ** round(math.log2(min(max(ideal, lo), hi))))


def _halvings(span: int) -> tuple[int, ...]:
    """The block widths ``span / 2, span / 4, ...`` down to ``REFINE_LAST`` steps (at least one width)."""
    widths = []
    width = span // 2
    while width >= REFINE_LAST:
        widths.append(width)
        width //= 2
    return tuple(widths) or (max(1, span),)


def _with_margin(distance: float | np.ndarray) -> float | np.ndarray:
    """``distance`` (m) widened so that the screens keep ties and cover the round-off of their bounds."""
    return distance * (1.0 + 1e-9) + 1e-300


def _screen_spans(motion: FleetMotion, span_lo: np.ndarray, span_hi: np.ndarray, middle: np.ndarray,
                  t_mid: np.ndarray, found: list[np.ndarray], spans: list[int], best: _Best, bound: float,
                  widths: Sequence[int]) -> tuple[_Best, float]:
    """The nearest of ``best`` and the pairs ``found[c]`` (P, 2) over the spans ``spans[c]`` (indices into
    ``span_lo``, ``span_hi`` (steps), ``middle`` (the positions there, (G, N) m) and ``t_mid`` (s)): the pairs that
    can beat the bound (m) over their span (:func:`may_come_within`) are refined (:func:`_refine`, blocks of
    ``widths`` steps).  Returns the nearest and the bound."""
    pairs = np.concatenate(found)
    span = np.repeat(np.array(spans, dtype=np.intp), [len(part) for part in found])
    i, j = pairs[:, 0], pairs[:, 1]
    p_i, p_j = middle[span, i], middle[span, j]
    t = t_mid[span]
    live = (t <= motion.ends[i]) & (t <= motion.ends[j])
    if live.any():
        bound = min(bound, float(np.abs(p_i - p_j)[live].min()))
    lo, hi = span_lo[span], span_hi[span]
    near = may_come_within(motion, i, j, t, lo * motion.dt, (hi - 1) * motion.dt, p_i, p_j, _with_margin(bound))
    return _refine(motion, i[near], j[near], lo[near], hi[near], best, bound, widths)


def _refine(motion: FleetMotion, i: np.ndarray, j: np.ndarray, k0: np.ndarray, k1: np.ndarray, best: _Best,
            bound: float, widths: Sequence[int]) -> tuple[_Best, float]:
    """The nearest of ``best`` and pairs ``(i[c], j[c])`` over the sample steps ``[k0[c], k1[c])``, coarse to fine:
    each range is cut into blocks of ``widths[0]`` steps, the pair's motion at a block's middle bounds its
    distance over the block (:func:`may_come_within`), the blocks that can beat ``bound`` (m, a live distance that
    occurs) are refined with ``widths[1:]`` and, at the last width, scanned step by step.  Returns the nearest
    and the bound."""
    table, speeds, ends, dt = motion.table, motion.speeds, motion.ends, motion.dt
    width = widths[0]
    fan = int(-(-int(np.max(k1 - k0, initial=0)) // width))
    rows = max(1, MIDDLE_CHUNK // max(1, fan))
    for lo in range(0, i.size, rows):
        a, b = np.repeat(i[lo:lo + rows], fan), np.repeat(j[lo:lo + rows], fan)
        start = (k0[lo:lo + rows, None] + width * np.arange(fan)).ravel()
        stop = np.minimum(start + width, np.repeat(k1[lo:lo + rows], fan))
        inside = start < stop
        a, b, start, stop = a[inside], b[inside], start[inside], stop[inside]
        mid = start + (stop - start) // 2
        t_mid = mid * dt
        p_a, p_b = positions_at(table, t_mid * speeds[a], a), positions_at(table, t_mid * speeds[b], b)
        live = (t_mid <= ends[a]) & (t_mid <= ends[b])
        if live.any():
            bound = min(bound, float(np.abs(p_a - p_b)[live].min()))
        near = may_come_within(motion, a, b, t_mid, start * dt, (stop - 1) * dt, p_a, p_b, _with_margin(bound))
        if len(widths) > 1:
            best, bound = _refine(motion, a[near], b[near], start[near], stop[near], best, bound, widths[1:])
        else:
            best = _scan(table, speeds, ends, dt, start[near], stop[near], a[near], b[near], best, width)
        bound = min(bound, best[0])
    return best, bound


def _nearest_at_start(table: PathTable, n: int) -> _Best:
    """The nearest two vehicles at t = 0: (distance m, 0.0, i, j), the distance computed as :func:`_scan` does."""
    from scipy.spatial import cKDTree

    pos = positions_at(table, np.zeros(n))
    points = np.column_stack([pos.real, pos.imag])
    neighbour = cKDTree(points).query(points, k=2)[1]
    own = np.arange(n)
    other = np.where(neighbour[:, 0] == own, neighbour[:, 1], neighbour[:, 0])  # duplicates: either order
    i = int(np.argmin(np.abs(pos - pos[other])))
    i, j = sorted((i, int(other[i])))
    return float(np.abs(pos[i] - pos[j])), 0.0, i, j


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
        if isinstance(path, InvalidInputError):  # e.g. a length beyond the supported range
            label = f"vehicles[{index}]" + ("" if fleet.ids[index] == index else f" (id {fleet.ids[index]!r})")
            raise InvalidInputError(f"{label}.{path.name}", path.value, f"{path.reason} (at the feasible time "
                                    f"{arrival!r} s)")
        if isinstance(path, CCCPlannerError):
            raise PlanningFailure(f"vehicle {fleet.ids[index]!r}: length {lengths[index]!r} m at the feasible "
                                  f"time {arrival!r} s got no path ({path})")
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


__all__ = ["FleetColumns", "FleetMotion", "FleetPlan", "FleetVehicle", "InfeasibleArrivalError", "PathTable",
           "arrival_time_sets", "checked_table", "feasible_arrival_times", "fleet_motion", "may_come_within",
           "min_separation", "motion_at", "path_table", "plain_table", "plan_fleet", "plan_reachable", "positions_at",
           "tree_span", "vehicle_time_sets"]
