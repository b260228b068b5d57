"""Deterministic case generators and the fuzz oracle, shared by the tests, ``bench/fuzz.py`` and the benchmarks.

Units: positions and lengths in metres, headings in radians (CCW from +X), r_min in metres.

A fuzz case is built by :func:`build_case` from a *kind* and a vector ``u`` of numbers in ``[0, 1]`` (at least
:data:`N_UNIFORMS` of them; missing ones count as 0). Hypothesis draws ``u`` (so failing cases shrink towards
simple values) and ``bench/fuzz.py`` draws it from a seeded numpy generator: both go through the same code.

:func:`check_case` is the oracle. For an input the core must refuse (NaN, inf, r_min <= 0, length < 0, wrong
shape or type, unknown objective) it expects ``InvalidInputError``; otherwise it expects a path that passes
``test/validator.py`` exactly when ``reachable_lengths(...).contains(L)`` and ``UnreachableLengthError``
exactly when not. Anything else (another exception, ``PlanningFailure``, an invalid path) is a failure.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from validator import check_path

from ccc_planner import plan, reachable_lengths
from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.geometry import MAX_LENGTH_RATIO, MAX_OFFSET_RATIO, R_MIN_RANGE
from ccc_planner.reachability import Reachability

TWO_PI = 2.0 * math.pi
#: Uniform numbers a case is built from.
N_UNIFORMS = 12
#: Positions of random poses are drawn in a square of this side (m), centred on the origin.
BOX = 20.0
#: Relative offset of the "just inside / just outside" boundary lengths.
BOUNDARY_EPS = 1e-12

#: Length modes (see :func:`pick_length`); ``*_m``/``*_p`` are ``- / +`` ``BOUNDARY_EPS * scale``.
LENGTH_MODES: tuple[str, ...] = (
    "l_m", "l_m_m", "l_m_p", "interior", "l1_m", "l1", "l1_p", "gap", "l2_m", "l2", "l2_p",
    "below", "long", "huge", "zero", "tiny",
)
#: The modes a reachable-case generator draws from (all but the deliberately unreachable ones).
REACHABLE_MODES: tuple[str, ...] = ("l_m", "l_m_p", "interior", "l1_m", "l1", "l2", "l2_p", "long")


@dataclass(frozen=True)
class Case:
    """One planning request: ``plan(start, goal, length, r_min, objective)``.

    ``start``/``goal`` are usually ``(x m, y m, heading rad)`` tuples but bad-input cases may hold anything.
    ``kind`` and ``mode`` say how it was made; ``u`` are the uniforms it was built from (for reproduction).
    """

    start: object
    goal: object
    length: object
    r_min: object
    objective: str = "paper"
    kind: str = ""
    mode: str = ""
    u: tuple[float, ...] = ()

    def call_repr(self) -> str:
        """The exact call, ``repr`` of every float, ready to paste into a test."""
        return (f"plan({self.start!r}, {self.goal!r}, {self.length!r}, r_min={self.r_min!r}, "
                f"objective={self.objective!r})")


@dataclass
class Outcome:
    """What :func:`check_case` saw: ``status`` is ``path``, ``unreachable``, ``invalid`` or ``error``."""

    status: str
    problems: list[str] = field(default_factory=list)
    seconds: float = 0.0
    expected: str = ""

    @property
    def ok(self) -> bool:
        """True when the behaviour matched the documented contract."""
        return not self.problems


# --------------------------------------------------------------------------- small geometry (no planner code)


def advance(pose: tuple[float, float, float], curvature: float, length: float) -> tuple[float, float, float]:
    """Pose after ``length`` metres at constant signed ``curvature`` (1/m) from ``pose``."""
    x, y, th = pose
    if curvature == 0.0:
        return (x + length * math.cos(th), y + length * math.sin(th), th)
    r = 1.0 / curvature
    th2 = th + curvature * length
    return (x + r * (math.sin(th2) - math.sin(th)), y - r * (math.cos(th2) - math.cos(th)), th2)


def wrap(angle: float) -> float:
    """Angle in radians wrapped to ``[-pi, pi)``."""
    return (angle + math.pi) % TWO_PI - math.pi


def problem_scale(start: Sequence[float], goal: Sequence[float], length: float, r_min: float) -> float:
    """The scale (m) tolerances are relative to, as in ``test/validator.py``."""
    return max(1.0, math.dist(start[:2], goal[:2]), length, r_min)


# --------------------------------------------------------------------------- lengths


def pick_length(reach: Reachability, mode: str, v: float) -> float:
    """A length (m) of ``mode`` for the reachable set ``reach``; ``v`` in [0, 1] picks within the mode.

    Gap modes (``l1*``, ``gap``, ``l2*``) on a pair without a gap use ``l_m + 2 pi r_min`` as the stand-in.
    """
    r, l_m = reach.r_min, reach.l_m
    has_gap = reach.has_gap
    l1 = reach.intervals[0][1] if has_gap else l_m + TWO_PI * r
    l2 = reach.intervals[1][0] if has_gap else l_m + TWO_PI * r
    base = max(l_m, l1, l2)
    scale = max(1.0, base, r, math.dist(reach.shortest.start[:2], reach.shortest.goal[:2]))
    eps = BOUNDARY_EPS * scale
    if mode == "l_m":
        return l_m
    if mode == "l_m_m":
        return l_m - eps
    if mode == "l_m_p":
        return l_m + eps
    if mode == "interior":
        return l_m + v * (4.0 * math.pi * r + l_m)
    if mode == "l1_m":
        return l1 - eps
    if mode == "l1":
        return l1
    if mode == "l1_p":
        return l1 + eps
    if mode == "gap":
        return l1 + (0.05 + 0.9 * v) * (l2 - l1)
    if mode == "l2_m":
        return l2 - eps
    if mode == "l2":
        return l2
    if mode == "l2_p":
        return l2 + eps
    if mode == "below":
        return v * l_m
    if mode == "long":
        return l_m + TWO_PI * r + v * 20.0 * max(l_m, r)
    if mode == "huge":
        return 1e3 * scale * (1.0 + v)
    if mode == "zero":
        return 0.0
    if mode == "tiny":
        return 1e-3 * v
    raise ValueError(f"unknown length mode {mode!r}")


def _choice(seq: Sequence, v: float):
    """Element of ``seq`` picked by ``v`` in [0, 1]."""
    return seq[min(int(v * len(seq)), len(seq) - 1)]


def _pose(ux: float, uy: float, uth: float, box: float = BOX) -> tuple[float, float, float]:
    return ((ux - 0.5) * box, (uy - 0.5) * box, (2.0 * uth - 1.0) * math.pi)


def _radius(v: float) -> float:
    return 0.5 + 2.5 * v


# --------------------------------------------------------------------------- case kinds


def _random_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    return _pose(u[0], u[1], u[2]), _pose(u[3], u[4], u[5]), _radius(u[6])


def _coincident_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    start = _pose(u[0], u[1], u[2])
    n = int(round((u[3] - 0.5) * 6))
    return start, (start[0], start[1], start[2] + TWO_PI * n), _radius(u[6])


def _near_coincident_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    start = _pose(u[0], u[1], u[2])
    r = _radius(u[6])
    delta = 10.0 ** (-16.0 + 10.0 * u[3]) * max(1.0, r)
    which = _choice(("position", "heading", "both"), u[4])
    dx = delta * math.cos(TWO_PI * u[5]) if which != "heading" else 0.0
    dy = delta * math.sin(TWO_PI * u[5]) if which != "heading" else 0.0
    dth = delta * (1 if u[5] > 0.5 else -1) if which != "position" else 0.0
    return start, (start[0] + dx, start[1] + dy, start[2] + dth), r


def _on_start_circle_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Goal on the start's turning circle (left or right), heading tangent forwards or backwards."""
    start = _pose(u[0], u[1], u[2])
    r = _radius(u[6])
    sign = 1.0 if u[3] < 0.5 else -1.0
    special = (0.0, 1e-12, math.pi / 2, math.pi, 3 * math.pi / 2, TWO_PI - 1e-12, TWO_PI)
    phi = _choice(special, u[4]) if u[5] < 0.3 else TWO_PI * u[4]
    goal = advance(start, sign / r, phi * r)
    if u[7] >= 0.5:  # tangent, travelling the other way round the circle
        goal = (goal[0], goal[1], goal[2] + math.pi)
    return start, goal, r


