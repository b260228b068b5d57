"""The elongation search of one query in Python floats (paper Sections 5 and 6, scalar).

The vectorised search (:mod:`.solver`, :mod:`.ccc`) makes about 1 500 numpy calls for one query, on arrays
of 1 to 60 elements, and a numpy call has a fixed cost whatever its size, so one query there is almost all
call overhead.  This module runs the same steps for the four families with terminal radii +-r_min of one
query on Python floats (``math``), where an operation is far cheaper (docs/benchmarks.md):

* :func:`family`: eq. (centres o1 and o3) and the Theorem on the locus of o2 (hyperbola axes), as
  :func:`ccc_planner.ccc.family_geometry`;
* :func:`_arcs`: the member at k -- closed-form normals at the changeover points, middle curvature from the
  Table of r2 expressions, arc angles and lengths -- as ``ccc._arcs``;
* :func:`_cut_points`: the jumps k_a, k_b (Lemma on jump discontinuities), the k where |r2| = r_min and the
  uniform grid, as ``solver._cut_points``;
* :func:`family_search`: exact matches at the ends of each continuous piece, sign changes subdivided and
  root-found by regula falsi (Anderson-Bjoerck), the straight limit approached where l(k) is infinite, every
  member kept only if it is a true solution -- as ``solver._solve_families``; the best by the paper objective.

The floats follow the vectorised operations one for one, so both searches find the same members; they agree
to round-off, not to the bit (numpy's arctan2, arcsin and hypot differ from libm's in the last bit).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .ccc import HALF_PI, SIGN_PAIRS, fast_tuple
from .geometry import TWO_PI, Pose, normal_gap
from .tolerances import (
    ANGLE_SNAP,
    BRACKET_FLOOR,
    CENTRE_DISTANCE_TOL,
    CHANGEOVER_TOL,
    CIRCLE_LIMIT_TOL,
    COS_K_ZERO,
    CURVATURE_LIMIT_SLACK,
    CURVATURE_SLACK,
    HEADING_TOL_FLOOR,
    KEY_DECIMALS,
    LOOP_MARGIN,
    PRECISE_FRACTION,
    ROOT_TOL_FRACTION,
    TOUCH_TOL,
    TWO_ULPS,
)

__all__ = ["CHANGEOVER_TOL", "KEY_DECIMALS", "PRECISE_FRACTION", "ROOT_TOL_FRACTION", "SIGN_PAIRS", "Family",
           "Member", "best_member", "consistency_error", "evaluate", "family", "family_search", "is_candidate",
           "is_changeover", "is_well_formed", "paper_key", "path_row"]

#: The straight-line limits k (radians), in ``ccc.POLES`` order (ties go to the first).
POLES = (-HALF_PI, HALF_PI, 1.5 * math.pi)
_PI_3 = math.pi / 3
_KEY_SCALE = 10.0**KEY_DECIMALS
_TOP = TWO_PI - ANGLE_SNAP
_atan2, _asin, _hypot = math.atan2, math.asin, math.hypot


class Family(NamedTuple):
    """One family's fixed quantities as floats: the fields of :class:`ccc_planner.ccc.FamilyGeometry`, then
    ``p1, q1`` = (cos, sin) of the turn from the direction n of o3 - o1 to the start heading's frame
    (``p1 = n . (cos alpha, sin alpha)``, ``q1 = n x (cos alpha, sin alpha)``), ``p3, q3`` the same for the
    goal heading: :func:`_arcs` works in the frame of n and needs no rotation into the plane."""

    ax: float
    ay: float
    alpha: float
    bx: float
    by: float
    beta: float
    r1: float
    r3: float
    o1x: float
    o1y: float
    o3x: float
    o3y: float
    nx: float
    ny: float
    a_bar: float
    b_bar: float
    c_bar: float
    psi: float
    cos_alpha: float
    sin_alpha: float
    cos_beta: float
    sin_beta: float
    abs_r1: float
    abs_r3: float
    sign_r1: float
    sign_r3: float
    psi_b_bar: float
    touch: float
    exists: bool
    p1: float
    q1: float
    p3: float
    q3: float


class Member(NamedTuple):
    """A member at k = pole + offset (radians) with the loop flags of its interval, evaluated: the fields of
    :class:`ccc_planner.ccc.FamilyMember` (metres, radians, 1/m)."""

    family: int
    pole: float
    offset: float
    loop1: bool
    loop3: bool
    k: float
    c1x: float
    c1y: float
    c2x: float
    c2y: float
    theta1: float
    theta2: float
    kappa2: float
    phi1: float
    phi2: float
    phi3: float
    len1: float
    len2: float
    len3: float
    length: float


def _sign(x: float) -> float:
    """numpy's sign of a float: -1.0, 0.0 or 1.0 (nan for nan)."""
    return float((x > 0.0) - (x < 0.0)) if x == x else x


