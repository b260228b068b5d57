"""Plane geometry of oriented points and circular arcs (paper, Section 2).

Conventions (Definition of the signed radius, paper Definition 2):

* A pose is ``(x, y, theta)``: metres, metres, heading in radians
  counter-clockwise from +X.
* A signed radius ``r > 0`` is a left (counter-clockwise) turn, ``r < 0`` a
  right turn; a straight segment has no radius (``None``).
* The centre of the turning circle of signed radius ``r`` at pose ``p`` is
  ``p + r * (-sin theta, cos theta)`` -- the paper's eq. (centres o1 and o3).
* Arc angles are unsigned, in ``[0, 2*pi)``; a computed angle within
  ``ANGLE_SNAP`` of ``2*pi`` is round-off and is snapped to 0.
"""

from __future__ import annotations

import fractions
import functools
import math
from typing import NamedTuple

import numpy as np

from .errors import InvalidInputError
from .tolerances import (
    ANGLE_SNAP,
    COINCIDENT_TOL,
    IDENTICAL_POSE_PREFILTER_FACTOR,
    IDENTICAL_POSE_TOL,
    READBACK_TOL,
    TWO_ULPS,
)

TWO_PI = 2.0 * math.pi


class Pose(NamedTuple):
    """An oriented point: position in metres, heading in radians (CCW from +X)."""

    x: float
    y: float
    theta: float


def wrap_to_pi(angle: float) -> float:
    """Wrap an angle (radians) to ``(-pi, pi]``."""
    wrapped = math.fmod(angle + math.pi, TWO_PI)
    if wrapped <= 0.0:
        wrapped += TWO_PI
    return wrapped - math.pi


def unsigned_angle(angle: float) -> float:
    """Reduce an angle (radians) to ``[0, 2*pi)``, snapping round-off near 2*pi to 0."""
    a = math.fmod(angle, TWO_PI)
    if a < 0.0:
        a += TWO_PI
    if a >= TWO_PI - ANGLE_SNAP or a < ANGLE_SNAP:
        return 0.0
    return a


def turning_center(pose: Pose, signed_radius: float) -> tuple[float, float]:
    """Centre (metres) of the circle of ``signed_radius`` tangent to ``pose``."""
    return (
        pose.x - signed_radius * math.sin(pose.theta),
        pose.y + signed_radius * math.cos(pose.theta),
    )


def normal_gap(alpha, beta):
    """``n(alpha) - n(beta)`` of the unit left normals ``n(t) = (-sin t, cos t)``, and ``sin h``.

    By half angles, ``(2 sin h cos(alpha + h), 2 sin h sin(alpha + h))`` with ``h`` half the turn
    from ``alpha`` to ``beta`` (radians, wrapped to [-pi/2, pi/2)): no cancellation when the
    headings nearly agree, so turning-centre differences keep their relative precision when the
    circles nearly coincide.  Floats or numpy arrays (radians in, unitless out).
    """
    if isinstance(alpha, float) and isinstance(beta, float):  # the same operations in math: ~10x faster on floats
        h = 0.5 * ((beta - alpha + math.pi) % TWO_PI) - 0.5 * math.pi  # Python's % is numpy's remainder
        sin_h, m = math.sin(h), alpha + h
        return 2.0 * sin_h * math.cos(m), 2.0 * sin_h * math.sin(m), sin_h
    h = 0.5 * np.remainder(beta - alpha + np.pi, TWO_PI) - 0.5 * np.pi
    sin_h = np.sin(h)
    m = alpha + h
    return 2.0 * sin_h * np.cos(m), 2.0 * sin_h * np.sin(m), sin_h


def heading_on_circle(center: tuple[float, float], signed_radius: float, point: tuple[float, float]) -> float:
    """Heading (radians) of motion at ``point`` on the circle ``(center, signed_radius)``.

    Inverts ``point = center + r * (sin theta, -cos theta)``.
    """
    dx = (point[0] - center[0]) / signed_radius
    dy = (point[1] - center[1]) / signed_radius
    return math.atan2(dx, -dy)


