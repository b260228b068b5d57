"""Root-finding l(k) = L over many CCC families at once (paper Section 6, vectorised).

The Theorems on CCC elongation (on the set O and on O^c) make every length of the reachable set the length of
a member of a family with terminal radii r1, r3.  Each family's length l(k) is searched numerically:

1. :func:`cut_points`: k in [-pi/2, 3pi/2) is cut wherever l(k) may be discontinuous or its curvature bound
   may change -- the straight limits k = +-pi/2 (Corollary: a straight middle), the jumps k_a, k_b (Lemma on
   jump discontinuities), the k where |r2| = r_min -- plus a uniform grid;
2. :func:`solve_families`: on each piece where |r2| >= r_min, l(k) is continuous: exact matches at its ends
   (which include the Dubins paths and the full-loop limits at the jumps) are kept, and l(k) = L is
   root-found between sign changes (regula falsi, Anderson-Bjoerck), every member kept only if it is a true
   solution (length, curvature bound, joins).

The float twin of one query is :mod:`ccc_planner.fast.search` (the same steps on Python floats); the steps of
2. before the check of the members found have a native twin (:func:`native_family_candidates`, the same floats in
C), which :func:`solve_families` runs where it is built.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from . import native
from .ccc import (
    NATIVE_CONSTANTS,
    NATIVE_FIELDS,
    FamilyGeometry,
    FamilyMember,
    MemberArcs,
    completed_member,
    consistency_error,
    curvature_limit_parameters,
    evaluate,
    jump_parameters,
    loop_flags,
    member_arcs,
    member_lengths,
    middle_curvature,
    nearest_pole,
)
from .families import HALF_PI
from .geometry import TWO_PI
from .tolerances import (
    BRACKET_FLOOR,
    CURVATURE_LIMIT_SLACK,
    CURVATURE_SLACK,
    HEADING_TOL_FLOOR,
    LOOP_MARGIN,
    ROOT_TOL_FRACTION,
    TWO_ULPS,
)

__all__ = ["FINE_GRID_POINTS", "GRID_POINTS", "SUBDIVISIONS", "Solutions", "cut_points", "fixed_cut_list",
           "fixed_cut_points", "interior_fraction_list", "interior_fractions", "native_family_candidates",
           "regula_falsi", "solve_families"]


#: Uniform cut points of the first search.  The other cut points (k_a, k_b, |r2| = r_min, the straight
#: limits) already split l(k) into pieces without hidden root pairs in practice: over 3 000 random cases 8,
#: 16, 24, 32 and 48 points find the same best member (bench/fuzz checks the rest); a query the first
#: search cannot serve is searched again on ``FINE_GRID_POINTS`` with points towards the straight limits.
GRID_POINTS = 8


FINE_GRID_POINTS = 768


#: Lanes of the root-finding up to which the exact matches at interval ends ride along in it (solved from the
#: start) instead of being evaluated on their own: below, a numpy call costs more than its elements (the members
#: are the same either way).
RIDE_ALONG_LANES = 1024


#: Sub-brackets each sign change of l(k) - L is cut into before root-finding (hidden root pairs).
SUBDIVISIONS = 4


def _near_pole_points(g: FamilyGeometry, r_min: np.ndarray) -> np.ndarray:
    """k (F, 192) approaching each straight-line limit where |r2| - |r1| ~ c_bar / |cos k| passes
    geometric multiples of r_min: resolves members within ~c_bar / r_min of a pole (tiny d(o1, o3))."""
    multiples = np.geomspace(1e-6, 1e6, 48)
    offset = np.arcsin(np.clip(g.c_bar[:, None] / (r_min[:, None] * multiples), 0.0, 1.0))
    poles = (-HALF_PI, HALF_PI, HALF_PI, 1.5 * math.pi)
    sides = (1.0, -1.0, 1.0, -1.0)
    return np.concatenate([p + side * offset for p, side in zip(poles, sides)], axis=1)


def cut_points(g: FamilyGeometry, r_min: np.ndarray, grid: int, near_poles: bool = False) -> np.ndarray:
    """Sorted k (F, P) cutting each family's k-circle into continuous pieces."""
    n = g.r1.shape[0]
    k_a, k_b = jump_parameters(g)
    parts = [k_a[:, None], k_b[:, None], curvature_limit_parameters(g, r_min)]
    if near_poles:
        parts.append(_near_pole_points(g, r_min))
    extra = np.concatenate(parts, axis=1)
    extra = np.where(np.isfinite(extra), extra, -HALF_PI)
    fixed = fixed_cut_points(grid)
    pts = np.concatenate([np.broadcast_to(fixed, (n, fixed.size)), extra], axis=1)
    return np.sort(pts, axis=1)