def family(start: Pose, goal: Pose, r1: float, r3: float) -> Family:
    """Centres o1, o3 and hyperbola axes of the family (r1, r3) (metres): ``ccc.family_geometry`` on floats."""
    ax, ay, alpha = start
    bx, by, beta = goal
    cos_alpha, sin_alpha, cos_beta, sin_beta = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    o1x, o1y = ax - r1 * sin_alpha, ay + r1 * cos_alpha
    o3x, o3y = bx - r3 * sin_beta, by + r3 * cos_beta
    gap_x, gap_y, _ = normal_gap(float(alpha), float(beta))
    dx = (bx - ax) - r1 * gap_x - (r3 - r1) * sin_beta
    dy = (by - ay) - r1 * gap_y + (r3 - r1) * cos_beta
    dist = math.hypot(dx, dy)
    a_bar = 0.5 * abs(r3 - r1)
    c_bar = 0.5 * dist
    scale = max(abs(r1), abs(r3))
    cc_limit = abs(c_bar - a_bar) <= CIRCLE_LIMIT_TOL * max(scale, c_bar)
    exists = (dist > CENTRE_DISTANCE_TOL * max(scale, 1.0)) and (c_bar > a_bar or cc_limit)
    if cc_limit:  # the Circle-Circle limit: b_bar = 0 (not sqrt of round-off, which swings it to ~1e-8)
        c_bar, b_bar = max(c_bar, a_bar), 0.0
    else:
        b_bar = math.sqrt(max(c_bar * c_bar - a_bar * a_bar, 0.0))
    nx, ny = (dx / dist, dy / dist) if dist > 0 else (1.0, 0.0)
    psi = -_sign(r1 - r3) if r1 != r3 else -_sign(r1)
    abs_r1, abs_r3 = abs(r1), abs(r3)
    return Family(ax, ay, alpha, bx, by, beta, r1, r3, o1x, o1y, o3x, o3y, nx, ny, a_bar, b_bar, c_bar, psi,
                  cos_alpha, sin_alpha, cos_beta, sin_beta, abs_r1, abs_r3, _sign(r1), _sign(r3), psi * b_bar,
                  TOUCH_TOL * (1.0 + abs_r1 + abs_r3 + c_bar), exists,
                  nx * cos_alpha + ny * sin_alpha, ny * cos_alpha - nx * sin_alpha,
                  nx * cos_beta + ny * sin_beta, ny * cos_beta - nx * sin_beta)


def _cos_sin_offset(pole: float, offset: float) -> tuple[float, float]:
    """cos and sin of k = pole + offset, at full relative precision near the pole."""
    sign = 1.0 if math.sin(pole) > 0.0 else -1.0
    return -sign * math.sin(offset), sign * math.cos(offset)