def coincident(start: Pose, goal: Pose, r_min: float) -> bool:
    """Start and goal coincide to within ``COINCIDENT_TOL`` (position in metres and r_min x heading, relative to
    max(1, 2 pi r_min)): the reachability class "coincident", set {l_m} u [2 pi r_min, inf) (Chen et al.)."""
    tol = COINCIDENT_TOL * max(1.0, TWO_PI * r_min)
    turn = abs((goal.theta - start.theta + math.pi) % TWO_PI - math.pi)
    return math.hypot(goal.x - start.x, goal.y - start.y) <= tol and turn * r_min <= tol


def coincident_np(starts: np.ndarray, goals: np.ndarray, r_mins: np.ndarray) -> np.ndarray:
    """:func:`coincident` of N pairs: ``starts``, ``goals`` (N, 3) rows (x m, y m, heading rad), ``r_mins`` (N,) m.

    Closer than that, a nearly empty Dubins word (e.g. a 1e-10 m arc fixing a 1e-10 rad heading) is round-off,
    not a path that makes lengths below a full loop reachable.
    """
    tol = COINCIDENT_TOL * np.maximum(1.0, TWO_PI * r_mins)
    dist = np.hypot(goals[:, 0] - starts[:, 0], goals[:, 1] - starts[:, 1])
    turn = np.abs(np.remainder(goals[:, 2] - starts[:, 2] + math.pi, TWO_PI) - math.pi)
    return (dist <= tol) & (turn * r_mins <= tol)


def identical_poses(start: Pose, goal: Pose, r_min: float) -> bool:
    """Start and goal the same pose to round-off (``IDENTICAL_POSE_TOL``: position relative to max(1, r_min) m,
    heading in radians): the solver builds the coincident paths directly (see ``tolerances``)."""
    scale = max(1.0, r_min)
    dth = math.remainder(goal.theta - start.theta, TWO_PI)
    return math.dist(start[:2], goal[:2]) <= IDENTICAL_POSE_TOL * scale and abs(dth) <= IDENTICAL_POSE_TOL


def identical_poses_np(starts: np.ndarray, goals: np.ndarray, r_mins: np.ndarray) -> np.ndarray:
    """Indices of the pairs (rows as in :func:`coincident_np`) that :func:`identical_poses` may accept: a vectorised
    superset, ``IDENTICAL_POSE_PREFILTER_FACTOR`` wider (the heading difference here loses up to an ulp of
    headings of 2 pi n); :func:`identical_poses` decides."""
    wide = IDENTICAL_POSE_PREFILTER_FACTOR * IDENTICAL_POSE_TOL
    near = (np.abs(goals[:, :2] - starts[:, :2]).max(axis=1) <= wide * np.maximum(1.0, r_mins))
    turn = np.abs(np.remainder(goals[:, 2] - starts[:, 2] + math.pi, TWO_PI) - math.pi)
    return np.flatnonzero(near & (turn <= wide + TWO_ULPS * np.abs(goals[:, 2] - starts[:, 2])))


#: Types refused where a number is expected: text (``"20"`` would convert) and booleans (``True`` would be 1).
_NOT_NUMBERS = (str, bytes, bytearray, bool, np.bool_)
#: Headings (radians) of larger magnitude are reduced modulo 2 pi (exactly) by :func:`as_pose`: the search takes
#: differences of headings, which lose ~|theta| * 1e-16 rad, and a heading of 2e6 rad already misses its tolerance.
MAX_UNREDUCED_HEADING = 1e4
#: The supported minimum turning radii (metres): far inside the float range, so that curvatures, their squares
#: and lengths up to ``MAX_LENGTH_RATIO * r_min`` neither overflow nor underflow.
R_MIN_RANGE = (1e-100, 1e100)
#: The longest length, and the largest start-goal distance, the planner supports, as a multiple of r_min: the
#: paths are accurate to about 1e-12 of the problem's scale up to it (and the arithmetic overflows near 1e154 m).
MAX_LENGTH_RATIO = 1e12
#: Largest |x|, |y| of a pose (metres) relative to the pair's scale max(1, |AB|, r_min): beyond it the round-off
#: of the absolute coordinates alone exceeds the 1e-9 (relative) tolerance of a path's poses.
MAX_OFFSET_RATIO = 1e7


