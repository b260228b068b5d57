"""Following a stamped path by arc length: the kinematics of ``ccc_vehicle_sim``, free of ROS.

Units: metres, radians, seconds; absolute times are integer nanoseconds (ROS time).

* :class:`Curve`: the path's geometry, constant-curvature pieces parametrised by arc length ``s``.
  Built from the analytic path (:meth:`Curve.from_pieces`, :func:`curve_from_trajectory`: the exact
  arcs and straights of the paper's C^{r1}C^{r2}C^{r3} path, Section 2) or from sampled poses
  (:meth:`Curve.from_poses`: between two poses the circular arc that starts at the first pose and
  turns by the heading difference, so it never cuts a corner and is exact for poses sampled from an
  arc or a straight).
* :class:`Schedule`: the nominal arc length ``s(t)``, piecewise linear in time through the poses'
  stamps (exact at the stamps), or at a constant speed for a path without stamps.
* :class:`Follower`: the vehicle. Its own schedule clock ``tau`` advances at ``speed_scale`` times
  ROS time while it moves, and it stands at ``s(tau)``; so it drives ``speed_scale`` times the
  scheduled speed of the place it is at, stands still during a stall and afterwards resumes at the
  scheduled speed without catching up (catching up is the planner's job). It never starts a path
  before the stamp of the point it joins at, and stops at the final pose.

Replacing the path (:meth:`Follower.follow`): the vehicle joins the new path at the point nearest
to where it is (the earliest such point, should the path pass there twice) and continues from its
stamp. A path planned from the vehicle's own pose starts where the vehicle is, and the join moves
it by the small divergence of the two curves over the latency; the join's distance and heading
difference are reported (:class:`Join`) so the caller can warn when they exceed a tolerance.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .geometry import Pose, Trajectory, positive_finite, wrap_to_pi

NS_PER_S = 1_000_000_000
#: Consecutive poses with the same stamp may be at most this far apart (metres; ~1 ns of round-off at 1 km/s).
SAME_STAMP_DISTANCE = 1e-6
#: Grid of :meth:`Curve.nearest`: at most this turn (radians) between candidate points on a piece.
NEAREST_GRID_TURN = math.pi / 32
#: :meth:`Curve.nearest` stops refining at this arc length step (metres, relative to max(1, curve length)).
NEAREST_TOLERANCE = 1e-13
#: At most this many Newton steps of :meth:`Curve.nearest` (quadratic convergence: a handful suffice).
NEAREST_ITERATIONS = 20
#: Points closer than the nearest one plus this (metres, relative to max(1, curve length)) tie; the earliest wins.
NEAREST_TIE = 1e-9
#: The int64 range of a stamp in nanoseconds (about +-292 years): numpy's integer stamps hold no more.
_INT64_NS = float(2**63)


def arrival_stamps_ns(arc_lengths: Sequence[float] | np.ndarray, speed: float, start_ns: int) -> np.ndarray:
    """The stamps (int64 ns of ROS time) at which the points at ``arc_lengths`` (m) are due at a constant
    ``speed`` (m/s) from ``start_ns`` (ns): ``start_ns + round(s / speed x 1e9)``, ties to even. The one
    stamping rule of a Path in arrival-time mode, of an arrival plan and of a path without stamps.

    Raises:
        InvalidInputError: ``speed`` not finite and > 0, or a stamp beyond the int64 nanoseconds.
    """
    v = positive_finite(speed, "speed")
    offsets = np.round(np.asarray(arc_lengths, dtype=float) / v * NS_PER_S)
    lo, hi = (float(offsets.min()), float(offsets.max())) if offsets.size else (0.0, 0.0)
    if not max(abs(lo), abs(hi)) + abs(start_ns) < _INT64_NS:
        raise InvalidInputError("stamps", f"{start_ns / NS_PER_S:.9g} s + [{lo / NS_PER_S:.6g}, {hi / NS_PER_S:.6g}] s",
                                "are beyond the int64 nanoseconds of a stamp (about 292 years)")
    return start_ns + offsets.astype(np.int64)


def _chord_poses(x0, y0, theta0, curvature, ds):
    """Poses ``ds`` metres along constant-curvature pieces: p0 + ds sinc(kappa ds / 2) (cos, sin)(theta0 + kappa ds / 2)
    (the exact chord of an arc, stable for kappa -> 0)."""
    half = 0.5 * curvature * ds
    chord = ds * np.sinc(half / math.pi)
    mid = theta0 + half
    return x0 + chord * np.cos(mid), y0 + chord * np.sin(mid), theta0 + curvature * ds


@dataclass(frozen=True)
class Curve:
    """A path of constant-curvature pieces, parametrised by arc length (metres).

    Attributes:
        offsets: arc length at the start of each piece, then the total length (``n + 1`` values).
        x0, y0, theta0: start pose of each piece (metres, radians).
        curvature: signed curvature of each piece, 1/m (> 0 left).
        correction_x, correction_y: a position offset (metres) reached linearly at each piece's end
            (0 for the analytic path; for sampled poses the round-off by which the arc misses the next pose).
        end: the final pose (where the vehicle stops).
    """

    offsets: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    theta0: np.ndarray
    curvature: np.ndarray
    correction_x: np.ndarray
    correction_y: np.ndarray
    end: Pose

    @property
    def length(self) -> float:
        """Total arc length, metres."""
        return float(self.offsets[-1])

    @classmethod
    def from_pieces(cls, starts: Sequence[Pose], curvatures: Sequence[float], lengths: Sequence[float],
                    end: Pose) -> Curve:
        """The exact curve of arcs and straights (curvature 0) from their start poses and lengths (metres).

        Raises:
            InvalidInputError: no piece, a non-finite value or a negative length.
        """
        starts_arr = np.asarray(starts, dtype=float).reshape(-1, 3)
        kappa, length = np.asarray(curvatures, dtype=float), np.asarray(lengths, dtype=float)
        if starts_arr.shape[0] == 0 or not (starts_arr.shape[0] == kappa.size == length.size):
            raise InvalidInputError("pieces", starts_arr.shape[0], "need one or more pieces, each with a curvature "
                                                                   "and a length")
        values = np.concatenate((starts_arr.ravel(), kappa, length, np.asarray(end, dtype=float)))
        if not np.all(np.isfinite(values)):
            raise InvalidInputError("pieces", values.tolist(), "must be finite")
        if np.any(length < 0.0):
            raise InvalidInputError("lengths", length.tolist(), "must be >= 0")
        zero = np.zeros(kappa.size)
        return cls(np.concatenate(([0.0], np.cumsum(length))), starts_arr[:, 0], starts_arr[:, 1],
                   starts_arr[:, 2], kappa, zero, zero.copy(), Pose(*(float(v) for v in end)))

    @classmethod
    def from_poses(cls, x: Sequence[float], y: Sequence[float], theta: Sequence[float]) -> Curve:
        """Circular interpolation between consecutive poses (metres, radians), at least two of them.

        Between poses i and i+1 the piece turns by the heading difference dtheta (wrapped to (-pi, pi]) over
        the arc length d / sinc(dtheta / 2) of the chord d, so it starts with pose i's heading and ends with
        pose i+1's; whatever the arc misses pose i+1 by is added linearly along the piece (nothing, up to
        round-off, for poses sampled from arcs and straights).
        """
        xs, ys, ths = (np.asarray(v, dtype=float) for v in (x, y, theta))
        if xs.size < 2 or not (xs.size == ys.size == ths.size):
            raise InvalidInputError("poses", xs.size, "need two or more poses with x, y and heading each")
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys)) and np.all(np.isfinite(ths))):
            raise InvalidInputError("poses", "non-finite value", "every x, y and heading must be finite")
        dx, dy = np.diff(xs), np.diff(ys)
        turn = np.mod(np.diff(ths) + math.pi, 2 * math.pi) - math.pi
        turn = np.where(turn == -math.pi, math.pi, turn)
        chord = np.hypot(dx, dy)
        length = chord / np.sinc(0.5 * turn / math.pi)
        kappa = np.divide(turn, length, out=np.zeros_like(turn), where=length > 0.0)
        ex, ey, _ = _chord_poses(xs[:-1], ys[:-1], ths[:-1], kappa, length)
        end = Pose(float(xs[-1]), float(ys[-1]), float(wrap_to_pi(ths[-1])))
        return cls(np.concatenate(([0.0], np.cumsum(length))), xs[:-1], ys[:-1], ths[:-1], kappa,
                   xs[1:] - ex, ys[1:] - ey, end)

    def _piece(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        index = np.clip(np.searchsorted(self.offsets, s, side="right") - 1, 0, self.x0.size - 1)
        return index, np.clip(s - self.offsets[index], 0.0, np.diff(self.offsets)[index])

    def poses_at(self, s: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y, heading wrapped to (-pi, pi], curvature)`` at arc lengths ``s`` (metres, clamped to the curve);
        at and beyond the length exactly the final pose, with the last piece's curvature."""
        s_arr = np.asarray(s, dtype=float)
        index, ds = self._piece(s_arr)
        x, y, th = _chord_poses(self.x0[index], self.y0[index], self.theta0[index], self.curvature[index], ds)
        piece_length = np.diff(self.offsets)[index]
        fraction = np.divide(ds, piece_length, out=np.zeros_like(ds), where=piece_length > 0.0)
        x, y = x + fraction * self.correction_x[index], y + fraction * self.correction_y[index]
        th = np.mod(th + math.pi, 2 * math.pi) - math.pi
        at_end = s_arr >= self.length
        x, y = np.where(at_end, self.end.x, x), np.where(at_end, self.end.y, y)
        th = np.where(at_end, self.end.theta, th)
        return x, y, th, self.curvature[index]

    @functools.cached_property
    def _as_lists(self) -> tuple[list[float], ...]:
        return tuple(a.tolist() for a in (self.offsets, self.x0, self.y0, self.theta0, self.curvature,
                                          self.correction_x, self.correction_y))

    def pose_at(self, s: float) -> tuple[Pose, float]:
        """The pose (heading wrapped to (-pi, pi]) and the signed curvature (1/m) at arc length ``s`` (metres):
        :meth:`poses_at` for one value, on Python floats (about 20 times faster than numpy for one)."""
        offsets, x0, y0, theta0, curvature, cx, cy = self._as_lists
        s = float(s)
        if s >= offsets[-1]:
            return self.end, curvature[-1]
        i = min(max(bisect.bisect_right(offsets, s) - 1, 0), len(x0) - 1)
        piece_length = offsets[i + 1] - offsets[i]
        ds = min(max(s - offsets[i], 0.0), piece_length)
        kappa = curvature[i]
        half = 0.5 * kappa * ds
        chord = ds * (math.sin(half) / half if half != 0.0 else 1.0)
        mid = theta0[i] + half
        fraction = ds / piece_length if piece_length > 0.0 else 0.0
        x = x0[i] + chord * math.cos(mid) + fraction * cx[i]
        y = y0[i] + chord * math.sin(mid) + fraction * cy[i]
        heading = (theta0[i] + kappa * ds + math.pi) % (2 * math.pi) - math.pi
        return Pose(x, y, heading), kappa

    def nearest(self, x: float, y: float, heading: float | None = None) -> float:
        """Arc length (metres) of the point of the curve nearest to ``(x, y)``; of points that tie (within
        ``NEAREST_TIE``) the earliest. With a ``heading`` (radians), only points whose heading is within
        pi/2 of it count, if there are any (a path that comes back the other way is not joined there).
        A grid of at most ``NEAREST_GRID_TURN`` per step on every piece, then Newton steps to the foot
        point between the best grid point's neighbours (:meth:`foot_point`)."""
        piece_length = np.diff(self.offsets)
        steps = np.minimum(4096, np.ceil(np.abs(self.curvature) * piece_length / NEAREST_GRID_TURN)).astype(int) + 1
        piece = np.repeat(np.arange(steps.size), steps + 1)
        first = np.repeat(np.cumsum(steps + 1) - (steps + 1), steps + 1)
        fraction = (np.arange(piece.size) - first) / steps[piece]
        grid = np.unique(self.offsets[piece] + fraction * piece_length[piece])  # sorted, each boundary once
        gx, gy, gth, _ = self.poses_at(grid)
        dist = np.hypot(gx - x, gy - y)
        if heading is not None:
            ahead = np.cos(gth - heading) > 0.0
            if ahead.any():
                dist = np.where(ahead, dist, np.inf)
        scale = max(1.0, self.length)
        best = int(np.flatnonzero(dist <= dist.min() + NEAREST_TIE * scale)[0])
        lo, hi = float(grid[max(best - 1, 0)]), float(grid[min(best + 1, grid.size - 1)])
        s = self.foot_point(x, y, float(grid[best]), lo, hi)
        found, _ = self.pose_at(s)
        return s if math.hypot(found.x - x, found.y - y) <= dist[best] else float(grid[best])

    def foot_point(self, x: float, y: float, s: float, lo: float, hi: float) -> float:
        """The foot point (arc length, metres) of ``(x, y)`` on the curve nearest to ``s`` along it, within the
        bracket ``[lo, hi]`` (metres): Newton's steps on (c(s) - p) . t(s) = 0 from ``s`` (a gradient step where
        the distance is not convex, the point beyond the centre of curvature), until a step is at most
        ``NEAREST_TOLERANCE`` x max(1, length), at most ``NEAREST_ITERATIONS`` of them."""
        tol = NEAREST_TOLERANCE * max(1.0, self.length)
        for _ in range(NEAREST_ITERATIONS):
            (cx, cy, heading), kappa = self.pose_at(s)
            ux, uy = cx - x, cy - y
            tx, ty = math.cos(heading), math.sin(heading)
            slope = 1.0 + kappa * (uy * tx - ux * ty)
            along = ux * tx + uy * ty
            s_next = min(max(s - (along / slope if slope > 0.0 else along), lo), hi)
            if abs(s_next - s) <= tol:
                return s_next
            s = s_next
        return s