def _arcs(f: Family, ck: float, sk: float, loop1: bool, loop3: bool) -> tuple:
    """Normals n1, n3 at c1, c2 (in the frame of o3 - o1), middle curvature, arc angles and lengths, total
    length (metres; ``inf`` where the family does not exist, the straight runs backwards or a denominator
    vanishes): ``ccc._arcs`` and ``ccc._middle_arc`` in one function (a Python call costs as much as ten
    float operations), in the frame of o3 - o1 (angles and cross products do not change under a rotation)."""
    (_, _, _, _, _, _, r1, r3, _, _, _, _, _, _, ab, _, cb, psi, _, _, _, _, abs_r1, abs_r3,
     sign_r1, sign_r3, psi_b_bar, touch, exists, p1, q1, p3, q3) = f
    abk, cbk = ab * ck, cb * ck
    den1, den3 = cb + abk, cb - abk
    pbs = psi_b_bar * sk
    try:
        n1x, n1y = psi * (ab + cbk) / den1, pbs / den1
        n3x, n3y = psi * (ab - cbk) / den3, pbs / den3
        kappa2 = ck / (r1 * ck + psi * den1)
    except ZeroDivisionError:
        nan = math.nan
        return nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, math.inf
    # terminal arc angles: the normals turned into the start's / goal's frame; unsigned, round-off near 0 or
    # 2 pi snapped to 0 (ccc._terminal_arc_angles, ccc._unsigned_from_half_turn)
    phi1 = sign_r1 * _atan2(q1 * n1y - p1 * n1x, q1 * n1x + p1 * n1y)
    if phi1 < 0.0:
        phi1 += TWO_PI
    if phi1 < ANGLE_SNAP or phi1 > _TOP:
        phi1 = TWO_PI if loop1 else 0.0
    phi3 = -sign_r3 * _atan2(q3 * n3y - p3 * n3x, q3 * n3x + p3 * n3y)
    if phi3 < 0.0:
        phi3 += TWO_PI
    if phi3 < ANGLE_SNAP or phi3 > _TOP:
        phi3 = TWO_PI if loop3 else 0.0
    # the middle arc from its chord c2 - c1 and the tangent at c1 (n1 turned by -pi/2)
    chx = 2.0 * cb + (r1 * n1x - r3 * n3x)
    chy = r1 * n1y - r3 * n3y
    chord = _hypot(chx, chy)
    dot = n1y * chx - n1x * chy
    forward = dot >= 0.0
    if chord <= touch:  # c1 = c2: no middle arc
        phi2 = len2 = 0.0
    elif kappa2 == 0.0:  # a straight; backwards it is infinitely long
        phi2, len2 = 0.0, (chord if forward else math.inf)
    else:
        cross = n1y * chy + n1x * chx
        phi2 = 2.0 * _atan2(cross if kappa2 >= 0.0 else -cross, dot)
        if phi2 < 0.0:
            phi2 += TWO_PI
        if phi2 < ANGLE_SNAP or phi2 > _TOP:
            phi2 = 0.0
        abs_kappa = abs(kappa2)
        if phi2 < _PI_3 and forward:  # short: chord * asin(x) / x, exact as kappa -> 0
            x = 0.5 * chord * abs_kappa
            if x > 1.0:
                x = 1.0
            asin_x = _asin(x) if x == x else x
            len2 = chord * (1.0 + x * x / 6.0 if x < 1e-4 else asin_x / x)
            phi2 = 2.0 * asin_x
            if phi2 < ANGLE_SNAP:
                phi2 = 0.0
        else:
            len2 = phi2 / abs_kappa if abs_kappa > 0.0 else math.inf
    len1, len3 = abs_r1 * phi1, abs_r3 * phi3
    length = len1 + len2 + len3
    if not (exists and length < math.inf):
        length = math.inf
    return n1x, n1y, n3x, n3y, kappa2, phi1, phi2, phi3, len1, len2, len3, length


def _length_near(f: Family, iv: _Interval, offset: float) -> float:
    """Length (metres) of the member at ``offset`` from the pole of ``iv``, with its loop flags
    (``ccc.member_lengths`` with an offset)."""
    return _arcs_near(f, iv, offset)[11]