def as_number(value: object, name: str) -> float:
    """``value`` as a float: any real number (int within the float range, float, numpy number), but not text,
    bytes or a bool.  Raises :class:`InvalidInputError` naming ``name`` otherwise."""
    if type(value) is float:
        return value
    if isinstance(value, _NOT_NUMBERS):
        raise InvalidInputError(name, value, f"must be a number, not {type(value).__name__}")
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise InvalidInputError(name, value, "is beyond the float range (about 1.8e308)") from None
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "must be a number") from None


@functools.lru_cache(maxsize=1)
def _exact_two_pi() -> fractions.Fraction:
    """2 pi to 400 decimals (Machin's formula in integers): enough to reduce any finite float exactly."""
    digits = 10**420

    def arctan_inverse(x: int) -> int:  # arctan(1 / x) * digits
        total, term, n, sign, x2 = 0, digits // x, 1, 1, x * x
        while term:
            total += sign * (term // n)
            term //= x2
            n += 2
            sign = -sign
        return total

    return fractions.Fraction(2 * (16 * arctan_inverse(5) - 4 * arctan_inverse(239)), digits)


def reduced_heading(theta: float) -> float:
    """``theta`` (radians) reduced exactly modulo 2 pi to [-pi, pi] (correctly rounded) if its magnitude exceeds
    ``MAX_UNREDUCED_HEADING``; smaller headings are returned unchanged."""
    if -MAX_UNREDUCED_HEADING <= theta <= MAX_UNREDUCED_HEADING:
        return theta
    exact, two_pi = fractions.Fraction(theta), _exact_two_pi()
    return float(exact - round(exact / two_pi) * two_pi)


def as_pose(value: object, name: str) -> Pose:
    """Validate a pose given as a 3-sequence of finite numbers (see :func:`as_number`) and return a ``Pose``,
    its heading reduced by :func:`reduced_heading`."""
    if isinstance(value, (str, bytes, bytearray)):
        raise InvalidInputError(name, value, "a pose is three numbers (x metres, y metres, heading radians)")
    try:
        x, y, theta = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "a pose is three numbers (x metres, y metres, heading radians)") from None
    if not (type(x) is float and type(y) is float and type(theta) is float):  # floats need no conversion
        x, y, theta = as_number(x, f"{name}.x"), as_number(y, f"{name}.y"), as_number(theta, f"{name}.theta")
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
        label = "x" if not math.isfinite(x) else "y" if not math.isfinite(y) else "heading"
        raise InvalidInputError(name, value, f"{label} must be finite")
    return Pose(x, y, reduced_heading(theta))


def positive_finite(value: object, name: str) -> float:
    """Validate a strictly positive finite number (e.g. r_min in metres; see :func:`as_number`)."""
    v = as_number(value, name)
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidInputError(name, value, "must be finite and > 0")
    return v


def nonnegative_finite(value: object, name: str) -> float:
    """Validate a finite number >= 0 (e.g. a desired length in metres; see :func:`as_number`)."""
    v = as_number(value, name)
    if not math.isfinite(v) or v < 0.0:
        raise InvalidInputError(name, value, "must be finite and >= 0")
    return v


def check_supported(start: Pose, goal: Pose, r_min: float, length: float = 0.0) -> None:
    """Refuse (:class:`InvalidInputError` naming the value and the supported range) a validated problem outside
    the range the planner works in: r_min outside ``R_MIN_RANGE``, a length or start-goal distance above
    ``MAX_LENGTH_RATIO * r_min``, a coordinate beyond ``MAX_OFFSET_RATIO`` times max(1, |AB|, r_min) (the
    length left out: :func:`ccc_planner.reachability.reachable_lengths` checks the pair alone, the same way)."""
    lo, hi = R_MIN_RANGE
    if not lo <= r_min <= hi:
        raise InvalidInputError("r_min", r_min, f"the supported minimum turning radii are [{lo:g}, {hi:g}] m")
    longest = MAX_LENGTH_RATIO * r_min
    if length > longest:
        raise InvalidInputError("length", length, f"the largest supported length is {MAX_LENGTH_RATIO:g} x r_min "
                                                  f"= {longest:.6g} m")
    distance = math.hypot(goal.x - start.x, goal.y - start.y)
    if distance > longest:
        raise InvalidInputError("goal", tuple(goal), f"is {distance:.6g} m from the start; the largest supported "
                                                     f"distance is {MAX_LENGTH_RATIO:g} x r_min = {longest:.6g} m")
    farthest = MAX_OFFSET_RATIO * max(1.0, distance, r_min)
    for name, pose in (("start", start), ("goal", goal)):
        if max(abs(pose.x), abs(pose.y)) > farthest:
            raise InvalidInputError(name, tuple(pose), f"a coordinate beyond {farthest:.6g} m ({MAX_OFFSET_RATIO:g} "
                                                       "x max(1, |AB|, r_min)) loses the path's precision; "
                                                       "plan in coordinates nearer the origin")


