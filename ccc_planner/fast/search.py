"""The elongation search of one query on Python floats: the float twin of :mod:`ccc_planner.search` (paper
Section 6).

The vectorised search makes about 1 500 numpy calls for one query, on arrays of 1 to 60 elements, and a numpy
call has a fixed cost whatever its size, so one query there is almost all call overhead.  This module runs the
same steps for the families of one query on floats (``math``), under the same names: :func:`cut_points` (the
jumps k_a, k_b, the k where |r2| = r_min, the uniform grid), :func:`solve_families` (exact matches at the ends
of each continuous piece of l(k), sign changes subdivided and root-found by regula falsi, Anderson-Bjoerck,
the straight limit approached where l(k) is infinite, every member kept only if it is a true solution), and
:func:`best_member`, the best by the paper objective.  Both searches find the same members to round-off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from ..families import HALF_PI, SIGN_PAIRS
from ..geometry import TWO_PI, Pose
from ..tolerances import (
    BRACKET_FLOOR,
    COS_K_ZERO,
    CURVATURE_LIMIT_SLACK,
    CURVATURE_SLACK,
    HEADING_TOL_FLOOR,
    LOOP_MARGIN,
    PRECISE_FRACTION,
    ROOT_TOL_FRACTION,
    TWO_ULPS,
)
from .ccc import (
    ARC_LENGTH,
    ARC_PHI1,
    ARC_PHI3,
    Arcs,
    FamilyGeometry,
    FamilyMember,
    arcs,
    consistency_error,
    curvature_limit_parameters,
    evaluate,
    family_geometry,
    fast_tuple,
    jump_parameters,
    loop_flags,
    member_of_arcs,
)
from .objectives import member_keys

__all__ = ["best_member", "cut_points", "is_candidate", "is_well_formed", "solve_families"]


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


def _length_near(f: FamilyGeometry, iv: _Interval, offset: float) -> float:
    """Length (metres) of the member at ``offset`` from the pole of ``iv``, with its loop flags
    (``ccc.member_lengths`` with an offset)."""
    return _arcs_near(f, iv, offset)[ARC_LENGTH]


def _arcs_near(f: FamilyGeometry, iv: _Interval, offset: float) -> Arcs:
    """:func:`arcs` of the member at ``offset`` from the pole of ``iv``, with its loop flags."""
    side = iv.side
    return arcs(f, -side * math.sin(offset), side * math.cos(offset), iv.loop1, iv.loop3)


def is_candidate(f: FamilyGeometry, m: FamilyMember, target: float, r_min: float, ftol: float) -> bool:
    """Length within ``ftol`` of ``target`` (metres) and |r2| >= r_min (``search._keep_good``, but for
    :func:`is_well_formed`, which only the best candidates need)."""
    return (abs(m.length - target) <= ftol and f.exists and math.isfinite(m.length)
            and abs(m.kappa2) * r_min <= 1.0 + CURVATURE_SLACK)


def is_well_formed(f: FamilyGeometry, m: FamilyMember, ftol: float) -> bool:
    """The member's pieces really meet at its joins, to 1/10 of the length tolerance ``ftol`` (metres) and
    of the heading tolerance that implies (``search._well_formed``)."""
    position, heading = consistency_error(f, m)
    return position <= 0.1 * ftol and heading <= max(HEADING_TOL_FLOOR, 0.1 * ftol / max(f.abs_r1, f.abs_r3))


def cut_points(f: FamilyGeometry, r_min: float, fixed: list[float]) -> list[float]:
    """Sorted k (radians) cutting the family's k-circle into continuous pieces (``search.cut_points``)."""
    extra = [*jump_parameters(f), *curvature_limit_parameters(f, r_min)]
    return sorted(fixed + [k if math.isfinite(k) else -HALF_PI for k in extra])


def _intervals(f: FamilyGeometry, target: float, r_min: float, fixed: list[float]) -> list[_Interval]:
    """The continuous pieces of l(k) with |r2| >= r_min (``search.solve_families``: ``ok``; the lengths at
    the cut points, only those that end such a piece, and the loop flags of ``search._loop_flags``)."""
    pts = cut_points(f, r_min, fixed)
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
            loop1, loop3 = loop_flags(f, mid)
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


def _grid_point(f: FamilyGeometry, k: float) -> tuple[float, float, float, bool]:
    """Length (metres), first and last arc angles (radians) at a cut point k, and whether an angle is within
    ``LOOP_MARGIN`` of 0 or 2 pi (its intervals then need loop flags)."""
    ck, sk = math.cos(k), math.sin(k)
    if abs(ck) < COS_K_ZERO:  # a float k within ~10 ulps of +-pi/2 is the pole (ccc._cos_sin)
        ck, sk = 0.0, math.copysign(1.0, sk)  # |sin k| ~ 1 there: numpy's sign
    at = arcs(f, ck, sk, False, False)
    phi1, phi3 = at[ARC_PHI1], at[ARC_PHI3]
    near = phi1 < LOOP_MARGIN or phi1 > _LOOP_TOP or phi3 < LOOP_MARGIN or phi3 > _LOOP_TOP
    return at[ARC_LENGTH], phi1, phi3, near


def _approach_pole(f: FamilyGeometry, iv: _Interval, target: float, pole_at_hi: bool) -> tuple[float, float]:
    """An offset between the interval's finite end and the pole where l > target, and l - target there
    (``nan`` if none): the infinite end moved towards the pole by decades (``search._approach_pole``)."""
    width = iv.off_hi - iv.off_lo
    for exponent in range(1, 40):
        d = width * 10.0 ** (-exponent)
        off = iv.off_hi - d if pole_at_hi else iv.off_lo + d
        value = _length_near(f, iv, off) - target
        if math.isfinite(value) and value > 0:
            return off, value
    return math.nan, math.nan


