"""Arriving on time: the arrival controller of issue 13, free of ROS.

Units: metres, radians, seconds; absolute times are integer nanoseconds of ROS time (``*_ns``).

:class:`ArrivalController` plans a path from the vehicle's pose to the goal whose length is
``speed x (deadline - now)`` -- the paper's desired length L for an arrival at the deadline at a constant
speed -- and stamps it: the pose at arc length ``s`` is due at ``start_ns + s / speed``. On each odometry
pose (:meth:`ArrivalController.update`) it compares the vehicle with that schedule, at most once per
``replan_period``:

* the scheduled arc length ``s_sched = clip((now - start_ns) x speed, 0, L)`` (at the plan's effective speed,
  see the speed ratio below) and the vehicle's arc length ``s_veh``: its foot point on the plan near where it
  was at the last odometry plus the way since (Newton's steps), or, when that is more than ``replan_distance``
  away, its nearest point, searched from a little before its previous one (a path that passes a point twice,
  e.g. a loop back to the start, is not joined at the wrong pass);
* a replan when ``|vehicle - path(s_sched)| > replan_distance`` or ``|s_sched - s_veh| / speed >
  replan_time_tolerance``: from the vehicle's pose (its foot point on the plan when it is that close: odometry
  noise does not bend the plan), of length ``speed x (deadline - now)``, with the
  objective ``nearest`` (:func:`ccc_planner.replanning.plan_nearest`) and the current path as reference, so
  the replan keeps the path's family (with no disturbance it is the current path's remainder);
* a length that is not reachable (below the shortest path, in an Oc gap, a deadline already passed) is
  replaced by the reachable length nearest to it (Chen et al.'s set, :func:`ccc_planner.reachable_lengths`;
  a tie goes to the shorter, the earlier arrival), and the plan reports its lateness;
* no replan once the vehicle is within ``goal_tolerance`` of the goal;
* the vehicle's *speed ratio* (``adapt_speed``): at each check, its progress along the plan over ``speed`` x
  the period; the median of the last ``SPEED_RATIO_WINDOWS`` ratios (those of a vehicle that stood, a stall,
  left out) is the ratio a replan plans for: length ``ratio x speed x (deadline - now)``, the stamps still at
  ``speed`` (the vehicle drives them ``ratio`` times as fast), and the checks against ``ratio x speed``. A
  vehicle 3 % slow (the simulator's ``speed_scale`` 0.97) then arrives on time: without it, it is late by 3 %
  of the time it spends on the last pieces of its path, the shortest path to the goal, which cannot absorb a
  delay. The first plan, and every plan of a vehicle that keeps to its stamps, plans at ``speed``.

Arrival: the vehicle is within ``goal_tolerance`` and ``goal_heading_tolerance`` of the goal, near the
plan's end (at most ``pi x goal_tolerance`` of it left: a vehicle that starts at its goal, a loop, has not
arrived), and its distance to the goal stops decreasing (by more than round-off and a tenth of the way the
plan's speed covers between two odometries: a standing vehicle's odometry noise is no progress,
``tolerances.ARRIVAL_STANDING_FRACTION``); it arrived at its closest odometry, at the time
interpolated from the odometry before at the plan's speed (never later than the closest odometry's stamp;
the last few millimetres, less than that fraction of a period's way, count as arrived); its position and
heading errors are those of the nearer of the last two odometries.
It has timed out when ``now`` is more than ``grace_time`` past the later of the deadline and the arrival the
plan in force at the deadline predicted (:attr:`ArrivalController.give_up_ns`): a vehicle late on a plan that
could not meet the deadline still gets there and reports its lateness; one that stopped is given up.
"""

from __future__ import annotations

import collections
import enum
import importlib
import math
import operator
import statistics
from dataclasses import dataclass

import numpy as np

from . import OBJECTIVES, Reachability, plan, reachable_lengths
from .errors import InvalidInputError, PlanningFailure
from .geometry import Pose, Trajectory, as_pose, nonnegative_finite, positive_finite, wrap_to_pi
from .tolerances import ARRIVAL_DISTANCE_TOL, ARRIVAL_STANDING_FRACTION
from .tracking import NS_PER_S, Curve, arrival_stamps_ns, curve_from_trajectory