def _straight_ahead_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Goal straight ahead with the start heading, at distances including the O3 boundary 4 r_min."""
    start = _pose(u[0], u[1], u[2])
    r = _radius(u[6])
    d = _choice((1e-12, 1e-6, 0.5 * r, 2 * r, 4 * r * (1 - 1e-12), 4 * r, 4 * r * (1 + 1e-12), 8 * r, 1e3 * r),
                u[3]) if u[4] < 0.6 else 30.0 * u[3]
    goal = advance(start, 0.0, d)
    return start, goal, r


def _centre_4r_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Left (or right) turning-circle centres exactly ``4 r_min`` (+- round-off) apart: the O4/O5 boundary."""
    start = _pose(u[0], u[1], u[2])
    r = _radius(u[6])
    sign = 1.0 if u[3] < 0.5 else -1.0
    cx, cy = start[0] - sign * r * math.sin(start[2]), start[1] + sign * r * math.cos(start[2])
    alpha = TWO_PI * u[4]
    dist = 4.0 * r * (1.0 + _choice((-1e-12, 0.0, 1e-12, -1e-9, 1e-9), u[5]))
    gx, gy = cx + dist * math.cos(alpha), cy + dist * math.sin(alpha)
    th = TWO_PI * u[7] - math.pi
    # goal on the circle of the same sign around (gx, gy): position = centre + sign r (sin th, -cos th)
    goal = (gx + sign * r * math.sin(th), gy - sign * r * math.cos(th), th)
    return start, goal, r