def _arcs_near(f: Family, iv: _Interval, offset: float) -> tuple:
    """:func:`_arcs` of the member at ``offset`` from the pole of ``iv``, with its loop flags."""
    side = iv.side
    return _arcs(f, -side * math.sin(offset), side * math.cos(offset), iv.loop1, iv.loop3)


def evaluate(f: Family, index: int, pole: float, offset: float, loop1: bool, loop3: bool) -> Member:
    """The member at k = pole + offset (radians) with its changeover points and headings (``ccc.evaluate``)."""
    return _member(f, index, pole, offset, loop1, loop3, _arcs(f, *_cos_sin_offset(pole, offset), loop1, loop3))


def _member(f: Family, index: int, pole: float, offset: float, loop1: bool, loop3: bool, parts: tuple) -> Member:
    """:func:`evaluate` from the :func:`_arcs` of the member."""
    n1x, n1y, n3x, n3y, kappa2, phi1, phi2, phi3, len1, len2, len3, length = parts
    nx, ny = f.nx, f.ny  # the unit normals w1, w3 in the plane
    w1x, w1y = nx * n1x - ny * n1y, ny * n1x + nx * n1y
    w3x, w3y = nx * n3x - ny * n3y, ny * n3x + nx * n3y
    c1x, c1y = f.o1x - f.r1 * w1x, f.o1y - f.r1 * w1y
    c2x, c2y = f.o3x - f.r3 * w3x, f.o3y - f.r3 * w3y
    return Member(index, pole, offset, loop1, loop3, pole + offset, c1x, c1y, c2x, c2y, math.atan2(-w1x, w1y),
                  math.atan2(-w3x, w3y), kappa2, phi1, phi2, phi3, len1, len2, len3, length)


def _angle_gap(a: float, b: float) -> float:
    """|a - b| modulo 2 pi, in [0, pi] (radians)."""
    return abs((a - b + math.pi) % TWO_PI - math.pi)


def _sinc(x: float) -> float:
    """numpy's sinc: sin(pi x) / (pi x), 1 at 0."""
    if x == 0.0:
        return 1.0
    y = math.pi * x
    return math.sin(y) / y


def consistency_error(f: Family, m: Member) -> tuple[float, float]:
    """How far the arcs miss the joins they claim (metres, radians): ``ccc.consistency_error``."""
    th1 = f.alpha + f.sign_r1 * m.phi1
    kappa2 = 0.0 if m.phi2 == 0.0 else m.kappa2
    half = 0.5 * kappa2 * (m.len2 if math.isfinite(m.len2) else 0.0)
    chord = m.len2 * _sinc(half / math.pi)
    th3 = m.theta2 + f.sign_r3 * m.phi3
    position = max(
        math.hypot(f.o1x + f.r1 * math.sin(th1) - m.c1x, f.o1y - f.r1 * math.cos(th1) - m.c1y),
        math.hypot(m.c1x + chord * math.cos(m.theta1 + half) - m.c2x,
                   m.c1y + chord * math.sin(m.theta1 + half) - m.c2y),
        math.hypot(f.o3x + f.r3 * math.sin(th3) - f.bx, f.o3y - f.r3 * math.cos(th3) - f.by),
    )
    heading = max(_angle_gap(th1, m.theta1), _angle_gap(m.theta1 + 2.0 * half, m.theta2), _angle_gap(th3, f.beta))
    return position, heading


def is_candidate(f: Family, m: Member, target: float, r_min: float, ftol: float) -> bool:
    """Length within ``ftol`` of ``target`` (metres) and |r2| >= r_min (``solver._keep_good``, but for
    :func:`is_well_formed`, which only the best candidates need)."""
    return (abs(m.length - target) <= ftol and f.exists and math.isfinite(m.length)
            and abs(m.kappa2) * r_min <= 1.0 + CURVATURE_SLACK)