# The objective nearest's module, and scipy.optimize that it loads, imported with this one (about a second): the
# first replan of a mission does not pay for it.
importlib.import_module(".replanning", __package__)

__all__ = ["FIRST_OBJECTIVES", "ArrivalController", "ArrivalPlan", "ArrivalSettings", "ArrivalStatus", "Outcome",
           "nearest_reachable_length"]

#: Objectives of the first plan (replans always use ``nearest``, which needs the previous path).
FIRST_OBJECTIVES = (*OBJECTIVES, "continuous")
#: The vehicle's speed ratio (its progress along the plan over ``speed`` x the time) is the median of the ratios
#: of the last this many replan checks ...
SPEED_RATIO_WINDOWS = 10
#: ... once there are at least this many (until then 1: the median of five outvotes two periods a stall's end or
#: the wait for a first path cut short) ...
SPEED_RATIO_MIN_WINDOWS = 5
#: ... of the ratios within this range: outside it the vehicle did not drive at a steady speed over the period
#: (it stood: a stall, or it jumped), which says nothing of its speed when it drives.
SPEED_RATIO_RANGE = (0.5, 2.0)


@dataclass(frozen=True)
class ArrivalSettings:
    """What the controller aims for and when it replans (validated on construction).

    Attributes:
        r_min: minimum turning radius, m (> 0).
        speed: m/s (> 0); the desired length is ``speed x (deadline - now)``.
        replan_period: s of ROS time (>= 0): at most one replan check per period. 0.2 s (the issue's
            default): ten odometries at 50 Hz, so a replan costs little of the node's time, while a slip is
            caught within 0.2 s.
        replan_distance: m (> 0): a replan when the vehicle is farther than this from where the plan says it
            is now. 0.05 m: the acceptance's arrival accuracy (0.05 s) at 1 m/s; a real odometry's noise is
            below it, so a vehicle on its path is not replanned for noise.
        replan_time_tolerance: s (> 0): a replan when the vehicle's slip along the plan (behind or ahead)
            exceeds this. 0.01 s, half a 50 Hz odometry period: a first plan that reaches the vehicle one
            period late (it starts 0.02 s late) is made up at the first check; what a vehicle slower than its
            schedule by a constant fraction is late by at the goal is at most this plus that fraction of
            ``replan_period`` (the slip grown since the last replan).
        goal_tolerance: m (> 0): arrived within this of the goal; no replans within it. 0.05 m: the last
            0.05 s at 1 m/s, too short for a replan to change the arrival.
        goal_heading_tolerance: rad (> 0): arrived with a heading within this of the goal's. 0.05 rad
            (3 degrees).
        grace_time: s (>= 0) after the later of the deadline and the arrival predicted then, without arriving:
            the outcome is TIMED_OUT. 5 s (a vehicle that stopped is given up).
        adapt_speed: learn the vehicle's speed ratio (see the module docstring) and plan for the speed it
            drives. True: a vehicle 3 % slower than its stamps is otherwise late by 3 % of the time it spends
            on the last pieces of its path, which are the shortest path to the goal and cannot absorb a delay
            (0.14 s on a 30 s mission whose last 4 s are a Dubins path).
    """

    r_min: float
    speed: float
    replan_period: float = 0.2
    replan_distance: float = 0.05
    replan_time_tolerance: float = 0.01
    goal_tolerance: float = 0.05
    goal_heading_tolerance: float = 0.05
    grace_time: float = 5.0
    adapt_speed: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.adapt_speed, bool):
            raise InvalidInputError("adapt_speed", self.adapt_speed, "must be True or False")
        for name in ("r_min", "speed", "replan_distance", "replan_time_tolerance", "goal_tolerance",
                     "goal_heading_tolerance"):
            object.__setattr__(self, name, positive_finite(getattr(self, name), name))
        for name in ("replan_period", "grace_time"):
            object.__setattr__(self, name, nonnegative_finite(getattr(self, name), name))