def _word_endpoint_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Goal at the end of a C S C or C C C path whose arcs / straight sit on the O1-O3 boundaries."""
    start = _pose(u[0], u[1], u[2])
    r = _radius(u[6])
    angles = (0.0, 1e-9, math.pi * (1 - 1e-12), math.pi, math.pi * (1 + 1e-12), TWO_PI - 1e-9)
    a1 = _choice(angles, u[3]) if u[8] < 0.7 else TWO_PI * u[3]
    a3 = _choice(angles, u[4]) if u[9] < 0.7 else TWO_PI * u[4]
    s1, s3 = (1.0 if u[5] < 0.5 else -1.0), (1.0 if u[7] < 0.5 else -1.0)
    if u[10] < 0.5:
        mid_k = 0.0
        mid_len = _choice((0.0, 1e-9, 4 * r * (1 - 1e-12), 4 * r, 2 * r, 10 * r), u[11])
    else:
        mid_k = -s1 / r
        mid_len = r * (math.pi + u[11] * math.pi)
    pose = advance(start, s1 / r, a1 * r)
    pose = advance(pose, mid_k, mid_len)
    goal = advance(pose, s3 / r, a3 * r)
    return start, goal, r


def _extreme_radius_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """r_min of 1e-3 or 1e3 m (or log-uniform between), poses in the usual box."""
    start, goal, _ = _random_pair(u)
    r = _choice((1e-3, 1e3), u[7]) if u[8] < 0.6 else 10.0 ** (-3.0 + 6.0 * u[7])
    return start, goal, r


def _heading_wrap_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Headings offset by 2 pi n, |n| <= 1000 (both poses independently)."""
    start, goal, r = _random_pair(u)
    n1, n2 = int(round((u[7] - 0.5) * 2000)), int(round((u[8] - 0.5) * 2000))
    return (start[0], start[1], start[2] + TWO_PI * n1), (goal[0], goal[1], goal[2] + TWO_PI * n2), r