@functools.lru_cache(maxsize=8)
def fixed_cut_points(grid: int) -> np.ndarray:
    """The ``grid`` uniform cut points in [-pi/2, 3pi/2) and the straight limits (radians), read-only."""
    straight_k = np.array([-HALF_PI, HALF_PI, 1.5 * math.pi])
    base = np.linspace(-HALF_PI, 1.5 * math.pi, grid + 1)
    base = base[~np.isin(base, straight_k)]  # the straight limits once (no duplicates)
    points = np.concatenate([base, straight_k])
    points.setflags(write=False)
    return points


@functools.lru_cache(maxsize=8)
def fixed_cut_list(grid: int) -> list[float]:
    return fixed_cut_points(grid).tolist()


@functools.lru_cache(maxsize=4)
def interior_fractions(parts: int) -> np.ndarray:
    """1/parts, 2/parts, ... (parts - 1)/parts, read-only."""
    t = np.linspace(0.0, 1.0, parts + 1)[1:-1]
    t.setflags(write=False)
    return t


@functools.lru_cache(maxsize=4)
def interior_fraction_list(parts: int) -> list[float]:
    return interior_fractions(parts).tolist()


def _valid(m: FamilyMember, g: FamilyGeometry, r_min: np.ndarray, slack: float) -> np.ndarray:
    return g.exists & np.isfinite(m.length) & (np.abs(m.kappa2) * r_min <= 1.0 + slack)


def _well_formed(m: FamilyMember, g: FamilyGeometry, ftol: np.ndarray) -> np.ndarray:
    """The member's pieces really meet at its joins: to 1/10 of the length tolerance (metres)
    and of the heading tolerance that implies on the terminal circles (radians)."""
    position, heading = consistency_error(g, m)
    radius = np.maximum(g.abs_r1, g.abs_r3)
    return (position <= 0.1 * ftol) & (heading <= np.maximum(HEADING_TOL_FLOOR, 0.1 * ftol / radius))


def _approach_pole(g: FamilyGeometry, pole, off_lo, off_hi, loop1, loop3, target, pole_at_hi):
    """Offsets from the pole where l > target, moving the infinite end towards the pole (each step only for the
    brackets still searching)."""
    width = off_hi - off_lo
    best = np.full(off_lo.shape, np.nan)
    f_best = np.full(off_lo.shape, np.nan)
    todo = None  # the brackets still searching (None: all of them)
    for exponent in range(1, 40):
        if todo is None:
            d = width * 10.0 ** (-exponent)
            off = np.where(pole_at_hi, off_hi - d, off_lo + d)
            f = member_lengths(g, pole, loop1, loop3, off)[0] - target
            take = np.isfinite(f) & (f > 0)
            best, f_best = np.where(take, off, best), np.where(take, f, f_best)
            todo = np.flatnonzero(~take)
        else:
            d = width[todo] * 10.0 ** (-exponent)
            off = np.where(pole_at_hi[todo], off_hi[todo] - d, off_lo[todo] + d)
            f = member_lengths(g.take(todo), pole[todo], loop1[todo], loop3[todo], off)[0] - target[todo]
            take = np.isfinite(f) & (f > 0)
            best[todo[take]], f_best[todo[take]] = off[take], f[take]
            todo = todo[~take]
        if todo.size == 0:
            break
    return best, f_best