class Outcome(enum.Enum):
    """How a mission ended."""

    ARRIVED = "arrived"
    TIMED_OUT = "timed_out"


@dataclass(frozen=True)
class ArrivalPlan:
    """A stamped plan: the pose at arc length ``s`` is due at ``start_ns + s / speed`` (:meth:`stamps_ns`).

    The vehicle is expected to drive it at ``effective_speed`` = its learnt speed ratio x ``speed``
    (``ArrivalSettings.adapt_speed``; equal to ``speed`` for a vehicle that keeps to its stamps, and for the
    first plan): the lengths and times below are at that speed.

    Attributes:
        path: starts at the vehicle's pose (a replan: at its foot point on the previous plan when it is that close,
            see :meth:`ArrivalController.update`), ends at the goal (every |radius| >= r_min).
        start_ns: ROS time of the path's start, ns.
        desired_length: ``effective_speed x (deadline - start)``, m (negative for a deadline already passed);
            when it is not reachable ``path.length`` is the reachable length nearest to it and ``lateness != 0``.
        predicted_arrival_ns: ``start_ns + path.length / effective_speed``, ns.
        lateness: s, predicted arrival - deadline (+ late, - early); exactly 0 for a reachable length.
        is_replan: False for the first plan.
        speed: m/s of the stamps (``ArrivalSettings.speed``).
        effective_speed: m/s the vehicle is expected to drive.
        reachable: whether ``desired_length`` is reachable (then ``path.length`` is it, to 1e-10 relative).
        objective: the objective that planned ``path`` (``nearest`` for replans; another one only as a fallback
            when ``nearest`` found no path, see :meth:`ArrivalController.update`).
    """

    path: Trajectory
    start_ns: int
    desired_length: float
    predicted_arrival_ns: int
    lateness: float
    is_replan: bool
    speed: float
    effective_speed: float
    reachable: bool
    objective: str

    def stamps_ns(self, arc_lengths: object) -> np.ndarray:
        """The times (int64 ns) the poses at ``arc_lengths`` (m) are due: ``start_ns + round(s / speed)``
        (:func:`ccc_planner.tracking.arrival_stamps_ns`; raises its InvalidInputError beyond int64)."""
        return arrival_stamps_ns(arc_lengths, self.speed, self.start_ns)


@dataclass(frozen=True)
class ArrivalStatus:
    """What :meth:`ArrivalController.update` returns for one odometry pose.

    Attributes:
        plan: a new plan to publish now, else ``None`` (keep the current one).
        remaining_length: m along the current plan from the vehicle's nearest point (at the end: at arrival).
        predicted_arrival_ns: now + remaining_length / the plan's effective speed (at the end: the arrival
            time, or now).
        predicted_lateness: s, predicted arrival - deadline.
        replans: replans after the first plan.
        outcome: ``None`` while under way.
        arrival_ns: when ARRIVED: the interpolated time the vehicle reached its closest point to the goal.
        position_error: m, vehicle - goal now (when ARRIVED: the nearer of the last two odometries).
        heading_error: rad, |wrapped heading difference| (idem).
        arrival_lateness: s, arrival_ns - deadline when ARRIVED, else ``None``.
        time_slip: s, (scheduled - vehicle's arc length) / effective speed on the plan the vehicle was compared
            with (+ behind schedule).
        position_deviation: m, vehicle - the plan's scheduled pose now.
    """

    plan: ArrivalPlan | None
    remaining_length: float
    predicted_arrival_ns: int
    predicted_lateness: float
    replans: int
    outcome: Outcome | None
    arrival_ns: int | None
    position_error: float
    heading_error: float
    arrival_lateness: float | None = None
    time_slip: float = 0.0
    position_deviation: float = 0.0