# hand-written, not scipy.optimize.brentq: measurably faster here (fewer length evaluations per root), and it
# takes the one-sided lengths at the bracket ends as given, which brentq would evaluate again
def _regula_falsi(f: FamilyGeometry, iv: _Interval, a: float, b: float, fa: float, fb: float, target: float,
                  ftol: float) -> tuple[float, Arcs]:
    """The offset of a root of l - target in the sign change [a, b], and the :func:`arcs` there
    (``search.regula_falsi``: Anderson-Bjoerck, bisecting when a step leaves the bracket and every 8th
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
        fc = parts[ARC_LENGTH] - target
        if abs(fc) <= rtol or abs(b - a) <= max(TWO_ULPS * abs(c), BRACKET_FLOOR):
            break
        if (fc > 0.0) != (fb > 0.0) or fc != fc:  # the root lies between b and c
            a, fa = b, fb
        else:  # it stays in [a, c]: weight fa down (Anderson-Bjoerck)
            weight = 1.0 - fc / fb
            fa = fa * (weight if weight > 0.0 else 0.5)
        b, fb = c, fc
    return offset, parts


def _subdivide(f: FamilyGeometry, iv: _Interval, lo: float, hi: float, f_lo: float, f_hi: float, target: float,
               fractions: list[float]) -> list[tuple[float, float, float, float]]:
    """The sub-brackets of [lo, hi] cut at ``fractions`` with a sign change (``search._subdivide``)."""
    width = hi - lo
    offs = [lo, *[lo + width * t for t in fractions], hi]
    fs = [f_lo, *[_length_near(f, iv, o) - target for o in offs[1:-1]], f_hi]
    return [(offs[j], offs[j + 1], fs[j], fs[j + 1]) for j in range(len(offs) - 1)
            if _opposite(fs[j], fs[j + 1])]


def _opposite(x: float, y: float) -> bool:
    """Finite, nonzero and of opposite signs (``isfinite(x) & isfinite(y) & (sign(x) * sign(y) < 0)``)."""
    return (x < 0.0 < y or y < 0.0 < x) and -math.inf < x < math.inf and -math.inf < y < math.inf


def _family_search(f: FamilyGeometry, index: int, target: float, r_min: float, ftol: float, fixed: list[float],
                   fractions: list[float]) -> tuple[list[FamilyMember], list[FamilyMember], list[FamilyMember]]:
    """Candidate members (:func:`is_candidate`) of family ``f`` of length ``target`` (metres): exact matches
    at the low and at the high ends of the intervals, and members root-found inside (the vectorised search's
    order within one family)."""
    low: list[FamilyMember] = []
    high: list[FamilyMember] = []
    roots: list[FamilyMember] = []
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
        for a, b, fa, fb in _subdivide(f, iv, lo, hi, f_lo, f_hi, target, fractions):
            offset, parts = _regula_falsi(f, iv, a, b, fa, fb, target, ftol)
            m = member_of_arcs(f, index, iv.pole, offset, iv.loop1, iv.loop3, parts)
            if is_candidate(f, m, target, r_min, ftol):
                roots.append(m)
    return low, high, roots


def solve_families(families: Sequence[FamilyGeometry], target: float, r_min: float, ftol: float,
                   fixed: list[float], fractions: list[float]) -> list[tuple[FamilyGeometry, FamilyMember]]:
    """The candidate members (:func:`is_candidate`) of length ``target`` (metres) of ``families`` (a member's
    ``family`` is the index in this sequence), with their families, in the order of
    :func:`ccc_planner.search.solve_families`: exact matches at the low ends of the intervals, at the high ends,
    then members root-found inside.  ``fixed``: uniform cut points (radians); ``fractions``: where each sign
    change is subdivided (:func:`ccc_planner.search.fixed_cut_list`, ``interior_fraction_list``)."""
    low: list[tuple[FamilyGeometry, FamilyMember]] = []
    high: list[tuple[FamilyGeometry, FamilyMember]] = []
    roots: list[tuple[FamilyGeometry, FamilyMember]] = []
    for index, f in enumerate(families):
        for bucket, members in zip((low, high, roots), _family_search(f, index, target, r_min, ftol, fixed,
                                                                      fractions)):
            bucket += [(f, m) for m in members]
    return low + high + roots


def best_member(start: Pose, goal: Pose, target: float, r_min: float, ftol: float, fixed: list[float],
                fractions: list[float]) -> tuple[FamilyGeometry, FamilyMember] | None:
    """The best (paper objective, :func:`ccc_planner.fast.objectives.member_keys`) well-formed member of length
    ``target`` (metres) of the four families with terminal radii +-r_min, with its family, or ``None``."""
    families = [family_geometry(start, goal, r_min * s1, r_min * s3) for s1, s3 in SIGN_PAIRS]
    found = solve_families(families, target, r_min, ftol, fixed, fractions)  # ties go to the first (stable sort)
    # the first well-formed candidate in (precision, objective) order is the minimum over the well-formed ones
    precise = PRECISE_FRACTION * ftol
    ranked = sorted(found, key=lambda fm: (abs(fm[1].length - target) > precise, *member_keys(*fm), fm[1].family,
                                           fm[1].k))
    return next((fm for fm in ranked if is_well_formed(fm[0], fm[1], ftol)), None)