def curve_from_trajectory(traj: Trajectory) -> Curve:
    """The exact :class:`Curve` of a planned path (its segments' start poses, curvatures, lengths)."""
    if not traj.segments:
        raise InvalidInputError("trajectory", traj.word, "has no segments (an empty path)")
    return Curve.from_pieces([tuple(seg.start) for seg in traj.segments], [seg.curvature for seg in traj.segments],
                             [seg.length for seg in traj.segments], traj.end_pose)


@dataclass(frozen=True)
class Schedule:
    """The nominal arc length over time: through ``(t_ns[i], s[i])``, linear in between, constant outside.

    Attributes:
        s: arc length of each pose, metres, non-decreasing.
        t_ns: stamp of each pose, integer nanoseconds (ROS time), non-decreasing.
    """

    s: np.ndarray
    t_ns: np.ndarray

    @classmethod
    def from_stamps(cls, s: Sequence[float], t_ns: Sequence[int]) -> Schedule:
        """A schedule from poses' arc lengths (metres) and stamps (ns).

        Raises:
            InvalidInputError: sizes differ or below two, a stamp earlier than the one before, or two poses
                with one stamp more than ``SAME_STAMP_DISTANCE`` apart (the vehicle would have to jump).
        """
        s_arr, t_arr = np.asarray(s, dtype=float), np.asarray(t_ns, dtype=np.int64)
        if s_arr.size < 2 or s_arr.size != t_arr.size:
            raise InvalidInputError("stamps", t_arr.size, f"need one per pose ({s_arr.size}), two or more")
        dt = np.diff(t_arr)
        back = np.flatnonzero(dt < 0)
        if back.size:
            i = int(back[0])
            raise InvalidInputError(f"poses[{i + 1}].header.stamp", f"{int(t_arr[i + 1])} ns",
                                    f"is earlier than pose {i}'s stamp {int(t_arr[i])} ns; stamps must not decrease")
        jump = np.flatnonzero((dt == 0) & (np.diff(s_arr) > SAME_STAMP_DISTANCE))
        if jump.size:
            i = int(jump[0])
            raise InvalidInputError(f"poses[{i + 1}].header.stamp", f"{int(t_arr[i + 1])} ns",
                                    f"equals pose {i}'s although the poses are {s_arr[i + 1] - s_arr[i]:.6g} m apart "
                                    "along the path (the vehicle would have to jump)")
        return cls(s_arr, t_arr)

    @classmethod
    def at_speed(cls, s: Sequence[float], speed: float, s_start: float, t_start_ns: int) -> Schedule:
        """Constant ``speed`` (m/s): arc length ``s_start`` (metres) at ``t_start_ns``."""
        s_arr = np.asarray(s, dtype=float)
        return cls(s_arr, np.maximum.accumulate(arrival_stamps_ns(s_arr - s_start, speed, t_start_ns)))

    @property
    def start_ns(self) -> int:
        """The first stamp, ns."""
        return int(self.t_ns[0])

    @property
    def end_ns(self) -> int:
        """The last stamp, ns."""
        return int(self.t_ns[-1])

    @functools.cached_property
    def seconds(self) -> np.ndarray:
        """The stamps as seconds after the first one."""
        return (self.t_ns - self.start_ns) / NS_PER_S

    def _seconds(self, t_ns: int) -> float:
        return (int(t_ns) - self.start_ns) / NS_PER_S

    def arc_length_at(self, t_ns: int) -> float:
        """Nominal arc length (metres) at time ``t_ns``."""
        return self.arc_length_at_seconds(self._seconds(t_ns))

    def arc_length_at_seconds(self, tau: float) -> float:
        """Nominal arc length (metres) ``tau`` seconds after the first stamp."""
        t = self.seconds
        i = int(np.searchsorted(t, tau, side="right")) - 1
        if i < 0:
            return float(self.s[0])
        if i >= t.size - 1:
            return float(self.s[-1])
        return float(self.s[i] + (self.s[i + 1] - self.s[i]) * (tau - t[i]) / (t[i + 1] - t[i]))

    def speed_at_seconds(self, tau: float) -> float:
        """Scheduled speed (m/s) ``tau`` seconds after the first stamp (0 before the first, from the last)."""
        t = self.seconds
        i = int(np.searchsorted(t, tau, side="right")) - 1
        if i < 0 or i >= t.size - 1:
            return 0.0
        return float((self.s[i + 1] - self.s[i]) / (t[i + 1] - t[i]))

    def seconds_at(self, s: float) -> float:
        """The earliest time (seconds after the first stamp) the schedule is at arc length ``s`` (metres)."""
        t = self.seconds
        j = int(np.searchsorted(self.s, s, side="left"))
        if j == 0:
            return 0.0
        if j >= self.s.size:
            return float(t[-1])
        if self.s[j] == s:
            return float(t[j])
        return float(t[j - 1] + (t[j] - t[j - 1]) * (s - self.s[j - 1]) / (self.s[j] - self.s[j - 1]))