def _extreme_heading_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Headings of magnitude 1e3 .. 1e15 rad (now and then 1e300), both poses independently."""
    start, goal, r = _random_pair(u)

    def far(theta: float, v: float, w: float) -> float:
        magnitude = 1e300 * v if w < 0.1 else 10.0 ** (3.0 + 12.0 * v)
        return theta + (magnitude if w < 0.55 else -magnitude)

    return (start[0], start[1], far(start[2], u[7], u[8])), (goal[0], goal[1], far(goal[2], u[11], u[10])), r


def _close_pair(u: Sequence[float]) -> tuple[tuple, tuple, float]:
    """Poses 3e-9 .. 5e-7 r_min apart (position, heading x r_min or both): the k-parametrisation is
    ill-conditioned there (d(o1, o3) ~ the gap) and l_m may be a near-full loop."""
    start = _pose(u[0], u[1], u[2])
    r = _radius(u[6])
    delta = 3e-9 * (5e-7 / 3e-9) ** u[3] * r
    which = _choice(("position", "heading", "both"), u[4])
    dx = delta * math.cos(TWO_PI * u[5]) if which != "heading" else 0.0
    dy = delta * math.sin(TWO_PI * u[5]) if which != "heading" else 0.0
    dth = delta / r * (1 if u[5] > 0.5 else -1) if which != "position" else 0.0
    return start, (start[0] + dx, start[1] + dy, start[2] + dth), r


PAIR_KINDS: dict[str, Callable[[Sequence[float]], tuple[tuple, tuple, float]]] = {
    "random": _random_pair,
    "coincident": _coincident_pair,
    "near_coincident": _near_coincident_pair,
    "on_start_circle": _on_start_circle_pair,
    "straight_ahead": _straight_ahead_pair,
    "centre_4r": _centre_4r_pair,
    "word_endpoint": _word_endpoint_pair,
    "extreme_radius": _extreme_radius_pair,
    "heading_wrap": _heading_wrap_pair,
    "extreme_heading": _extreme_heading_pair,
    "close_pair": _close_pair,
}

_NAN, _INF = float("nan"), float("inf")
#: Bad inputs: (field, value). ``field`` is one of start, goal, length, r_min, objective.
BAD_VALUES: tuple[tuple[str, object], ...] = (
    ("start.x", _NAN), ("start.y", _INF), ("start.theta", -_INF), ("start.theta", _NAN),
    ("goal.x", -_INF), ("goal.y", _NAN), ("goal.theta", _INF), ("goal.theta", _NAN),
    ("length", _NAN), ("length", _INF), ("length", -_INF), ("length", -1.0), ("length", -1e-300),
    ("r_min", _NAN), ("r_min", _INF), ("r_min", 0.0), ("r_min", -0.0), ("r_min", -1.0), ("r_min", -_INF),
    ("start", (0.0, 0.0)), ("goal", (0.0, 0.0, 0.0, 0.0)), ("start", None), ("goal", "abc"), ("start", 3.0),
    ("length", None), ("length", "long"), ("r_min", None), ("r_min", "one"), ("length", [1.0]),
    ("objective", "fastest"), ("objective", ""),
)
#: Kinds whose inputs are built by :func:`build_case` itself: bad values, lengths around and far beyond the
#: largest supported length (``MAX_LENGTH_RATIO * r_min``), Python ints within and beyond the float range.
SPECIAL_KINDS: tuple[str, ...] = ("bad_input", "huge_length", "huge_integer")
KINDS: tuple[str, ...] = (*PAIR_KINDS, *SPECIAL_KINDS)
#: The fields a huge_integer case puts an int into.
INTEGER_FIELDS = ("start.x", "start.y", "start.theta", "goal.x", "goal.y", "goal.theta", "length", "r_min")


def _huge_length(reach: Reachability, u: Sequence[float]) -> float:
    """A length (m) from 1e6 to 1e18 r_min, at the largest supported length (to 1e-12), or 1e156 m."""
    r = reach.r_min
    if u[10] < 0.2:
        return MAX_LENGTH_RATIO * r * (1.0 + _choice((-1e-12, 0.0, 1e-12), u[11]))
    if u[10] < 0.3:
        return 1e156
    return max(reach.l_m, r * 10.0 ** (6.0 + 12.0 * u[9]))


def _with_integer(values: dict, u: Sequence[float], reach: Reachability) -> tuple[str, int]:
    """Put a Python int into one field of ``values``: of 309 to 400 digits (beyond the float range, either
    sign), or one within it (a rounded coordinate or heading, a length at least l_m, r_min 1)."""
    what = _choice(INTEGER_FIELDS, u[10])
    if u[11] < 0.5:
        value = (1 if u[8] < 0.5 else -1) * 10 ** (308 + int(92 * u[9]))
    elif what == "length":
        value = math.ceil(reach.l_m) + int(10 * u[9])
    elif what == "r_min":
        value = 1
    else:
        name, attr = what.split(".")
        value = round(values[name][("x", "y", "theta").index(attr)])
    if "." in what:
        name, attr = what.split(".")
        values[name][("x", "y", "theta").index(attr)] = value
    else:
        values[what] = value
    return what, value


def build_case(kind: str, u: Sequence[float], objective: str = "paper") -> Case:
    """The case of ``kind`` built from uniforms ``u`` (each in [0, 1]).

    Calls ``reachable_lengths`` to place the length, so it can raise if that is broken; callers treat a
    raise here as a failure of the case.
    """
    u = tuple(float(x) for x in u) + (0.0,) * max(0, N_UNIFORMS - len(u))
    if kind == "bad_input":
        start, goal, r = _random_pair(u)
        reach = reachable_lengths(start, goal, r)
        length: object = pick_length(reach, "interior", u[9])
        what, value = _choice(BAD_VALUES, u[10])
        values = {"start": list(start), "goal": list(goal), "length": length, "r_min": r, "objective": objective}
        if "." in what:
            name, attr = what.split(".")
            values[name][("x", "y", "theta").index(attr)] = value
        else:
            values[what] = value
        s, g = values["start"], values["goal"]
        return Case(tuple(s) if isinstance(s, list) else s, tuple(g) if isinstance(g, list) else g,
                    values["length"], values["r_min"], values["objective"], kind, what, u)
    if kind in ("huge_length", "huge_integer"):
        start, goal, r = _random_pair(u)
        reach = reachable_lengths(start, goal, r)
        if kind == "huge_length":
            return Case(start, goal, _huge_length(reach, u), r, objective, kind, "huge", u)
        values = {"start": list(start), "goal": list(goal), "length": pick_length(reach, "interior", u[7]),
                  "r_min": r}
        what, _ = _with_integer(values, u, reach)
        return Case(tuple(values["start"]), tuple(values["goal"]), values["length"], values["r_min"], objective,
                    kind, what, u)
    start, goal, r = PAIR_KINDS[kind](u)
    reach = reachable_lengths(start, goal, r)
    mode = _choice(LENGTH_MODES, u[9])
    return Case(start, goal, pick_length(reach, mode, u[10]), r, objective, kind, mode, u)


# --------------------------------------------------------------------------- the oracle


def _is_number(v: object) -> bool:
    """A real number within the float range (ints beyond it are refused), not a bool."""
    if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, (bool, np.bool_)):
        return False
    try:
        float(v)
    except OverflowError:
        return False
    return True


def canonical_pose(pose: Sequence[float]) -> tuple[float, float, float]:
    """``pose`` as floats, a heading beyond 1e4 rad replaced by the same direction in [-pi, pi] (libm's sin and
    cos reduce their argument exactly): the validator's own sums of such a heading would lose its precision."""
    x, y, theta = (float(v) for v in pose)
    return (x, y, theta if abs(theta) <= 1e4 else math.atan2(math.sin(theta), math.cos(theta)))