#: :func:`check_supported_rows` leaves the rows beyond this fraction of a bound of the supported range (the start-goal
#: distance and the coordinates) to :func:`check_supported`, so that the vectorised arithmetic (``np.hypot`` rounds
#: differently from ``math.hypot``) never decides a case the scalar check would decide otherwise.
SUPPORT_SCREEN = 0.5


def check_supported_rows(starts: np.ndarray, goals: np.ndarray, r_mins: np.ndarray) -> None:
    """:func:`check_supported` of every pair of validated (finite) ``(N, 3)`` poses (metres, radians) and ``(N,)``
    r_min (metres, > 0), vectorised: a screen with the bounds scaled by ``SUPPORT_SCREEN``, then the scalar check,
    in row order, of every row the screen leaves; it alone decides, and raises the first refused row's
    :class:`InvalidInputError`."""
    lo, hi = R_MIN_RANGE
    with np.errstate(over="ignore", invalid="ignore"):  # values near the float range are left to the scalar check
        distance = np.hypot(goals[:, 0] - starts[:, 0], goals[:, 1] - starts[:, 1])
        coordinates = np.maximum(np.abs(starts[:, :2]).max(axis=1), np.abs(goals[:, :2]).max(axis=1))
        clear = ((lo <= r_mins) & (r_mins <= hi) & (distance <= SUPPORT_SCREEN * MAX_LENGTH_RATIO * r_mins)
                 & (coordinates <= SUPPORT_SCREEN * MAX_OFFSET_RATIO * np.maximum(1.0, np.maximum(distance, r_mins))))
    for i in np.flatnonzero(~clear).tolist():
        check_supported(Pose(*starts[i].tolist()), Pose(*goals[i].tolist()), float(r_mins[i]))


class Segment(NamedTuple):
    """One arc or straight piece of a path (immutable; a named tuple: built several times faster than
    a frozen dataclass, and a batch builds three per path).

    Attributes:
        signed_radius: metres; > 0 left turn, < 0 right turn, ``None`` straight.
        center: circle centre (metres) or ``None`` for a straight.
        start, end: poses at the two ends.
        angle: unsigned turn angle in radians (0 for a straight; a deliberate
            full loop is exactly ``2*pi``).
        length: arc length in metres.
    """

    signed_radius: float | None
    center: tuple[float, float] | None
    start: Pose
    end: Pose
    angle: float
    length: float

    @property
    def curvature(self) -> float:
        """Signed curvature in 1/metres (0 on a straight)."""
        return 0.0 if self.signed_radius is None else 1.0 / self.signed_radius

    @property
    def letter(self) -> str:
        """``L``, ``R`` or ``S``."""
        if self.signed_radius is None:
            return "S"
        return "L" if self.signed_radius > 0 else "R"

    def pose_at(self, s: float) -> Pose:
        """Pose after travelling ``s`` metres along this segment (0 <= s <= length)."""
        x0, y0, th0 = self.start
        if self.signed_radius is None:
            return Pose(x0 + s * math.cos(th0), y0 + s * math.sin(th0), th0)
        r = self.signed_radius
        th = th0 + s / r
        cx, cy = self.center  # type: ignore[misc]
        return Pose(cx + r * math.sin(th), cy - r * math.cos(th), wrap_to_pi(th))


def arc_segment(start: Pose, signed_radius: float, angle: float) -> Segment:
    """Arc of ``signed_radius`` metres turning ``angle`` radians (unsigned) from ``start``."""
    center = turning_center(start, signed_radius)
    length = abs(signed_radius) * angle
    probe = Segment(signed_radius, center, start, start, angle, length)
    end = probe.pose_at(length)
    return Segment(signed_radius, center, start, end, angle, length)


