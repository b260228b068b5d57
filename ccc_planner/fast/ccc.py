"""The CCC family of one query on Python floats: the float twin of :mod:`ccc_planner.ccc` (paper Sections 4, 5).

The same operations as the vectorised module, one family and one k at a time, under the same names:

* :func:`family_geometry`: eq. (centres o1 and o3) and the Theorem on the locus of o2 (hyperbola axes);
* :func:`evaluate` (and :func:`arcs`): the member at k -- closed-form normals at the changeover points, the
  middle curvature from the Table of r2 expressions, arc angles and lengths;
* :func:`jump_parameters`: k_a, k_b (Lemma on jump discontinuities); :func:`curvature_limit_parameters`: the k
  where |r2| = r_min; :func:`loop_flags`, :func:`consistency_error`.

The floats follow the vectorised operations one for one; they agree to round-off, not to the bit (numpy's
arctan2, arcsin and hypot differ from libm's in the last bit).  ``test/test_fast_parity.py`` checks each pair.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..families import HALF_PI
from ..geometry import TWO_PI, Pose, normal_gap
from ..tolerances import ANGLE_SNAP, CENTRE_DISTANCE_TOL, CIRCLE_LIMIT_TOL, TOUCH_TOL

__all__ = ["ARC_FIELDS", "ARC_LENGTH", "ARC_PHI1", "ARC_PHI3", "Arcs", "FamilyGeometry", "FamilyMember", "arcs",
           "consistency_error", "curvature_limit_parameters", "evaluate", "family_geometry", "jump_parameters",
           "loop_flags", "member_of_arcs", "path_row"]

#: ``tuple.__new__``: a NamedTuple from a tuple without the keyword handling of its constructor.
fast_tuple = tuple.__new__
_atan2, _asin, _hypot = math.atan2, math.asin, math.hypot


_PI_3 = math.pi / 3


_TOP = TWO_PI - ANGLE_SNAP


class FamilyGeometry(NamedTuple):
    """One family's fixed quantities as floats: the fields of :class:`ccc_planner.ccc.FamilyGeometry`, then
    ``p1, q1`` = (cos, sin) of the turn from the direction n of o3 - o1 to the start heading's frame
    (``p1 = n . (cos alpha, sin alpha)``, ``q1 = n x (cos alpha, sin alpha)``), ``p3, q3`` the same for the
    goal heading: :func:`arcs` works in the frame of n and needs no rotation into the plane."""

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


class FamilyMember(NamedTuple):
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


#: The fields of the tuple :func:`arcs` returns, in order: unit normals n1, n3 at the changeover points (in the
#: frame of o3 - o1), middle curvature (1/m), arc angles (radians), arc lengths and total length (metres).
ARC_FIELDS = ("n1x", "n1y", "n3x", "n3y", "kappa2", "phi1", "phi2", "phi3", "len1", "len2", "len3", "length")
#: Where the first and last arc angles and the total length sit in that tuple.
ARC_PHI1, ARC_PHI3, ARC_LENGTH = (ARC_FIELDS.index(name) for name in ("phi1", "phi3", "length"))
#: The type :func:`arcs` returns: a plain tuple, not a NamedTuple, because a tuple subclass is allocated without
#: the tuple free list and this is the innermost call of the search (a NamedTuple made plan() measurably slower).
Arcs = tuple


def jump_parameters(f: FamilyGeometry) -> tuple[float, float]:
    """k_a (the start's heading) and k_b (the goal's), radians, ``nan`` where absent: ``ccc.jump_parameters``."""
    return (_jump_parameter(f, f.sin_alpha, f.cos_alpha, 1.0), _jump_parameter(f, f.sin_beta, f.cos_beta, -1.0))


def _sign(x: float) -> float:
    """numpy's sign of a float: -1.0, 0.0 or 1.0 (nan for nan)."""
    return float((x > 0.0) - (x < 0.0)) if x == x else x