def nearest_reachable_length(reach: Reachability, length: float) -> float:
    """The reachable length (m) nearest to ``length`` (m): itself when reachable, else the nearer of the largest
    reachable length below it and the smallest above it (a tie: the shorter); the shortest path's length for a
    length below it (e.g. negative: a deadline already passed)."""
    if reach.contains(length):
        return length
    below, above = reach.nearest_below(length), reach.nearest_above(length)
    if below is None:
        assert above is not None  # every set is unbounded above
        return above
    if above is None or length - below <= above - length:
        return below
    return above


@dataclass(frozen=True)
class _Odometry:
    """One odometry pose as the controller saw it."""

    t_ns: int
    pose: Pose
    goal_distance: float  # m
    heading_error: float  # rad
    remaining_length: float  # m along the plan of the time


def _as_ns(value: object, name: str) -> int:
    """An integer number of nanoseconds (an int or numpy integer, not a bool or a float)."""
    if isinstance(value, bool):
        raise InvalidInputError(name, value, "must be an integer number of nanoseconds, not a bool")
    try:
        return operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise InvalidInputError(name, value, "must be an integer number of nanoseconds (ROS time)") from None


def _tail_curve(path: Trajectory, s_from: float) -> Curve:
    """The exact curve of ``path`` from arc length ``s_from`` (m, inside the path) on."""
    starts, curvatures, lengths = [], [], []
    offset = 0.0
    for seg in path.segments:
        end = offset + seg.length
        if end > s_from:
            cut = max(0.0, s_from - offset)
            starts.append(tuple(seg.pose_at(cut)))
            curvatures.append(seg.curvature)
            lengths.append(seg.length - cut)
        offset = end
    return Curve.from_pieces(starts, curvatures, lengths, path.end_pose)