def straight_segment(start: Pose, length: float) -> Segment:
    """Straight of ``length`` metres from ``start`` along its heading."""
    probe = Segment(None, None, start, start, 0.0, length)
    return Segment(None, None, start, probe.pose_at(length), 0.0, length)


class Trajectory(NamedTuple):
    """A planned path: at most three G1-joined segments (immutable; a named tuple, like :class:`Segment`).

    Attributes:
        word: letters of the non-empty segments, e.g. ``"LRL"``, ``"RSL"``,
            ``"LL"``, ``"L"``; ``""`` for the empty path (start = goal, length 0).
        segments: the non-empty segments in order.
        start, goal: the requested poses.
        length: total length in metres (sum of segment lengths).
        desired_length: the length that was asked for, metres.
        r_min: the minimum turning radius, metres.
        r1, r2, r3: signed radii (metres) of the CCC family member; ``r2`` is
            ``math.inf`` when the middle circle is a straight line (k = +-pi/2).
        k: the hyperbola parameter of the middle circle's centre, radians in
            ``[-pi/2, 3*pi/2)`` (``nan`` where the family is degenerate).
        changeover_points: points (metres) where curvature changes between
            consecutive segments, at most two.
    """

    word: str
    segments: tuple[Segment, ...]
    start: Pose
    goal: Pose
    length: float
    desired_length: float
    r_min: float
    r1: float
    r2: float
    r3: float
    k: float
    changeover_points: tuple[tuple[float, float], ...] = ()

    @property
    def end_pose(self) -> Pose:
        """Pose reached at the end of the last segment."""
        return self.segments[-1].end if self.segments else self.start

    @property
    def min_abs_radius(self) -> float:
        """Smallest |radius| on the path in metres (``inf`` if all straight)."""
        radii = [abs(s.signed_radius) for s in self.segments if s.signed_radius is not None]
        return min(radii) if radii else math.inf

    @property
    def max_curvature_jump(self) -> float:
        """Largest |change of curvature| (1/metres) at a join."""
        jumps = [abs(b.curvature - a.curvature) for a, b in zip(self.segments, self.segments[1:])]
        return max(jumps) if jumps else 0.0

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the ``ccc-plan path`` output format)."""
        return {
            "word": self.word,
            "length": self.length,
            "desired_length": self.desired_length,
            "r_min": self.r_min,
            "r1": self.r1,
            "r2": None if math.isinf(self.r2) else self.r2,
            "r3": self.r3,
            "k": None if math.isnan(self.k) else self.k,
            "segments": [
                {
                    "signed_radius": s.signed_radius,
                    "center": None if s.center is None else list(s.center),
                    "start": list(s.start),
                    "end": list(s.end),
                    "angle": s.angle,
                    "length": s.length,
                }
                for s in self.segments
            ],
            "changeover_points": [list(p) for p in self.changeover_points],
        }


def _optional_radius(data: dict, key: str, name: str, missing: float) -> float:
    value = data.get(key)
    return missing if value is None else as_number(value, f"{name}.{key}")


def _given_end(rebuilt: Segment, seg: dict, label: str, scale: float) -> Segment:
    """``rebuilt`` with the given end pose, centre and length (the length checked by the caller; the end and the
    centre must lie within ``READBACK_TOL`` x ``scale`` of the rebuilt ones): a printed path reads back bit for
    bit (rebuilding the end from the centre of a nearly straight arc of radius 1e8 m alone would lose 1e-8 m)."""
    end = as_pose(seg.get("end"), f"{label}.end")
    if (math.hypot(end.x - rebuilt.end.x, end.y - rebuilt.end.y) > READBACK_TOL * scale
            or abs(wrap_to_pi(end.theta - rebuilt.end.theta)) > READBACK_TOL * scale):
        raise InvalidInputError(f"{label}.end", list(end), f"is not where the segment ends ({list(rebuilt.end)})")
    center, raw = rebuilt.center, seg.get("center")
    if center is not None and raw is not None:
        if not (isinstance(raw, (list, tuple)) and len(raw) == 2):
            raise InvalidInputError(f"{label}.center", raw, "a centre is two numbers (x, y metres)")
        cx, cy = as_number(raw[0], f"{label}.center[0]"), as_number(raw[1], f"{label}.center[1]")
        if not math.hypot(cx - center[0], cy - center[1]) <= READBACK_TOL * scale:
            raise InvalidInputError(f"{label}.center", raw, f"is not the arc's centre ({list(center)})")
        center = (cx, cy)
    return rebuilt._replace(end=end, center=center, length=float(seg["length"]))


def trajectory_from_dict(data: object, name: str = "reference") -> Trajectory:
    """The :class:`Trajectory` of a :meth:`Trajectory.to_dict` dictionary (e.g. a path ``ccc-plan path`` printed,
    given back as the reference of the objective ``nearest``); :class:`InvalidInputError` naming the field if it
    is no such path.

    Each segment is checked against the one rebuilt from where the previous one ends and its signed radius
    (metres, ``None`` for a straight) and angle (radians) or length (metres): its given start, end and centre
    must lie within ``READBACK_TOL`` of the rebuilt ones, and an arc's length must be |r| x angle to that
    tolerance; the given end and centre are kept (a printed path reads back as itself) and each segment starts
    exactly where the previous one ends (G1).  ``r1``, ``r3``, ``k`` and ``r2`` (the family) are taken as given;
    ``r_min`` must be > 0.
    """
    if not isinstance(data, dict):
        raise InvalidInputError(name, data, "a path is a JSON object as ccc-plan path prints it (with segments)")
    segments = data.get("segments")
    if not isinstance(segments, list) or not 1 <= len(segments) <= 3:
        raise InvalidInputError(f"{name}.segments", segments, "a list of 1 to 3 segments")
    r_min = positive_finite(data.get("r_min"), f"{name}.r_min")
    built: list[Segment] = []
    for i, seg in enumerate(segments):
        label = f"{name}.segments[{i}]"
        if not isinstance(seg, dict):
            raise InvalidInputError(label, seg, "a segment is an object with signed_radius, start, angle, length")
        given_start = as_pose(seg.get("start"), f"{label}.start")
        length = nonnegative_finite(seg.get("length"), f"{label}.length")
        start = built[-1].end if built else given_start
        scale = max(1.0, length, sum(s.length for s in built))
        if (math.hypot(given_start.x - start.x, given_start.y - start.y) > READBACK_TOL * scale
                or abs(wrap_to_pi(given_start.theta - start.theta)) > READBACK_TOL * scale):
            raise InvalidInputError(f"{label}.start", list(given_start), f"does not start where segment {i - 1} "
                                    f"ends ({list(start)})")
        radius = seg.get("signed_radius")
        if radius is None:
            built.append(_given_end(straight_segment(start, length), seg, label, scale))
            continue
        radius = as_number(radius, f"{label}.signed_radius")
        if not math.isfinite(radius) or radius == 0.0:
            raise InvalidInputError(f"{label}.signed_radius", radius, "must be finite and non-zero (null: straight)")
        angle = nonnegative_finite(seg.get("angle"), f"{label}.angle")
        if angle > TWO_PI * (1.0 + READBACK_TOL) or abs(abs(radius) * angle - length) > READBACK_TOL * scale:
            raise InvalidInputError(f"{label}.angle", angle, f"does not match the length {length!r} m of an arc of "
                                    f"radius {radius!r} m (an angle in [0, 2 pi] with length = |r| x angle)")
        built.append(_given_end(arc_segment(start, radius, angle), seg, label, max(scale, abs(radius))))
    total = math.fsum(s.length for s in built)
    desired = data.get("desired_length")
    k = data.get("k")
    return Trajectory(
        word="".join(s.letter for s in built),
        segments=tuple(built),
        start=built[0].start,
        goal=built[-1].end,
        length=total,
        desired_length=total if desired is None else nonnegative_finite(desired, f"{name}.desired_length"),
        r_min=r_min,
        r1=_optional_radius(data, "r1", name, built[0].signed_radius or math.inf),
        r2=_optional_radius(data, "r2", name, math.inf),
        r3=_optional_radius(data, "r3", name, built[-1].signed_radius or math.inf),
        k=math.nan if k is None else as_number(k, f"{name}.k"),
        changeover_points=tuple((a.end.x, a.end.y) for a, b in zip(built, built[1:]) if a.curvature != b.curvature),
    )