def family_geometry(start: Pose, goal: Pose, r1: float, r3: float) -> FamilyGeometry:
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
    return FamilyGeometry(ax, ay, alpha, bx, by, beta, r1, r3, o1x, o1y, o3x, o3y, nx, ny, a_bar, b_bar, c_bar, psi,
                  cos_alpha, sin_alpha, cos_beta, sin_beta, abs_r1, abs_r3, _sign(r1), _sign(r3), psi * b_bar,
                  TOUCH_TOL * (1.0 + abs_r1 + abs_r3 + c_bar), exists,
                  nx * cos_alpha + ny * sin_alpha, ny * cos_alpha - nx * sin_alpha,
                  nx * cos_beta + ny * sin_beta, ny * cos_beta - nx * sin_beta)


def _cos_sin_offset(pole: float, offset: float) -> tuple[float, float]:
    """cos and sin of k = pole + offset, at full relative precision near the pole."""
    sign = 1.0 if math.sin(pole) > 0.0 else -1.0
    return -sign * math.sin(offset), sign * math.cos(offset)


def arcs(f: FamilyGeometry, ck: float, sk: float, loop1: bool, loop3: bool) -> Arcs:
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


def evaluate(f: FamilyGeometry, index: int, pole: float, offset: float, loop1: bool, loop3: bool) -> FamilyMember:
    """The member at k = pole + offset (radians) with its changeover points and headings (``ccc.evaluate``)."""
    return member_of_arcs(f, index, pole, offset, loop1, loop3, arcs(f, *_cos_sin_offset(pole, offset), loop1, loop3))


def member_of_arcs(f: FamilyGeometry, index: int, pole: float, offset: float, loop1: bool, loop3: bool, parts: Arcs
                   ) -> FamilyMember:
    """:func:`evaluate` from the :func:`arcs` of the member."""
    n1x, n1y, n3x, n3y, kappa2, phi1, phi2, phi3, len1, len2, len3, length = parts
    nx, ny = f.nx, f.ny  # the unit normals w1, w3 in the plane
    w1x, w1y = nx * n1x - ny * n1y, ny * n1x + nx * n1y
    w3x, w3y = nx * n3x - ny * n3y, ny * n3x + nx * n3y
    c1x, c1y = f.o1x - f.r1 * w1x, f.o1y - f.r1 * w1y
    c2x, c2y = f.o3x - f.r3 * w3x, f.o3y - f.r3 * w3y
    return FamilyMember(index, pole, offset, loop1, loop3, pole + offset, c1x, c1y, c2x, c2y, math.atan2(-w1x, w1y),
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


def consistency_error(f: FamilyGeometry, m: FamilyMember) -> tuple[float, float]:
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


def _wrap_k(k: float) -> float:
    return (k + HALF_PI) % TWO_PI - HALF_PI


def _jump_parameter(f: FamilyGeometry, sin_theta: float, cos_theta: float, sign_a: float) -> float:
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


def curvature_limit_parameters(f: FamilyGeometry, r_min: float) -> list[float]:
    """The k (radians) where |r2| = r_min (``ccc.curvature_limit_parameters``; ``nan`` where absent)."""
    m = f.r1 + f.psi * f.a_bar
    bases = []
    for sign in (1.0, -1.0):
        denom = r_min - sign * m
        ck = sign * f.psi * f.c_bar / denom if denom != 0.0 else math.nan
        bases.append(math.acos(min(max(ck, -1.0), 1.0)) if abs(ck) <= 1.0 else math.nan)
    return [_wrap_k(b) if b == b else b for b in (bases[0], bases[1], -bases[0], -bases[1])]


def loop_flags(f: FamilyGeometry, k: float) -> tuple[bool, bool]:
    """Whether the first/last arc angles exceed pi at k (radians; ``ccc.loop_flags``)."""
    at = arcs(f, math.cos(k), math.sin(k), False, False)
    return at[ARC_PHI1] > math.pi, at[ARC_PHI3] > math.pi


def path_row(f: FamilyGeometry, m: FamilyMember) -> tuple:
    """The fields ``ccc.member_path`` builds a path from: family geometry, then the member."""
    return (f.ax, f.ay, f.alpha, f.bx, f.by, f.beta, f.r1, f.r3, f.o1x, f.o1y, f.o3x, f.o3y, m.k, m.c1x, m.c1y,
            m.c2x, m.c2y, m.theta1, m.theta2, m.kappa2, m.phi1, m.phi2, m.phi3, m.len1, m.len2, m.len3)