def unsupported(start: Sequence[float], goal: Sequence[float], length: float, r_min: float) -> bool:
    """Whether the documented supported range refuses the problem: r_min outside ``R_MIN_RANGE``, a length or
    a start-goal distance above ``MAX_LENGTH_RATIO * r_min``, a coordinate beyond ``MAX_OFFSET_RATIO`` times
    max(1, distance, r_min)."""
    distance = math.dist(start[:2], goal[:2])
    if not R_MIN_RANGE[0] <= r_min <= R_MIN_RANGE[1] or max(length, distance) > MAX_LENGTH_RATIO * r_min:
        return True
    return max(abs(v) for v in (*start[:2], *goal[:2])) > MAX_OFFSET_RATIO * max(1.0, distance, r_min)


def _pose_ok(p: object) -> bool:
    if isinstance(p, (str, bytes)) or not hasattr(p, "__len__"):
        return False
    try:
        return len(p) == 3 and all(_is_number(v) and math.isfinite(v) for v in p)  # type: ignore[arg-type]
    except TypeError:
        return False


def expect_invalid(case: Case) -> bool:
    """Whether the documented contract says ``case`` must be refused with ``InvalidInputError``."""
    if not (_pose_ok(case.start) and _pose_ok(case.goal)):
        return True
    if not (_is_number(case.length) and math.isfinite(case.length) and case.length >= 0):  # type: ignore[arg-type]
        return True
    if not (_is_number(case.r_min) and math.isfinite(case.r_min) and case.r_min > 0):  # type: ignore[arg-type]
        return True
    if case.objective not in ("paper", "smoothest"):
        return True
    return unsupported(canonical_pose(case.start), canonical_pose(case.goal), float(case.length),  # type: ignore[arg-type]
                       float(case.r_min))  # type: ignore[arg-type]