def is_well_formed(f: Family, m: Member, ftol: float) -> bool:
    """The member's pieces really meet at its joins, to 1/10 of the length tolerance ``ftol`` (metres) and
    of the heading tolerance that implies (``solver._well_formed``)."""
    position, heading = consistency_error(f, m)
    return position <= 0.1 * ftol and heading <= max(HEADING_TOL_FLOOR, 0.1 * ftol / max(f.abs_r1, f.abs_r3))


def _wrap_k(k: float) -> float:
    return (k + HALF_PI) % TWO_PI - HALF_PI


def _jump_parameter(f: Family, sin_theta: float, cos_theta: float, sign_a: float) -> float:
    """k_a (``sign_a`` 1, the start's heading) or k_b (-1, the goal's): ``ccc.jump_parameters``."""
    if not f.b_bar > 0.0:
        return math.nan
    ab, cb = f.a_bar, f.c_bar
    vx = f.psi * (f.nx * -sin_theta + f.ny * cos_theta)
    vy = f.psi * (-f.ny * -sin_theta + f.nx * cos_theta)
    denom = cb - ab * vx
    if denom == 0.0:
        return math.nan
    ck = sign_a * (vx * cb - ab) / denom
    sk = vy * (cb + sign_a * ab * ck) / f.b_bar
    return _wrap_k(math.atan2(sk, ck))


def _curvature_limits(f: Family, r_min: float) -> list[float]:
    """The k (radians) where |r2| = r_min (``ccc.curvature_limit_parameters``; ``nan`` where absent)."""
    m = f.r1 + f.psi * f.a_bar
    bases = []
    for sign in (1.0, -1.0):
        denom = r_min - sign * m
        ck = sign * f.psi * f.c_bar / denom if denom != 0.0 else math.nan
        bases.append(math.acos(min(max(ck, -1.0), 1.0)) if abs(ck) <= 1.0 else math.nan)
    return [_wrap_k(b) if b == b else b for b in (bases[0], bases[1], -bases[0], -bases[1])]


def _cut_points(f: Family, r_min: float, fixed: list[float]) -> list[float]:
    """Sorted k (radians) cutting the family's k-circle into continuous pieces (``solver._cut_points``)."""
    extra = [_jump_parameter(f, f.sin_alpha, f.cos_alpha, 1.0), _jump_parameter(f, f.sin_beta, f.cos_beta, -1.0),
             *_curvature_limits(f, r_min)]
    return sorted(fixed + [k if math.isfinite(k) else -HALF_PI for k in extra])


def _loop_flags(f: Family, k: float) -> tuple[bool, bool]:
    """Whether the first/last arc angles exceed pi at k (radians; ``ccc.loop_flags``)."""
    parts = _arcs(f, math.cos(k), math.sin(k), False, False)
    return parts[5] > math.pi, parts[7] > math.pi


class _Interval(NamedTuple):
    """A continuous piece of l(k): offsets of its ends from its nearest straight limit ``pole`` (radians),
    l - target there (metres), its loop flags; ``side`` = sign of sin(pole) (cos k = -side sin(offset))."""

    pole: float
    side: float
    off_lo: float
    off_hi: float
    f_lo: float
    f_hi: float
    loop1: bool
    loop3: bool


_LOOP_TOP = TWO_PI - LOOP_MARGIN
_THREE_HALF_PI = 1.5 * math.pi