# hand-written, not scipy.optimize.elementwise.find_root: measurably faster here, and it takes the one-sided
# lengths at the bracket ends (loop flags at k_a, k_b) as given, which find_root would evaluate again
def regula_falsi(g: FamilyGeometry, pole, a, b, fa, fb, loop1, loop3, target, ftol, solved: int = 0
                 ) -> tuple[np.ndarray, FamilyMember]:
    """Vectorised regula falsi with the Anderson-Bjoerck weighting on offsets from ``pole``, bisecting
    when a secant step leaves the bracket and every 8th step.

    Returns the offsets and the members evaluated there (the last evaluation is at the returned offsets).
    The first ``solved`` lanes are solved already (``a = b``: their offsets): they are only evaluated.

    A bracket that ends at the straight-line limit (offset 0) is searched in the signed square of the
    offset: the straight is a stationary point of l (l ~ l0 + c offset^2 there), where a secant in the
    offset itself creeps along the flat side (up to 13 steps instead of 3-4).

    Its native twin, lane by lane, is part of :func:`native_family_candidates`.
    """
    square = (a == 0.0) | (b == 0.0)
    square[:solved] = False
    a, b = np.where(square, a * np.abs(a), a), np.where(square, b * np.abs(b), b)
    any_square = bool(square.any())
    c = 0.5 * (a + b)
    done = np.zeros(a.shape, dtype=bool)
    done[:solved] = True
    root_tol = ROOT_TOL_FRACTION * ftol
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a non-finite secant step: bisection
        for it in range(200):
            denom = fb - fa
            nonzero = denom != 0
            half = 0.5 * (a + b)
            rf = np.where(nonzero, (a * fb - b * fa) / np.where(nonzero, denom, 1.0), half)
            if it % 8 == 7:  # a bisection step
                step = half
            else:
                step = np.where((rf > np.minimum(a, b)) & (rf < np.maximum(a, b)), rf, half)
            c = np.where(done, c, step)
            offset = np.where(square, np.copysign(np.sqrt(np.abs(c)), c), c) if any_square else c
            k, arcs = member_arcs(g, pole, loop1, loop3, offset)  # the members are completed from the last arcs
            fc = arcs.length - target
            collapsed = np.abs(b - a) <= np.maximum(TWO_ULPS * np.abs(c), BRACKET_FLOOR)
            done = done | (np.abs(fc) <= root_tol) | collapsed
            if done.all():
                break
            # the root lies between b and c: a <- b; else it stays in [a, c]: weight fa down (Anderson-Bjoerck)
            cross = np.sign(fc) != np.sign(fb)
            weight = 1.0 - fc / fb
            weight = np.where(weight > 0.0, weight, 0.5)
            live = ~done
            a, fa = np.where(live & cross, b, a), np.where(live, np.where(cross, fb, fa * weight), fa)
            b, fb = np.where(live, c, b), np.where(live, fc, fb)
    return offset, completed_member(g, k, arcs)


def _end_lengths(length, phi1, phi3, g: FamilyGeometry, loop1: np.ndarray, loop3: np.ndarray) -> np.ndarray:
    """Lengths (metres) at interval ends with the interval's loop flags (one-sided limits at k_a, k_b)."""
    extra1 = np.where(loop1 & (phi1 == 0.0), TWO_PI * g.abs_r1, 0.0)
    extra3 = np.where(loop3 & (phi3 == 0.0), TWO_PI * g.abs_r3, 0.0)
    return length + extra1 + extra3