def check_case(case: Case, planner: Callable[..., object] = plan) -> Outcome:
    """Run ``planner`` on ``case`` and compare with the contract; ``Outcome.problems`` lists violations."""
    if expect_invalid(case):
        t0 = time.perf_counter()
        try:
            planner(case.start, case.goal, case.length, case.r_min, case.objective)
        except InvalidInputError:
            return Outcome("invalid", [], time.perf_counter() - t0, "invalid")
        except Exception as exc:  # noqa: BLE001 - the point of the oracle
            return Outcome("error", [f"bad input raised {type(exc).__name__}: {exc}"], time.perf_counter() - t0,
                           "invalid")
        return Outcome("path", ["bad input was accepted (no InvalidInputError)"], time.perf_counter() - t0, "invalid")
    start, goal = tuple(map(float, case.start)), tuple(map(float, case.goal))  # type: ignore[call-overload]
    length, r_min = float(case.length), float(case.r_min)  # type: ignore[arg-type]
    try:
        reach = reachable_lengths(start, goal, r_min)
    except Exception as exc:  # noqa: BLE001
        return Outcome("error", [f"reachable_lengths raised {type(exc).__name__}: {exc}"], 0.0, "?")
    reachable = reach.contains(length)
    expected = "path" if reachable else "unreachable"
    t0 = time.perf_counter()
    try:
        traj = planner(case.start, case.goal, case.length, case.r_min, case.objective)
    except UnreachableLengthError as exc:
        dt = time.perf_counter() - t0
        if reachable:
            return Outcome("unreachable", [f"UnreachableLengthError for a reachable length: {exc}"], dt, expected)
        problems = []
        if tuple(exc.reachable) != tuple(reach.intervals):
            problems.append(f"error's reachable set {exc.reachable} != reachable_lengths {reach.intervals}")
        return Outcome("unreachable", problems, dt, expected)
    except Exception as exc:  # noqa: BLE001
        return Outcome("error", [f"raised {type(exc).__name__}: {exc}"], time.perf_counter() - t0, expected)
    dt = time.perf_counter() - t0
    if not reachable:
        return Outcome("path", [f"returned a path although {length!r} not in {reach.intervals}"], dt, expected)
    problems = check_path(traj, canonical_pose(start), canonical_pose(goal), length, r_min)
    if getattr(traj, "desired_length", length) != length:
        problems.append(f"traj.desired_length {traj.desired_length!r} != {length!r}")
    return Outcome("path", problems, dt, expected)


# --------------------------------------------------------------------------- benchmark cases


def reachable_cases(n: int, seed: int = 1, modes: Sequence[str] = REACHABLE_MODES,
                    gap_fraction: float = 0.3) -> list[Case]:
    """``n`` random reachable cases: positions in a ``BOX`` m square, r_min in [0.5, 3] m.

    Lengths cycle through ``modes`` (exactly at / just above l_m, interior, at / just inside l1, at / just above
    l2, long). Pairs with a gap in their reachable set are ~2 % of random pairs; they are over-sampled to
    ``gap_fraction`` of the cases so that the l1/l2 modes hit real gaps. Every returned case satisfies
    ``reachable_lengths(...).contains(length)``. Deterministic for a given ``seed``.
    """
    rng = np.random.default_rng(seed)
    cases: list[Case] = []
    want_gap = int(round(gap_fraction * n))
    n_gap = 0
    while len(cases) < n:
        u = rng.random(N_UNIFORMS)
        start, goal, r = _random_pair(u)
        reach = reachable_lengths(start, goal, r)
        if reach.has_gap and reach.reachability_class == "Oc":
            if n_gap >= want_gap:
                continue
        elif n - len(cases) <= want_gap - n_gap:
            continue
        mode = modes[len(cases) % len(modes)]
        length = pick_length(reach, mode, u[10])
        if not reach.contains(length):
            continue
        n_gap += reach.has_gap
        cases.append(Case(start, goal, length, r, "paper", "random", mode, tuple(u)))
    return cases


def random_pose_arrays(n: int, seed: int = 2, box: float = BOX) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(starts (n, 3), goals (n, 3), r_min (n,))``: positions in a ``box`` m square, r_min in [0.5, 3] m."""
    rng = np.random.default_rng(seed)

    def poses() -> np.ndarray:
        return np.column_stack([rng.uniform(-box / 2, box / 2, (n, 2)), rng.uniform(-math.pi, math.pi, n)])

    starts, goals = poses(), poses()
    return starts, goals, rng.uniform(0.5, 3.0, n)