def _intervals(f: Family, target: float, r_min: float, fixed: list[float]) -> list[_Interval]:
    """The continuous pieces of l(k) with |r2| >= r_min (``solver._solve_families``: ``ok``; the lengths at
    the cut points, only those that end such a piece, and the loop flags of ``solver._loop_flags``)."""
    pts = _cut_points(f, r_min, fixed)
    r1, psi, cb, ab = f.r1, f.psi, f.c_bar, f.a_bar
    limit = 1.0 + CURVATURE_LIMIT_SLACK
    at: list = [None] * len(pts)  # (length, phi1, phi3, an angle near 0 or 2 pi) at the cut points needed
    out = []
    for i, (lo, hi) in enumerate(zip(pts, pts[1:])):
        if not hi - lo > 0:
            continue
        mid = 0.5 * (lo + hi)
        ck = math.cos(mid)
        den = r1 * ck + psi * (cb + ab * ck)
        if not (den != 0.0 and abs(ck / den) * r_min <= limit):  # |r2| < r_min (middle_curvature)
            continue
        end_lo = at[i] or _grid_point(f, lo)
        end_hi = at[i + 1] = at[i + 1] or _grid_point(f, hi)
        len_lo, p1_lo, p3_lo, near_lo = end_lo
        len_hi, p1_hi, p3_hi, near_hi = end_hi
        loop1 = loop3 = False
        if near_lo or near_hi:
            loop1, loop3 = _loop_flags(f, mid)
            # one-sided limits at k_a, k_b: an angle 0 at an end of a looping interval is a full turn
            if loop1:
                len_lo += TWO_PI * f.abs_r1 if p1_lo == 0.0 else 0.0
                len_hi += TWO_PI * f.abs_r1 if p1_hi == 0.0 else 0.0
            if loop3:
                len_lo += TWO_PI * f.abs_r3 if p3_lo == 0.0 else 0.0
                len_hi += TWO_PI * f.abs_r3 if p3_hi == 0.0 else 0.0
        # the nearest straight limit (the first on a tie, as ccc.nearest_pole)
        d0, d1, d2 = abs(mid + HALF_PI), abs(mid - HALF_PI), abs(mid - _THREE_HALF_PI)
        if d1 < d0:
            pole, side = (HALF_PI, 1.0) if not d2 < d1 else (_THREE_HALF_PI, -1.0)
        else:
            pole, side = (-HALF_PI, -1.0) if not d2 < d0 else (_THREE_HALF_PI, -1.0)
        out.append(fast_tuple(_Interval, (pole, side, lo - pole, hi - pole, len_lo - target, len_hi - target,
                                          loop1, loop3)))
    return out


def _grid_point(f: Family, k: float) -> tuple[float, float, float, bool]:
    """Length (metres), first and last arc angles (radians) at a cut point k, and whether an angle is within
    ``LOOP_MARGIN`` of 0 or 2 pi (its intervals then need loop flags)."""
    ck, sk = math.cos(k), math.sin(k)
    if abs(ck) < COS_K_ZERO:  # a float k within ~10 ulps of +-pi/2 is the pole (ccc._cos_sin)
        ck, sk = 0.0, float(_sign(sk))
    parts = _arcs(f, ck, sk, False, False)
    phi1, phi3 = parts[5], parts[7]
    near = phi1 < LOOP_MARGIN or phi1 > _LOOP_TOP or phi3 < LOOP_MARGIN or phi3 > _LOOP_TOP
    return parts[11], phi1, phi3, near


def _approach_pole(f: Family, iv: _Interval, target: float, pole_at_hi: bool) -> tuple[float, float]:
    """An offset between the interval's finite end and the pole where l > target, and l - target there
    (``nan`` if none): the infinite end moved towards the pole by decades (``solver._approach_pole``)."""
    width = iv.off_hi - iv.off_lo
    for exponent in range(1, 40):
        d = width * 10.0 ** (-exponent)
        off = iv.off_hi - d if pole_at_hi else iv.off_lo + d
        value = _length_near(f, iv, off) - target
        if math.isfinite(value) and value > 0:
            return off, value
    return math.nan, math.nan