def _loop_flags(g: FamilyGeometry, mid: np.ndarray, phi1: np.ndarray, phi3: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per interval (F, P - 1): is the first/last arc a near-full loop (angle > pi at the midpoint)?

    The flags only matter where an angle is 0: at the jump k_a / k_b, which is a cut point, so at an
    interval end.  ``phi1``, ``phi3`` are the angles at the (F, P) cut points; midpoints are evaluated
    only in the intervals with an end angle within ``LOOP_MARGIN`` of 0 or 2 pi.
    """
    def near_zero(phi):
        edge = (phi < LOOP_MARGIN) | (phi > TWO_PI - LOOP_MARGIN)
        return edge[:, :-1] | edge[:, 1:]

    loop1, loop3 = np.zeros(mid.shape, dtype=bool), np.zeros(mid.shape, dtype=bool)
    idx = np.nonzero(near_zero(phi1) | near_zero(phi3))
    if idx[0].size:
        loop1[idx], loop3[idx] = loop_flags(_take2(g, idx), mid[idx])
    return loop1, loop3


def _subdivide(g: FamilyGeometry, pole, lo, hi, f_lo, f_hi, loop1, loop3, target, parts: int = SUBDIVISIONS):
    """Split brackets (offsets from ``pole``) into ``parts``; keep every sub-bracket with a sign change."""
    off = lo[:, None] + (hi - lo)[:, None] * interior_fractions(parts)
    f = member_lengths(g.expanded(), pole[:, None], loop1[:, None], loop3[:, None], off)[0] - target[:, None]
    offs = np.concatenate([lo[:, None], off, hi[:, None]], axis=1)
    fs = np.concatenate([f_lo[:, None], f, f_hi[:, None]], axis=1)
    change = np.isfinite(fs[:, :-1]) & np.isfinite(fs[:, 1:]) & (np.sign(fs[:, :-1]) * np.sign(fs[:, 1:]) < 0)
    row, col = np.nonzero(change)
    return row, offs[row, col], offs[row, col + 1], fs[row, col], fs[row, col + 1]


class Solutions(NamedTuple):
    """Members found by :func:`solve_families`: family index, k = pole + offset (radians), loop flags."""

    family: np.ndarray
    pole: np.ndarray
    offset: np.ndarray
    loop1: np.ndarray
    loop3: np.ndarray


def solve_families(g: FamilyGeometry, target: np.ndarray, r_min: np.ndarray, ftol: np.ndarray,
                    grid: int = GRID_POINTS, near_poles: bool = False) -> tuple[Solutions, FamilyMember]:
    """All members of families ``g`` (1-D, F of them) with length ``target`` (metres), and those members
    evaluated (the very values ``evaluate(g.take(s.family), s.pole, s.loop1, s.loop3, s.offset)`` gives).

    ``target``, ``r_min``, ``ftol`` broadcast against the F families.  ``grid``
    uniform cut points, plus with ``near_poles`` geometric ones towards k = +-pi/2.
    """
    target, r_min, ftol = (_broadcast_float(v, g.r1.shape) for v in (target, r_min, ftol))
    pts = cut_points(g, r_min, grid, near_poles)
    candidates = native_family_candidates(g, pts, target, r_min, ftol)
    if candidates is not None:
        return _kept(g, target, r_min, ftol, *candidates)
    lo, hi = pts[:, :-1], pts[:, 1:]
    gg = g.expanded()
    tgt, rm, tol = target[:, None], r_min[:, None], ftol[:, None]
    mid = 0.5 * (lo + hi)
    ok = (hi - lo > 0) & (middle_curvature(gg, mid) * rm <= 1.0 + CURVATURE_LIMIT_SLACK)
    pole = nearest_pole(mid)
    off_lo, off_hi = lo - pole, hi - pole  # exactly 0 at a straight-line limit
    length, phi1, phi3 = member_lengths(gg, pts)
    loop1, loop3 = _loop_flags(gg, mid, phi1, phi3)
    f_lo = _end_lengths(length[:, :-1], phi1[:, :-1], phi3[:, :-1], gg, loop1, loop3) - tgt
    f_hi = _end_lengths(length[:, 1:], phi1[:, 1:], phi3[:, 1:], gg, loop1, loop3) - tgt
    # exact matches at interval ends, one evaluation for both ends: every low end, then every high end
    end, row, col = np.nonzero(np.stack([np.abs(f_lo) <= tol, np.abs(f_hi) <= tol]) & ok)
    # candidates (geometry, family, pole, offset, loop flags, target, r_min, ftol, members), checked together
    candidates = []
    if row.size:
        sub, pe, oe, l1e, l3e = (_take2(gg, (row,)), pole[row, col], np.stack([off_lo, off_hi])[end, row, col],
                                 loop1[row, col], loop3[row, col])
        candidates.append((sub, row, pe, oe, l1e, l3e, target[row], r_min[row], ftol[row], None))  # evaluated below
    # poles: a straight middle running backwards makes l infinite at k = +-pi/2
    pole_hi = ok & np.isinf(f_hi) & np.isfinite(f_lo) & (f_lo < 0)
    pole_lo = ok & np.isinf(f_lo) & np.isfinite(f_hi) & (f_hi < 0)
    if (pole_hi | pole_lo).any():
        off_lo, off_hi, f_lo, f_hi = off_lo.copy(), off_hi.copy(), f_lo.copy(), f_hi.copy()
        idx = np.nonzero(pole_hi | pole_lo)
        new_off, new_f = _approach_pole(_take2(gg, idx), pole[idx], off_lo[idx], off_hi[idx], loop1[idx],
                                        loop3[idx], tgt[idx[0], 0], pole_hi[idx])
        at_hi = pole_hi[idx]
        off_hi[idx], f_hi[idx] = np.where(at_hi, new_off, off_hi[idx]), np.where(at_hi, new_f, f_hi[idx])
        off_lo[idx], f_lo[idx] = np.where(at_hi, off_lo[idx], new_off), np.where(at_hi, f_lo[idx], new_f)
    bracket = ok & np.isfinite(f_lo) & np.isfinite(f_hi) & (np.sign(f_lo) * np.sign(f_hi) < 0)
    bracket &= (np.abs(f_lo) > ROOT_TOL_FRACTION * tol) & (np.abs(f_hi) > ROOT_TOL_FRACTION * tol)
    if bracket.any():
        idx = np.nonzero(bracket)
        sub, pb, l1b, l3b, tb = _take2(gg, idx), pole[idx], loop1[idx], loop3[idx], tgt[idx[0], 0]
        row, a, b, fa, fb = _subdivide(sub, pb, off_lo[idx], off_hi[idx], f_lo[idx], f_hi[idx], l1b, l3b, tb)
        sub, fam = sub.take(row), idx[0][row]
        rf = [sub, fam, pb[row], a, b, fa, fb, l1b[row], l3b[row], tb[row], r_min[fam], ftol[fam], tol[idx[0], 0][row]]
        solved = 0
        if candidates and row.size + candidates[0][1].size <= RIDE_ALONG_LANES:
            # the end matches ride along in the root-finding, solved from the start: one evaluation fewer
            se, fe, pe, oe, l1e, l3e, te, re, tole, _ = candidates.pop()
            solved, zero = fe.size, np.zeros(fe.size)
            ends = [se, fe, pe, oe, oe, zero, zero, l1e, l3e, te, re, tole, tole]
            rf = [FamilyGeometry.concatenate([se, sub])] + [np.concatenate([e, r]) for e, r in zip(ends[1:], rf[1:])]
        sub, fam, pb_row, a, b, fa, fb, l1_row, l3_row, tb_row, r_row, ftol_row, tol_row = rf
        off, m = regula_falsi(sub, pb_row, a, b, fa, fb, l1_row, l3_row, tb_row, tol_row, solved)
        candidates.append((sub, fam, pb_row, off, l1_row, l3_row, tb_row, r_row, ftol_row, m))
    if len(candidates) > 1:  # the end matches did not ride along
        sub, fe, pe, oe, l1e, l3e = candidates[0][:6]
        candidates[0] = candidates[0][:9] + (evaluate(sub, pe, l1e, l3e, oe),)
    found = None
    if len(candidates) == 1:
        found = _keep_good(*candidates[0])
    elif candidates:  # one check of both: the same members, in the same order, as checking each
        geometry = FamilyGeometry.concatenate([c[0] for c in candidates])
        columns = [np.concatenate([c[i] for c in candidates]) for i in range(1, 9)]
        members = FamilyMember(*(np.concatenate([_full(getattr(c[9], f), c[1].shape) for c in candidates])
                                 for f in FamilyMember.__dataclass_fields__))
        found = _keep_good(geometry, *columns, members)
    return _nothing(g) if found is None else found


def _nothing(g: FamilyGeometry) -> tuple[Solutions, FamilyMember]:
    """No solution, and no member (the empty arrays of :func:`solve_families`)."""
    empty = Solutions(*(np.empty(0, dtype=d) for d in (int, float, float, bool, bool)))
    return empty, evaluate(g.take(empty.family), empty.pole, empty.loop1, empty.loop3, empty.offset)


def native_family_candidates(g: FamilyGeometry, pts: np.ndarray, target: np.ndarray, r_min: np.ndarray,
                             ftol: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """The candidate members of :func:`solve_families` from the cut points ``pts`` (F, P) (radians) by the native
    kernel (:mod:`ccc_planner.native`: each family's intervals, exact end matches, poles approached, brackets
    subdivided and root-found, the very steps and floats of the numpy code below): family index, straight limit,
    offset (radians), loop flags and their :class:`ccc_planner.ccc.MemberArcs`, in the order of the numpy code
    (every low-end match, every high-end match, then the roots); ``None`` where the kernel is not built.
    ``target``, ``r_min``, ``ftol``: (F,) metres."""
    kernels = native.kernels
    if kernels is None:
        return None
    stacked, exists = g.native_columns()
    family, pole, offset, loop1, loop3, arcs = kernels.family_candidates(
        stacked, NATIVE_FIELDS, exists, np.ascontiguousarray(pts, dtype=float), *(
            np.ascontiguousarray(v, dtype=float) for v in (target, r_min, ftol)),
        interior_fractions(SUBDIVISIONS), NATIVE_CONSTANTS)
    columns = np.ascontiguousarray(np.frombuffer(arcs, dtype=float).reshape(-1, len(MemberArcs._fields)).T)
    return (np.frombuffer(family, dtype=np.intp), np.frombuffer(pole, dtype=float),
            np.frombuffer(offset, dtype=float), np.frombuffer(loop1, dtype=bool), np.frombuffer(loop3, dtype=bool),
            MemberArcs(*columns))


def _kept(g: FamilyGeometry, target, r_min, ftol, family, pole, offset, loop1, loop3, arcs: MemberArcs
          ) -> tuple[Solutions, FamilyMember]:
    """:func:`solve_families`' result from its candidate members (:func:`native_family_candidates`)."""
    sub = g.take(family)
    found = _keep_good(sub, family, pole, offset, loop1, loop3, target[family], r_min[family], ftol[family],
                       completed_member(sub, pole + offset, arcs))
    return _nothing(g) if found is None else found


def _at_mask(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``values`` (broadcast to the shape of ``mask`` if need be) where ``mask``."""
    values = np.asarray(values)
    return values[mask] if values.shape == mask.shape else np.broadcast_to(values, mask.shape)[mask]


def _full(values: np.ndarray, shape: tuple) -> np.ndarray:
    """``values`` broadcast to ``shape`` (itself when it has that shape)."""
    return values if np.shape(values) == shape else np.broadcast_to(values, shape)


def _broadcast_float(value, shape: tuple) -> np.ndarray:
    """``value`` as a float array of ``shape`` (itself when it is one already)."""
    value = np.asarray(value, dtype=float)
    return value if value.shape == shape else np.broadcast_to(value, shape)


def _keep_good(sub: FamilyGeometry, fam, pole, off, loop1, loop3, target, r_min, ftol, m: FamilyMember | None = None
               ) -> tuple[Solutions, FamilyMember] | None:
    """The candidate members (1-D: families ``sub``, indices ``fam``, k = ``pole + off``) that are true
    solutions: length within ``ftol`` of ``target`` (metres), |r2| >= ``r_min``, well formed (``None`` if
    there are none), with their evaluated members (``m``: the candidates evaluated already, if so)."""
    if m is None:
        m = evaluate(sub, pole, loop1, loop3, off)
    good = (np.abs(m.length - target) <= ftol) & _valid(m, sub, r_min, CURVATURE_SLACK) & _well_formed(m, sub, ftol)
    if not good.any():
        return None
    m = FamilyMember(*(_at_mask(getattr(m, f), good) for f in m.__dataclass_fields__))
    return Solutions(fam[good], pole[good], off[good], loop1[good], loop3[good]), m


def _take2(g: FamilyGeometry, idx) -> FamilyGeometry:
    """Fields of an expanded geometry at 2-D index ``idx`` (row indices only matter)."""
    return g.take((idx[0], 0))