class ArrivalController:
    """Plans to arrive at ``goal`` at ``deadline_ns`` and replans on odometry (see the module docstring).

    Args:
        goal: (x m, y m, heading rad).
        deadline_ns: the arrival deadline, ROS time, integer ns.
        settings: :class:`ArrivalSettings`.
        objective: of the first plan, one of :data:`FIRST_OBJECTIVES` (replans use ``nearest``).

    Raises:
        InvalidInputError: naming the refused value.
    """

    def __init__(self, goal: Pose, deadline_ns: int, settings: ArrivalSettings, objective: str = "paper") -> None:
        if not isinstance(settings, ArrivalSettings):
            raise InvalidInputError("settings", settings, "must be an ArrivalSettings")
        if objective not in FIRST_OBJECTIVES:
            raise InvalidInputError("objective", objective, f"the first plan's objective is one of "
                                                            f"{', '.join(FIRST_OBJECTIVES)} (replans use nearest)")
        self._goal = as_pose(goal, "goal")
        self._deadline_ns = _as_ns(deadline_ns, "deadline_ns")
        self._settings = settings
        self._objective = objective
        self._period_ns = round(settings.replan_period * NS_PER_S)
        self._grace_ns = round(settings.grace_time * NS_PER_S)
        self._give_up_ns: int | None = None  # fixed when the deadline passes (see give_up_ns)
        self._plan: ArrivalPlan | None = None
        self._curve: Curve | None = None
        self._replans = 0
        self._last_ns: int | None = None
        self._check_ns = 0  # ns: the last replan check (or the start)
        self._check_s = 0.0  # m: the vehicle's arc length on the current plan then
        self._ratios: collections.deque[float] = collections.deque(maxlen=SPEED_RATIO_WINDOWS)
        self._s_vehicle = 0.0  # m: the vehicle's arc length on the current plan at the last odometry
        self._previous: _Odometry | None = None  # the last odometry
        self._before: _Odometry | None = None  # the one before it
        self._final: ArrivalStatus | None = None

    # ------------------------------------------------------------------ state

    @property
    def plan(self) -> ArrivalPlan | None:
        """The current plan (``None`` before :meth:`start`)."""
        return self._plan

    @property
    def replans(self) -> int:
        """Replans after the first plan."""
        return self._replans

    @property
    def deadline_ns(self) -> int:
        """The deadline, ns of ROS time."""
        return self._deadline_ns

    @property
    def give_up_ns(self) -> int:
        """When the outcome becomes TIMED_OUT without an arrival (ns of ROS time): ``grace_time`` after the later
        of the deadline and the arrival predicted by the plan in force at the deadline (fixed then; before it,
        by the current plan)."""
        if self._give_up_ns is not None:
            return self._give_up_ns
        predicted = self._plan.predicted_arrival_ns if self._plan is not None else self._deadline_ns
        return max(self._deadline_ns, predicted) + self._grace_ns

    @property
    def goal(self) -> Pose:
        """The goal pose."""
        return self._goal

    @property
    def settings(self) -> ArrivalSettings:
        """The settings."""
        return self._settings

    @property
    def outcome(self) -> Outcome | None:
        """How the mission ended, ``None`` while under way."""
        return None if self._final is None else self._final.outcome

    @property
    def speed_ratio(self) -> float:
        """The vehicle's learnt speed ratio (its speed over ``speed``; see :data:`SPEED_RATIO_WINDOWS`); 1 until
        there are ``SPEED_RATIO_MIN_WINDOWS`` periods of steady driving, and always 1 without ``adapt_speed``."""
        if not self._settings.adapt_speed or len(self._ratios) < SPEED_RATIO_MIN_WINDOWS:
            return 1.0
        return statistics.median(self._ratios)

    # ------------------------------------------------------------------ planning

    def _make_plan(self, pose: Pose, now_ns: int, reference: Trajectory | None) -> ArrivalPlan:
        """A plan from ``pose`` at ``now_ns`` (see the module docstring); the objectives in turn (``nearest``
        with ``reference``, else the first plan's, else ``paper``) until one finds a path.

        Raises:
            InvalidInputError: a problem outside the planner's range. PlanningFailure: no objective found a
                path (a planner bug; the current plan stays).
        """
        st = self._settings
        effective = st.speed * (self.speed_ratio if reference is not None else 1.0)
        desired = effective * ((self._deadline_ns - now_ns) / NS_PER_S)
        reach = reachable_lengths(pose, self._goal, st.r_min)
        length = nearest_reachable_length(reach, desired)
        reachable = length == desired
        objectives = list(dict.fromkeys((*(("nearest",) if reference is not None else ()), self._objective,
                                         "paper")))
        failure: PlanningFailure | None = None
        for objective in objectives:
            try:
                path = plan(pose, self._goal, length, st.r_min, objective=objective,
                            reference=reference if objective == "nearest" else None)
            except PlanningFailure as error:
                failure = error
                continue
            travel_s = path.length / effective
            predicted = now_ns + round(travel_s * NS_PER_S)
            lateness = 0.0 if reachable else (now_ns - self._deadline_ns) / NS_PER_S + travel_s
            return ArrivalPlan(path, now_ns, desired, predicted, lateness, reference is not None, st.speed,
                               effective, reachable, objective)
        assert failure is not None
        raise failure

    def _adopt(self, new: ArrivalPlan) -> None:
        self._plan = new
        self._curve = curve_from_trajectory(new.path) if new.path.segments else None
        self._s_vehicle = 0.0
        self._check_s = 0.0

    def start(self, pose: Pose, now_ns: int) -> ArrivalPlan:
        """The first plan, from ``pose`` at ``now_ns`` (the objective given); starts the mission over if called
        again.

        Raises:
            InvalidInputError: a bad pose or time, or a problem outside the planner's range.
        """
        pose, now_ns = as_pose(pose, "pose"), _as_ns(now_ns, "now_ns")
        first = self._make_plan(pose, now_ns, None)
        self._adopt(first)
        self._replans = 0
        self._last_ns = self._check_ns = now_ns
        self._ratios.clear()
        self._final = None
        self._before = None
        self._previous = self._odometry(pose, now_ns, first.path.length)
        return first

    # ------------------------------------------------------------------ following

    def _odometry(self, pose: Pose, now_ns: int, remaining: float) -> _Odometry:
        goal = self._goal
        return _Odometry(now_ns, pose, math.hypot(pose.x - goal.x, pose.y - goal.y),
                         abs(wrap_to_pi(pose.theta - goal.theta)), remaining)

    def _vehicle_arc_length(self, pose: Pose, elapsed_s: float) -> float:
        """The vehicle's arc length on the plan (m), ``elapsed_s`` after the last odometry: the foot point near
        where it should be by then if that is within ``replan_distance`` of it, with its heading (the usual
        case, a few Newton steps); else its nearest point, searched from ``replan_distance + goal_tolerance``
        before its previous one on (the vehicle does not drive backwards; a loop's end is not its start)."""
        plan_, curve, st = self._plan, self._curve, self._settings
        assert plan_ is not None
        if curve is None:  # the empty path (start = goal)
            return 0.0
        s_from = max(0.0, self._s_vehicle - (st.replan_distance + st.goal_tolerance))
        guess = min(self._s_vehicle + elapsed_s * plan_.effective_speed, curve.length)
        s = curve.foot_point(pose.x, pose.y, guess, s_from, curve.length)
        (x, y, heading), _ = curve.pose_at(s)
        if math.hypot(x - pose.x, y - pose.y) <= st.replan_distance and math.cos(heading - pose.theta) > 0.0:
            return s
        s = curve.nearest(pose.x, pose.y, pose.theta)
        if s < s_from:  # a nearer pass earlier on the path: search the part from s_from on
            s = s_from + _tail_curve(plan_.path, s_from).nearest(pose.x, pose.y, pose.theta)
        return min(max(s, 0.0), plan_.path.length)

    def update(self, pose: Pose, now_ns: int) -> ArrivalStatus:
        """Compare the vehicle at ``pose`` (its odometry at ``now_ns``) with the plan; replan when it is off
        schedule (at most once per ``replan_period``); tell when it arrived or timed out. A replan starts at
        the vehicle's foot point on the plan when the vehicle is within ``replan_distance`` of it, heading within
        ``goal_heading_tolerance`` of the plan there (odometry noise does not bend the plan), else at its pose.
        Calls after the outcome return the final status again; a call before :meth:`start` starts (and returns
        the plan).

        Raises:
            InvalidInputError: a bad pose, a time that is not an integer or earlier than the last one, or a
                problem outside the planner's range. PlanningFailure: no objective found a path (a planner
                bug; the current plan stays).
        """
        pose, now_ns = as_pose(pose, "pose"), _as_ns(now_ns, "now_ns")
        if self._last_ns is not None and now_ns < self._last_ns:
            raise InvalidInputError("now_ns", now_ns, f"is earlier than the last odometry's time {self._last_ns} "
                                                      "ns; ROS time must not go back within a mission")
        if self._final is not None:
            return self._final
        if self._plan is None:
            first = self.start(pose, now_ns)
            return self._status(first, first.path.length, self._previous, None, 0.0, 0.0)
        st, current = self._settings, self._plan
        assert self._last_ns is not None
        s_vehicle = self._vehicle_arc_length(pose, (now_ns - self._last_ns) / NS_PER_S)
        self._s_vehicle, self._last_ns = s_vehicle, now_ns
        here = self._odometry(pose, now_ns, current.path.length - s_vehicle)
        s_due = min(max((now_ns - current.start_ns) / NS_PER_S * current.effective_speed, 0.0), current.path.length)
        due = Pose(*current.path.start) if self._curve is None else self._curve.pose_at(s_due)[0]
        deviation = math.hypot(pose.x - due.x, pose.y - due.y)
        slip = (s_due - s_vehicle) / current.effective_speed
        arrived = self._arrival(here)
        if arrived is not None:
            return arrived
        if self._give_up_ns is None and now_ns >= self._deadline_ns:
            self._give_up_ns = self.give_up_ns
        if self._give_up_ns is not None and now_ns > self._give_up_ns:
            self._final = self._status(None, here.remaining_length, here, Outcome.TIMED_OUT, slip, deviation)
            return self._final
        new = None
        if now_ns - self._check_ns >= self._period_ns:
            self._learn_speed(s_vehicle, now_ns)
            off = deviation > st.replan_distance or abs(slip) > st.replan_time_tolerance
            if off and here.goal_distance > st.goal_tolerance:
                new = self._make_plan(self._replan_start(pose, s_vehicle), now_ns, current.path)
                self._adopt(new)
                self._replans += 1
                here = self._odometry(pose, now_ns, new.path.length)
        self._before, self._previous = self._previous, here
        return self._status(new, here.remaining_length, here, None, slip, deviation)

    def _replan_start(self, pose: Pose, s_vehicle: float) -> Pose:
        """Where a replan starts: the vehicle's foot point on the plan (the plan's pose at ``s_vehicle``) when
        the vehicle is within ``replan_distance`` of it and heads within ``goal_heading_tolerance`` of it, so
        that odometry noise does not bend the plan (a pose a few millimetres beside the last metre of a path
        may have no short path to the goal, only a loop); else the vehicle's pose."""
        if self._curve is None:
            return pose
        foot, _ = self._curve.pose_at(s_vehicle)
        if (math.hypot(foot.x - pose.x, foot.y - pose.y) <= self._settings.replan_distance
                and abs(wrap_to_pi(foot.theta - pose.theta)) <= self._settings.goal_heading_tolerance):
            return foot
        return pose

    def _learn_speed(self, s_vehicle: float, now_ns: int) -> None:
        """Record the vehicle's speed ratio over the period since the last check (see :data:`SPEED_RATIO_RANGE`)."""
        elapsed_s = (now_ns - self._check_ns) / NS_PER_S
        if elapsed_s > 0.0:
            ratio = (s_vehicle - self._check_s) / (self._settings.speed * elapsed_s)
            if SPEED_RATIO_RANGE[0] <= ratio <= SPEED_RATIO_RANGE[1]:
                self._ratios.append(ratio)
        self._check_ns, self._check_s = now_ns, s_vehicle

    def _arrival(self, here: _Odometry) -> ArrivalStatus | None:
        """The final status when the last odometry was the vehicle's closest to the goal (see the module
        docstring), else ``None``."""
        st, closest, before = self._settings, self._previous, self._before
        if (closest is None or closest.goal_distance > st.goal_tolerance
                or closest.heading_error > st.goal_heading_tolerance
                or closest.remaining_length > math.pi * st.goal_tolerance):
            return None
        assert self._plan is not None
        speed = self._plan.effective_speed
        no_progress = max(ARRIVAL_DISTANCE_TOL * max(1.0, st.goal_tolerance),
                          ARRIVAL_STANDING_FRACTION * speed * (here.t_ns - closest.t_ns) / NS_PER_S)
        if here.goal_distance < closest.goal_distance - no_progress:
            return None
        arrival_ns = closest.t_ns
        if before is not None:
            step = math.hypot(closest.pose.x - before.pose.x, closest.pose.y - before.pose.y)
            arrival_ns = min(closest.t_ns, before.t_ns + round(step / speed * NS_PER_S))
        lateness = (arrival_ns - self._deadline_ns) / NS_PER_S
        at = here if here.goal_distance < closest.goal_distance else closest  # where it stands: the nearer
        self._final = ArrivalStatus(None, at.remaining_length, arrival_ns, lateness, self._replans,
                                    Outcome.ARRIVED, arrival_ns, at.goal_distance, at.heading_error, lateness)
        return self._final

    def _status(self, new: ArrivalPlan | None, remaining: float, here: _Odometry | None, outcome: Outcome | None,
                slip: float, deviation: float) -> ArrivalStatus:
        assert here is not None and self._plan is not None
        predicted = here.t_ns + round(remaining / self._plan.effective_speed * NS_PER_S)
        return ArrivalStatus(new, remaining, predicted, (predicted - self._deadline_ns) / NS_PER_S, self._replans,
                             outcome, None, here.goal_distance, here.heading_error, None, slip, deviation)