def _regula_falsi(f: Family, iv: _Interval, a: float, b: float, fa: float, fb: float, target: float,
                  ftol: float) -> tuple[float, tuple]:
    """The offset of a root of l - target in the sign change [a, b], and the :func:`_arcs` there
    (``solver._regula_falsi``: Anderson-Bjoerck, bisecting when a step leaves the bracket and every 8th
    step, in the signed square of the offset when the bracket ends at the straight limit)."""
    square = a == 0.0 or b == 0.0
    if square:
        a, b = a * abs(a), b * abs(b)
    rtol = ROOT_TOL_FRACTION * ftol
    for it in range(200):
        denom = fb - fa
        rf = (a * fb - b * fa) / denom if denom != 0 else 0.5 * (a + b)
        c = rf if (min(a, b) < rf < max(a, b)) and it % 8 != 7 else 0.5 * (a + b)
        offset = math.copysign(math.sqrt(abs(c)), c) if square else c
        parts = _arcs_near(f, iv, offset)
        fc = parts[11] - target
        if abs(fc) <= rtol or abs(b - a) <= max(TWO_ULPS * abs(c), BRACKET_FLOOR):
            break
        if (fc > 0.0) != (fb > 0.0) or fc != fc:  # the root lies between b and c
            a, fa = b, fb
        else:  # it stays in [a, c]: weight fa down (Anderson-Bjoerck)
            weight = 1.0 - fc / fb
            fa = fa * (weight if weight > 0.0 else 0.5)
        b, fb = c, fc
    return offset, parts


def _subdivided(f: Family, iv: _Interval, lo: float, hi: float, f_lo: float, f_hi: float, target: float,
                fractions: list[float]) -> list[tuple[float, float, float, float]]:
    """The sub-brackets of [lo, hi] cut at ``fractions`` with a sign change (``solver._subdivide``)."""
    width = hi - lo
    offs = [lo, *[lo + width * t for t in fractions], hi]
    fs = [f_lo, *[_length_near(f, iv, o) - target for o in offs[1:-1]], f_hi]
    return [(offs[j], offs[j + 1], fs[j], fs[j + 1]) for j in range(len(offs) - 1)
            if _opposite(fs[j], fs[j + 1])]


def _opposite(x: float, y: float) -> bool:
    """Finite, nonzero and of opposite signs (``isfinite(x) & isfinite(y) & (sign(x) * sign(y) < 0)``)."""
    return (x < 0.0 < y or y < 0.0 < x) and -math.inf < x < math.inf and -math.inf < y < math.inf


def family_search(f: Family, index: int, target: float, r_min: float, ftol: float, fixed: list[float],
                  fractions: list[float]) -> tuple[list[Member], list[Member], list[Member]]:
    """Candidate members (:func:`is_candidate`) of family ``f`` of length ``target`` (metres): exact matches
    at the low and at the high ends of the intervals, and members root-found inside (the vectorised search's
    order within one family)."""
    low: list[Member] = []
    high: list[Member] = []
    roots: list[Member] = []
    if not f.exists:
        return low, high, roots
    rtol = ROOT_TOL_FRACTION * ftol
    brackets = []
    for iv in _intervals(f, target, r_min, fixed):
        lo, hi, f_lo, f_hi = iv.off_lo, iv.off_hi, iv.f_lo, iv.f_hi
        lo_match, hi_match = abs(f_lo) <= ftol, abs(f_hi) <= ftol
        if lo_match or hi_match:
            for offset, bucket in ((lo, low),) * lo_match + ((hi, high),) * hi_match:
                m = evaluate(f, index, iv.pole, offset, iv.loop1, iv.loop3)
                if is_candidate(f, m, target, r_min, ftol):
                    bucket.append(m)
            if min(abs(f_lo), abs(f_hi)) <= rtol:
                continue  # an exact match at an end: no bracket (but a root beside an inexact match is sought)
        # a straight middle running backwards makes l infinite at the pole: approach it
        if f_hi == math.inf and f_lo < 0.0:
            hi, f_hi = _approach_pole(f, iv, target, True)
        elif f_lo == math.inf and f_hi < 0.0:
            lo, f_lo = _approach_pole(f, iv, target, False)
        if _opposite(f_lo, f_hi) and abs(f_lo) > rtol and abs(f_hi) > rtol:
            brackets.append((iv, lo, hi, f_lo, f_hi))
    for iv, lo, hi, f_lo, f_hi in brackets:
        for a, b, fa, fb in _subdivided(f, iv, lo, hi, f_lo, f_hi, target, fractions):
            offset, parts = _regula_falsi(f, iv, a, b, fa, fb, target, ftol)
            m = _member(f, index, iv.pole, offset, iv.loop1, iv.loop3, parts)
            if is_candidate(f, m, target, r_min, ftol):
                roots.append(m)
    return low, high, roots