@dataclass(frozen=True)
class VehicleState:
    """What the vehicle does at one time: pose, speed (m/s along the path), yaw rate (rad/s) and phase."""

    pose: Pose
    speed: float
    yaw_rate: float
    arc_length: float
    phase: str  # "idle" (no path), "waiting" (before its start stamp), "moving", "stalled", "arrived"


@dataclass(frozen=True)
class Join:
    """Where the vehicle joined a new path: arc length (metres), distance (metres) and heading difference
    (radians, wrapped) from its pose before to the path's point there."""

    arc_length: float
    distance: float
    heading_difference: float


@dataclass(frozen=True)
class _Leg:
    """The path being followed since the last anchor: at ``anchor_ns`` the vehicle's schedule clock read
    ``anchor_tau`` (seconds after the schedule's first stamp); it moves from ``move_start_ns`` on."""

    curve: Curve
    schedule: Schedule
    stamped: bool
    anchor_ns: int
    anchor_tau: float
    move_start_ns: int


def _overlap_ns(lo: int, hi: int, window: tuple[int, int] | None) -> int:
    if window is None or hi <= lo:
        return 0
    return max(0, min(hi, window[1]) - max(lo, window[0]))


class Follower:
    """The kinematic vehicle (see the module docstring): follows one path at a time by its schedule.

    Args:
        initial_pose: where it stands before any path (``None``: it takes the first path's start).
        speed: m/s (> 0) on paths without stamps.
        speed_scale: the schedule clock's rate (> 0; 0.97 = 3 % slow).
        stall_at, stall_duration: seconds (>= 0) of ROS time after the first stamp of the first path it
            follows: it stands still for ``stall_duration`` from then on, once (0 = no stall).
    """

    def __init__(self, initial_pose: Pose | None = None, speed: float = 1.0, speed_scale: float = 1.0,
                 stall_at: float = 0.0, stall_duration: float = 0.0) -> None:
        self._idle_pose = None if initial_pose is None else Pose(*(float(v) for v in initial_pose))
        self._leg: _Leg | None = None
        self._speed = speed
        self._speed_scale = speed_scale
        self._stall = (stall_at, stall_duration)
        self._first_stamp_ns: int | None = None

    # ------------------------------------------------------------------ state

    @property
    def has_pose(self) -> bool:
        """Whether the vehicle has a pose (an initial pose or a path)."""
        return self._leg is not None or self._idle_pose is not None

    @property
    def stall_window_ns(self) -> tuple[int, int] | None:
        """The stall ``[start, end)`` in ROS time (ns), once the first path fixed it; ``None`` without a stall."""
        at, duration = self._stall
        if self._first_stamp_ns is None or duration <= 0.0:
            return None
        start = self._first_stamp_ns + round(at * NS_PER_S)
        return start, start + round(duration * NS_PER_S)

    def _tau(self, leg: _Leg, now_ns: int) -> float:
        start = max(leg.anchor_ns, leg.move_start_ns)
        moving_ns = max(0, now_ns - start) - _overlap_ns(start, now_ns, self.stall_window_ns)
        return leg.anchor_tau + self._speed_scale * moving_ns / NS_PER_S

    def state_at(self, now_ns: int) -> VehicleState | None:
        """The vehicle at ROS time ``now_ns`` (not before the last call that changed it); ``None`` without a pose."""
        leg = self._leg
        if leg is None:
            if self._idle_pose is None:
                return None
            return VehicleState(self._idle_pose, 0.0, 0.0, 0.0, "idle")
        tau = self._tau(leg, now_ns)
        s = min(leg.schedule.arc_length_at_seconds(tau), leg.curve.length)
        pose, kappa = leg.curve.pose_at(s)
        window = self.stall_window_ns
        if s >= leg.curve.length:
            return VehicleState(leg.curve.end, 0.0, 0.0, s, "arrived")
        if now_ns < leg.move_start_ns:
            return VehicleState(pose, 0.0, 0.0, s, "waiting")
        if window is not None and window[0] <= now_ns < window[1]:
            return VehicleState(pose, 0.0, 0.0, s, "stalled")
        speed = self._speed_scale * leg.schedule.speed_at_seconds(tau)
        return VehicleState(pose, speed, speed * kappa, s, "moving")

    # ------------------------------------------------------------------ changes

    def follow(self, curve: Curve, pose_arc_lengths: Sequence[float], stamps_ns: Sequence[int] | None,
               now_ns: int) -> Join:
        """Replace the path at ROS time ``now_ns``: ``curve``, the arc length (metres) of each of its poses and
        their stamps (ns; ``None`` = no stamps: drive at ``speed`` from now on). Returns where it joined.

        Raises:
            InvalidInputError: the stamps are refused (see :meth:`Schedule.from_stamps`); nothing changes.
        """
        s = np.asarray(pose_arc_lengths, dtype=float)
        if s.size and s[-1] > 0.0:
            s = s * (curve.length / s[-1])
            s[-1] = curve.length  # the schedule ends exactly where the curve does (the product may miss by an ulp)
        schedule = None if stamps_ns is None else Schedule.from_stamps(s, stamps_ns)
        before = self.state_at(now_ns)
        if before is None:
            join = Join(0.0, 0.0, 0.0)
        else:
            s0 = curve.nearest(before.pose.x, before.pose.y, before.pose.theta)
            there, _ = curve.pose_at(s0)
            join = Join(s0, math.dist(before.pose[:2], there[:2]), wrap_to_pi(there.theta - before.pose.theta))
        if schedule is None:
            schedule = Schedule.at_speed(s, self._speed, join.arc_length, now_ns)
        if self._first_stamp_ns is None:
            self._first_stamp_ns = schedule.start_ns if stamps_ns is not None else now_ns
        tau = schedule.seconds_at(join.arc_length)
        move_start = max(now_ns, schedule.start_ns + round(tau * NS_PER_S))
        self._leg = _Leg(curve, schedule, stamps_ns is not None, now_ns, tau, move_start)
        return join

    def replace_curve(self, curve: Curve) -> None:
        """Follow the same schedule along another description of the same path (e.g. the analytic one)."""
        if self._leg is not None:
            leg = self._leg
            self._leg = _Leg(curve, leg.schedule, leg.stamped, leg.anchor_ns, leg.anchor_tau, leg.move_start_ns)

    def hold(self, now_ns: int) -> None:
        """Drop the path and stand where the vehicle is at ``now_ns`` (an empty Path: the plan was cleared)."""
        state = self.state_at(now_ns)
        self._leg = None
        if state is not None:
            self._idle_pose = state.pose

    def _reanchor(self, now_ns: int) -> None:
        leg = self._leg
        if leg is not None:
            self._leg = _Leg(leg.curve, leg.schedule, leg.stamped, now_ns, self._tau(leg, now_ns),
                             max(leg.move_start_ns, now_ns))

    def set_speed_scale(self, speed_scale: float, now_ns: int) -> None:
        """From ``now_ns`` on, advance at ``speed_scale`` (> 0) times the schedule."""
        self._reanchor(now_ns)
        self._speed_scale = speed_scale

    def set_stall(self, stall_at: float, stall_duration: float, now_ns: int) -> None:
        """Move the stall (seconds after the first path's first stamp); time already driven stays driven."""
        self._reanchor(now_ns)
        self._stall = (stall_at, stall_duration)

    def set_speed(self, speed: float, now_ns: int) -> None:
        """From ``now_ns`` on, drive paths without stamps at ``speed`` (m/s, > 0)."""
        self._speed = speed
        leg = self._leg
        if leg is not None and not leg.stamped:
            state = self.state_at(now_ns)
            assert state is not None
            schedule = Schedule.at_speed(leg.schedule.s, speed, state.arc_length, now_ns)
            tau = schedule.seconds_at(state.arc_length)
            self._leg = _Leg(leg.curve, schedule, False, now_ns, tau, max(leg.move_start_ns, now_ns))


__all__ = ["Curve", "Follower", "Join", "Schedule", "VehicleState", "arrival_stamps_ns", "curve_from_trajectory"]