def is_changeover(kappa_a: float, kappa_b: float) -> bool:
    """Whether curvature ``kappa_a`` -> ``kappa_b`` (1/m) is a changeover for the objectives (``CHANGEOVER_TOL``)."""
    return abs(kappa_a - kappa_b) > CHANGEOVER_TOL * max(abs(kappa_a), abs(kappa_b))


def _round_key(x: float) -> float:
    """numpy's round(x, KEY_DECIMALS): scale, round half to even, unscale."""
    return round(x * _KEY_SCALE) / _KEY_SCALE if math.isfinite(x) else x


def paper_key(f: Family, m: Member) -> tuple:
    """Paper objective of a member (``solver.member_keys``): changeovers, peak |curvature|, largest jump (1/m),
    then the family index and k (the vectorised search's tie-breaks).  Curvatures within ``CHANGEOVER_TOL``
    (relative) of each other make no changeover."""
    present = (m.len1 > 0.0, m.len2 > 0.0, m.len3 > 0.0)
    kappas = (1.0 / f.r1, 0.0 if m.phi2 == 0.0 else m.kappa2, 1.0 / f.r3)
    changeovers, jump, peak = 0, 0.0, 0.0
    for i, j, adjacent in ((0, 1, present[0] and present[1]), (1, 2, present[1] and present[2]),
                           (0, 2, present[0] and present[2] and not present[1])):
        if adjacent and is_changeover(kappas[i], kappas[j]):
            changeovers += 1
            jump = max(jump, abs(kappas[i] - kappas[j]))
    for i in range(3):
        if present[i]:
            peak = max(peak, abs(kappas[i]))
    return changeovers, _round_key(peak), _round_key(jump), m.family, m.k


def path_row(f: Family, m: Member) -> tuple:
    """The fields ``ccc.member_path`` builds a path from: family geometry, then the member."""
    return (f.ax, f.ay, f.alpha, f.bx, f.by, f.beta, f.r1, f.r3, f.o1x, f.o1y, f.o3x, f.o3y, m.k, m.c1x, m.c1y,
            m.c2x, m.c2y, m.theta1, m.theta2, m.kappa2, m.phi1, m.phi2, m.phi3, m.len1, m.len2, m.len3)


def best_member(start: Pose, goal: Pose, target: float, r_min: float, ftol: float, fixed: list[float],
                fractions: list[float]) -> tuple[Family, Member] | None:
    """The best (paper objective) member of length ``target`` (metres) of the four families with terminal
    radii +-r_min, with its family, or ``None`` if the search finds none."""
    low: list[tuple[Family, Member]] = []
    high: list[tuple[Family, Member]] = []
    roots: list[tuple[Family, Member]] = []
    for index, (s1, s3) in enumerate(SIGN_PAIRS):
        f = family(start, goal, r_min * s1, r_min * s3)
        for bucket, members in zip((low, high, roots), family_search(f, index, target, r_min, ftol, fixed,
                                                                     fractions)):
            bucket += [(f, m) for m in members]
    found = low + high + roots  # the vectorised search's order: ties go to the first (a stable sort)
    # the first well-formed candidate in (precision, objective) order is the minimum over the well-formed ones
    precise = PRECISE_FRACTION * ftol
    ranked = sorted(found, key=lambda fm: (abs(fm[1].length - target) > precise, paper_key(*fm)))
    return next((fm for fm in ranked if is_well_formed(fm[0], fm[1], ftol)), None)
