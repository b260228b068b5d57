"""The elongation solver: a CCC path of exactly the desired length (paper Section 6).

The paper proves (Theorems on CCC elongation, on the set O and on O^c) that
every length in the reachable set of Chen et al. is the length of some member
of the four families with terminal radii r1, r3 in {+r_min, -r_min}, switching
terminal circle at the jump discontinuities k_a, k_b.  Rather than follow the
case-by-case strategies, this module searches those families numerically:

1. cut k in [-pi/2, 3pi/2) at every point where a family's length l(k) may be
   discontinuous or its curvature bound may change -- k = +-pi/2 (straight
   middle), k_a and k_b (Lemma on jump discontinuities) and the k where
   |r2| = r_min -- plus a uniform grid;
2. on each piece where |r2| >= r_min, l(k) is continuous: keep exact matches
   at its ends (which include the Dubins paths and the full-loop limits at the
   jumps) and root-find l(k) = L between sign changes (vectorised regula falsi, Anderson-Bjoerck);
3. rank the valid paths by the objective.

One query (:func:`plan`) runs steps 1-3 on Python floats (:mod:`.scalar`: the
same operations without numpy's per-call cost);
many (:func:`choose_paths`, :func:`ccc_planner.batch.plan_batch`) run them
vectorised.  Both find the same paths to round-off; only a knife-edge input,
where the vectorised answer itself changes when the input moves by one ulp,
can get a different (equally valid) member.  Where the first search finds
nothing, both go on vectorised: a fine grid, then terminal radii above r_min.

``paper``: terminal radii +-r_min; fewest changeovers, then lowest peak
curvature, then smallest curvature jump.  ``smoothest``: the largest smallest
radius on the path (lowest peak lateral acceleration), tie-break smallest
curvature jump: the largest rho >= r_min whose reachable set (Theorem on
maximal reachable lengths, for minimum radius rho) still holds the length
(:func:`largest_radius`), and the path of that length with all radii >= rho.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple, cast

import numpy as np

from . import scalar
from .ccc import (
    HALF_PI,
    SIGN_PAIRS,
    FamilyGeometry,
    FamilyMember,
    assemble,
    consistency_error,
    curvature_limit_parameters,
    evaluate,
    family_geometry,
    jump_parameters,
    loop_flags,
    member_lengths,
    member_path,
    member_trajectories,
    middle_curvature,
    nearest_pole,
)
from .dubins import DubinsPath, candidate_segment_lengths, dubins_candidates
from .errors import InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import (
    TWO_PI,
    Pose,
    Segment,
    Trajectory,
    arc_segment,
    as_pose,
    check_supported,
    identical_poses,
    identical_poses_np,
    nonnegative_finite,
    positive_finite,
)
from .reachability import (
    Reachability,
    reachable_intervals_of,
    reachable_lengths_and_candidates,
    snap_length,
    uncached_reachable_lengths,
)
from .scalar import is_changeover
from .tolerances import (
    BRACKET_FLOOR,
    CHANGEOVER_TOL,
    CURVATURE_LIMIT_SLACK,
    CURVATURE_SLACK,
    HEADING_TOL_FLOOR,
    KEY_DECIMALS,
    LENGTH_TOL,
    LOOP_MARGIN,
    PRECISE_FRACTION,
    RADIUS_BRACKET_TOL,
    RADIUS_DEPTH_TOL,
    RADIUS_PROBE_STEP,
    ROOT_TOL_FRACTION,
    TWO_ULPS,
)

OBJECTIVES = ("paper", "smoothest")
#: Objectives of :func:`plan` for replanning (not of plan_all, plan_batch): ``nearest`` takes a reference path.
REPLAN_OBJECTIVES = ("continuous", "nearest")
#: Uniform cut points of the first search.  The other cut points (k_a, k_b, |r2| = r_min, the straight
#: limits) already split l(k) into pieces without hidden root pairs in practice: over 3 000 random cases 8,
#: 16, 24, 32 and 48 points find the same best member (bench/fuzz checks the rest); a query the first
#: search cannot serve is searched again on ``FINE_GRID_POINTS`` with points towards the straight limits.
GRID_POINTS = 8
FINE_GRID_POINTS = 768
#: Sub-brackets each sign change of l(k) - L is cut into before root-finding (hidden root pairs).
SUBDIVISIONS = 4


def problem_scale(start: Pose, goal: Pose, length: float, r_min: float) -> float:
    """Scale (metres) that tolerances are relative to."""
    return max(1.0, math.dist(start[:2], goal[:2]), length, r_min)


def validated_query(start: object, goal: object, length: object, r_min: object, objective: str
                    ) -> tuple[Pose, Pose, float, float]:
    """Validated ``(start, goal, length, r_min)`` (:func:`ccc_planner.geometry.as_pose` and friends, and the
    planner's supported range, :func:`ccc_planner.geometry.check_supported`)."""
    a = as_pose(start, "start")
    b = as_pose(goal, "goal")
    r = positive_finite(r_min, "r_min")
    L = nonnegative_finite(length, "length")
    if not isinstance(objective, str) or objective not in OBJECTIVES:
        only_plan = " (an objective of plan only)" if objective in REPLAN_OBJECTIVES else ""
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}{only_plan}")
    check_supported(a, b, r, L)
    return a, b, L, r


# ---------------------------------------------------------------------------
# Bracketing and root-finding on l(k) over many families at once
# ---------------------------------------------------------------------------

def _near_pole_points(g: FamilyGeometry, r_min: np.ndarray) -> np.ndarray:
    """k (F, 192) approaching each straight-line limit where |r2| - |r1| ~ c_bar / |cos k| passes
    geometric multiples of r_min: resolves members within ~c_bar / r_min of a pole (tiny d(o1, o3))."""
    multiples = np.geomspace(1e-6, 1e6, 48)
    offset = np.arcsin(np.clip(g.c_bar[:, None] / (r_min[:, None] * multiples), 0.0, 1.0))
    poles = (-HALF_PI, HALF_PI, HALF_PI, 1.5 * math.pi)
    sides = (1.0, -1.0, 1.0, -1.0)
    return np.concatenate([p + side * offset for p, side in zip(poles, sides)], axis=1)


def _cut_points(g: FamilyGeometry, r_min: np.ndarray, grid: int, near_poles: bool = False) -> np.ndarray:
    """Sorted k (F, P) cutting each family's k-circle into continuous pieces."""
    n = g.r1.shape[0]
    k_a, k_b = jump_parameters(g)
    parts = [k_a[:, None], k_b[:, None], curvature_limit_parameters(g, r_min)]
    if near_poles:
        parts.append(_near_pole_points(g, r_min))
    extra = np.concatenate(parts, axis=1)
    extra = np.where(np.isfinite(extra), extra, -HALF_PI)
    fixed = _fixed_cut_points(grid)
    pts = np.concatenate([np.broadcast_to(fixed, (n, fixed.size)), extra], axis=1)
    return np.sort(pts, axis=1)


@functools.lru_cache(maxsize=8)
def _fixed_cut_points(grid: int) -> np.ndarray:
    """The ``grid`` uniform cut points in [-pi/2, 3pi/2) and the straight limits (radians), read-only."""
    straight_k = np.array([-HALF_PI, HALF_PI, 1.5 * math.pi])
    base = np.linspace(-HALF_PI, 1.5 * math.pi, grid + 1)
    base = base[~np.isin(base, straight_k)]  # the straight limits once (no duplicates)
    points = np.concatenate([base, straight_k])
    points.setflags(write=False)
    return points


def _valid(m: FamilyMember, g: FamilyGeometry, r_min: np.ndarray, slack: float) -> np.ndarray:
    return g.exists & np.isfinite(m.length) & (np.abs(m.kappa2) * r_min <= 1.0 + slack)


def _well_formed(m: FamilyMember, g: FamilyGeometry, ftol: np.ndarray) -> np.ndarray:
    """The member's pieces really meet at its joins: to 1/10 of the length tolerance (metres)
    and of the heading tolerance that implies on the terminal circles (radians)."""
    position, heading = consistency_error(g, m)
    radius = np.maximum(g.abs_r1, g.abs_r3)
    return (position <= 0.1 * ftol) & (heading <= np.maximum(HEADING_TOL_FLOOR, 0.1 * ftol / radius))


def _approach_pole(g: FamilyGeometry, pole, off_lo, off_hi, loop1, loop3, target, pole_at_hi):
    """Offsets from the pole where l > target, moving the infinite end towards the pole."""
    width = off_hi - off_lo
    best = np.full(off_lo.shape, np.nan)
    f_best = np.full(off_lo.shape, np.nan)
    for exponent in range(1, 40):
        d = width * 10.0 ** (-exponent)
        off = np.where(pole_at_hi, off_hi - d, off_lo + d)
        f = member_lengths(g, pole, loop1, loop3, off)[0] - target
        take = np.isnan(f_best) & np.isfinite(f) & (f > 0)
        best = np.where(take, off, best)
        f_best = np.where(take, f, f_best)
        if not np.isnan(f_best).any():
            break
    return best, f_best


def _regula_falsi(g: FamilyGeometry, pole, a, b, fa, fb, loop1, loop3, target, ftol) -> tuple[np.ndarray, FamilyMember]:
    """Vectorised regula falsi with the Anderson-Bjoerck weighting on offsets from ``pole``, bisecting
    when a secant step leaves the bracket and every 8th step.

    Returns the offsets and the members evaluated there (the last evaluation is at the returned offsets).

    A bracket that ends at the straight-line limit (offset 0) is searched in the signed square of the
    offset: the straight is a stationary point of l (l ~ l0 + c offset^2 there), where a secant in the
    offset itself creeps along the flat side (up to 13 steps instead of 3-4).
    """
    square = (a == 0.0) | (b == 0.0)
    a, b = np.where(square, a * np.abs(a), a), np.where(square, b * np.abs(b), b)
    c = 0.5 * (a + b)
    done = np.zeros(a.shape, dtype=bool)
    for it in range(200):
        denom = fb - fa
        with np.errstate(over="ignore", invalid="ignore"):  # a non-finite secant step is replaced by bisection
            rf = np.where(denom != 0, (a * fb - b * fa) / np.where(denom != 0, denom, 1.0), 0.5 * (a + b))
        bad = ~((rf > np.minimum(a, b)) & (rf < np.maximum(a, b))) | (it % 8 == 7)
        c = np.where(done, c, np.where(bad, 0.5 * (a + b), rf))
        offset = np.where(square, np.copysign(np.sqrt(np.abs(c)), c), c)
        m = evaluate(g, pole, loop1, loop3, offset)
        fc = m.length - target
        collapsed = np.abs(b - a) <= np.maximum(TWO_ULPS * np.abs(c), BRACKET_FLOOR)
        done = done | (np.abs(fc) <= ROOT_TOL_FRACTION * ftol) | collapsed
        if done.all():
            break
        # the root lies between b and c: a <- b; else it stays in [a, c]: weight fa down (Anderson-Bjoerck)
        cross = np.sign(fc) != np.sign(fb)
        with np.errstate(divide="ignore", invalid="ignore"):
            weight = 1.0 - fc / fb
        weight = np.where(weight > 0.0, weight, 0.5)
        live = ~done
        a, fa = np.where(live & cross, b, a), np.where(live, np.where(cross, fb, fa * weight), fa)
        b, fb = np.where(live, c, b), np.where(live, fc, fb)
    return offset, m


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
    off = lo[:, None] + (hi - lo)[:, None] * _interior_fractions(parts)
    f = member_lengths(g.expanded(), pole[:, None], loop1[:, None], loop3[:, None], off)[0] - target[:, None]
    offs = np.concatenate([lo[:, None], off, hi[:, None]], axis=1)
    fs = np.concatenate([f_lo[:, None], f, f_hi[:, None]], axis=1)
    change = np.isfinite(fs[:, :-1]) & np.isfinite(fs[:, 1:]) & (np.sign(fs[:, :-1]) * np.sign(fs[:, 1:]) < 0)
    row, col = np.nonzero(change)
    return row, offs[row, col], offs[row, col + 1], fs[row, col], fs[row, col + 1]


@functools.lru_cache(maxsize=4)
def _interior_fractions(parts: int) -> np.ndarray:
    """1/parts, 2/parts, ... (parts - 1)/parts, read-only."""
    t = np.linspace(0.0, 1.0, parts + 1)[1:-1]
    t.setflags(write=False)
    return t


class Solutions(NamedTuple):
    """Members found by :func:`_solve_families`: family index, k = pole + offset (radians), loop flags."""

    family: np.ndarray
    pole: np.ndarray
    offset: np.ndarray
    loop1: np.ndarray
    loop3: np.ndarray

    @staticmethod
    def concatenate(parts: list[Solutions]) -> Solutions:
        return Solutions(*(np.concatenate([p[i] for p in parts]) for i in range(5)))


def _solve_families(g: FamilyGeometry, target: np.ndarray, r_min: np.ndarray, ftol: np.ndarray,
                    grid: int = GRID_POINTS, near_poles: bool = False) -> tuple[Solutions, FamilyMember]:
    """All members of families ``g`` (1-D, F of them) with length ``target`` (metres), and those members
    evaluated (the very values ``evaluate(g.take(s.family), s.pole, s.loop1, s.loop3, s.offset)`` gives).

    ``target``, ``r_min``, ``ftol`` broadcast against the F families.  ``grid``
    uniform cut points, plus with ``near_poles`` geometric ones towards k = +-pi/2.
    """
    target, r_min, ftol = (_broadcast_float(v, g.r1.shape) for v in (target, r_min, ftol))
    pts = _cut_points(g, r_min, grid, near_poles)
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
    found = [] if row.size == 0 else [  # (Solutions, FamilyMember) pairs
        _keep_good(_take2(gg, (row,)), row, pole[row, col], np.stack([off_lo, off_hi])[end, row, col],
                   loop1[row, col], loop3[row, col], target[row], r_min[row], ftol[row])]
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
        sub = sub.take(row)
        off, m = _regula_falsi(sub, pb[row], a, b, fa, fb, l1b[row], l3b[row], tb[row], tol[idx[0], 0][row])
        fam = idx[0][row]
        found.append(_keep_good(sub, fam, pb[row], off, l1b[row], l3b[row], tb[row], r_min[fam], ftol[fam], m))
    found = [f for f in found if f is not None]
    if not found:
        empty = Solutions(*(np.empty(0, dtype=d) for d in (int, float, float, bool, bool)))
        return empty, evaluate(g.take(empty.family), empty.pole, empty.loop1, empty.loop3, empty.offset)
    if len(found) == 1:
        return found[0]
    fields = FamilyMember.__dataclass_fields__
    members = FamilyMember(*(np.concatenate([getattr(m, f) for _, m in found]) for f in fields))
    return Solutions.concatenate([s for s, _ in found]), members


def _at_mask(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``values`` (broadcast to the shape of ``mask`` if need be) where ``mask``."""
    values = np.asarray(values)
    return values[mask] if values.shape == mask.shape else np.broadcast_to(values, mask.shape)[mask]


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


# ---------------------------------------------------------------------------
# Candidates for one query
# ---------------------------------------------------------------------------

def _families(start: Pose, goal: Pose, r1: Sequence[float], r3: Sequence[float]) -> FamilyGeometry:
    n = len(r1)
    s = np.broadcast_to(np.asarray(start, dtype=float), (n, 3))
    e = np.broadcast_to(np.asarray(goal, dtype=float), (n, 3))
    return family_geometry(s, e, np.asarray(r1, dtype=float), np.asarray(r3, dtype=float))


def family_paths(start: Pose, goal: Pose, length: float, r_min: float, r1: Sequence[float],
                 r3: Sequence[float], grid: int = GRID_POINTS) -> list[Trajectory]:
    """Every valid member path of length ``length`` (metres) in the families (r1[i], r3[i]) (signed terminal radii,
    metres; the paper's k-parametrised CCC family of each, Section 3): the solver's own family search, ``grid``
    uniform cut points (above ``GRID_POINTS`` also near-pole cuts).  ``start``, ``goal``: validated poses."""
    g = _families(start, goal, r1, r3)
    ftol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    found, m = _solve_families(g, length, r_min, ftol, grid, near_poles=grid >= FINE_GRID_POINTS)
    sub = g.take(found.family)
    return member_trajectories(sub, m, np.arange(found.family.size), [r_min] * found.family.size,
                                [length] * found.family.size)


def _dubins_paths(start: Pose, goal: Pose, length: float, r_min: float,
                  candidates: Sequence[DubinsPath] | None = None) -> list[Trajectory]:
    """Dubins candidates (members of the r_min families) whose length matches exactly.

    ``candidates``: ``dubins_candidates(start, goal, r_min)`` if the caller has it already."""
    if candidates is None:
        candidates = dubins_candidates(start, goal, r_min)
    tol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    exact = [p.to_trajectory(length) for p in candidates if abs(p.length - length) <= tol]
    return exact + _looped_dubins_paths(start, goal, length, r_min, candidates)


def _with_full_loop(path: Trajectory, at_start: bool, signed_radius: float, desired_length: float) -> Trajectory:
    """``path`` with a full loop (2 pi) of ``signed_radius`` metres added at its start or end."""
    pose = path.start if at_start else path.end_pose
    center = arc_segment(pose, signed_radius, 0.0).center
    loop = Segment(signed_radius, center, pose, pose, TWO_PI, TWO_PI * abs(signed_radius))
    segs = [loop, *path.segments] if at_start else [*path.segments, loop]
    return assemble(segs, path.start, path.goal, desired_length, path.r_min, path.r1, path.r2, path.r3, path.k)


def _looped_dubins_paths(start: Pose, goal: Pose, length: float, r_min: float,
                         candidates: Sequence[DubinsPath]) -> list[Trajectory]:
    """Dubins paths of at most two pieces plus one full loop of radius r_min at an end.

    Length ``l + 2 pi r_min``: Chen's ``l_m + 2 pi r_min`` bound is attained this way
    even where the r_min families are degenerate (goal on the start's turning circle).
    A loop turns opposite to the arc it touches, so it is a segment of its own.
    """
    tol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    paths = []
    for p in candidates:
        if abs(p.length + TWO_PI * r_min - length) <= tol:
            paths += _loops_at_ends(p.to_trajectory(length), r_min, length)
    return paths


def _loops_at_ends(base: Trajectory, radius: float, desired_length: float) -> list[Trajectory]:
    """``base`` (kept only if it has at most two pieces) with one full loop of ``radius`` metres at its start or
    at its end, turning opposite to the arc it touches (either way next to a straight or an empty path)."""
    if len(base.segments) > 2:
        return []
    paths = []
    for at_start in (True, False):
        touching = base.segments[0 if at_start else -1] if base.segments else None
        turn = None if touching is None else touching.signed_radius
        signs = (1.0, -1.0) if turn is None else (-math.copysign(1.0, turn),)
        paths += [_with_full_loop(base, at_start, sign * radius, desired_length) for sign in signs]
    return paths


def _wide_loop_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """Dubins paths of at most two pieces plus one full loop of radius ``(length - l) / 2 pi >= r_min`` at an
    end: every length from ``l + 2 pi r_min`` up.  The last resort for a goal on the start's turning circle,
    where the +-r_min families are degenerate just above Chen's ``l2 = l_m + 2 pi r_min`` and the varied-radius
    grid is too coarse to meet a loop barely wider than r_min."""
    paths = []
    for p in dubins_candidates(start, goal, r_min):
        radius = (length - p.length) / TWO_PI
        if radius >= r_min * (1.0 - CURVATURE_LIMIT_SLACK):
            paths += _loops_at_ends(p.to_trajectory(length), max(radius, r_min), length)
    return paths


def _coincident_paths(start: Pose, length: float, r_min: float) -> list[Trajectory]:
    """A = B: the empty path (length 0) or one full loop of radius length / 2pi >= r_min."""
    tol = LENGTH_TOL * problem_scale(start, start, length, r_min)
    if length <= tol:
        return [Trajectory("", (), start, start, 0.0, length, r_min, r_min, math.inf, r_min, math.nan, ())]
    radius = max(length / TWO_PI, r_min)
    paths = []
    for sign in (1.0, -1.0):
        center = arc_segment(start, sign * radius, 0.0).center
        seg = Segment(sign * radius, center, start, start, TWO_PI, TWO_PI * radius)
        paths.append(Trajectory(seg.letter, (seg,), start, start, seg.length, length, r_min, sign * radius,
                                math.inf, sign * radius, math.nan, ()))
    return paths


class _LazyPoses:
    """``Pose`` of row i of a list of (x, y, theta) rows, made when first asked for."""

    def __init__(self, rows: list) -> None:
        self._rows, self._poses = rows, {}

    def __getitem__(self, i: int) -> Pose:
        pose = self._poses.get(i)
        if pose is None:
            pose = self._poses[i] = Pose(*self._rows[i])
        return pose


def _dedupe(paths: list[Trajectory]) -> list[Trajectory]:
    seen = {}
    for p in paths:
        key = (p.word, tuple(round(s.length, 7) for s in p.segments),
               tuple(None if s.signed_radius is None else round(s.signed_radius, 7) for s in p.segments))
        seen.setdefault(key, p)
    return list(seen.values())


def _paper_key(p: Trajectory) -> tuple:
    """Paper objective of a built path: (changeovers, peak curvature, curvature jump)."""
    kappas = [s.curvature for s in p.segments]
    jumps = [abs(b - a) for a, b in zip(kappas, kappas[1:]) if is_changeover(a, b)]
    peak = max(map(abs, kappas), default=0.0)
    return (len(jumps), round(peak, KEY_DECIMALS), round(max(jumps, default=0.0), KEY_DECIMALS))


def _smooth_key(p: Trajectory) -> tuple:
    paper = _paper_key(p)
    return (-round(p.min_abs_radius, KEY_DECIMALS), paper[2]) + paper


def member_keys(g: FamilyGeometry, m: FamilyMember) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paper objective of members, vectorised: changeovers, peak |curvature| (1/m), largest jump (1/m)."""
    present = [m.len1 > 0.0, m.len2 > 0.0, m.len3 > 0.0]
    kappa2 = np.where(m.phi2 == 0.0, 0.0, m.kappa2)
    kappas = [1.0 / g.r1, kappa2, 1.0 / g.r3]
    zero = np.zeros(np.shape(m.length))
    changeovers, jump, peak = zero.copy(), zero.copy(), zero.copy()
    joins = (
        (0, 1, present[0] & present[1]),
        (1, 2, present[1] & present[2]),
        (0, 2, present[0] & present[2] & ~present[1]),  # empty middle: first and last arcs meet
    )
    for i, j, adjacent in joins:
        step = np.abs(kappas[i] - kappas[j])
        differ = adjacent & (step > CHANGEOVER_TOL * np.maximum(np.abs(kappas[i]), np.abs(kappas[j])))
        changeovers += differ
        jump = np.maximum(jump, np.where(differ, step, 0.0))
    for i in range(3):
        peak = np.maximum(peak, np.where(present[i], np.abs(kappas[i]), 0.0))
    return changeovers, np.round(peak, KEY_DECIMALS), np.round(jump, KEY_DECIMALS)


def _checked_reachability(start: Pose, goal: Pose, length: float, r_min: float
                          ) -> tuple[Reachability, float, Sequence[DubinsPath]]:
    """The reachable set, the length to plan (metres: ``length`` itself, or the nearest reachable
    length when ``length`` lies within the acceptance tolerance outside the set), and the Dubins
    candidates the set was computed from (so the solve does not compute them again); raises
    :class:`UnreachableLengthError` outside the set."""
    reach, candidates = reachable_lengths_and_candidates(start, goal, r_min)
    if not reach.contains(length):
        raise UnreachableLengthError(length, reach.intervals)
    return reach, snap_length(reach.intervals, length), candidates


def with_desired_length(path: Trajectory, desired_length: float) -> Trajectory:
    """``path`` with ``desired_length`` (metres) as the asked-for length (the same object if it already is)."""
    return path if path.desired_length == desired_length else path._replace(desired_length=desired_length)


def _terminal_families(starts: np.ndarray, goals: np.ndarray, r_mins: np.ndarray) -> FamilyGeometry:
    """The four families (r1, r3) = (+-r_min, +-r_min) of every query: 4N families, query-major."""
    signs = np.array(SIGN_PAIRS)
    r1 = (r_mins[:, None] * signs[None, :, 0]).ravel()
    r3 = (r_mins[:, None] * signs[None, :, 1]).ravel()
    return family_geometry(np.repeat(starts, 4, axis=0), np.repeat(goals, 4, axis=0), r1, r3)


class MemberChoice(NamedTuple):
    """A chosen member of a query's four +-r_min families, to be built into a path later (and elsewhere:
    a worker process sends these instead of paths).  ``family`` indexes ``SIGN_PAIRS``; the member is
    at k = ``pole + offset`` (radians) with the loop flags of its interval (see :class:`Solutions`)."""

    family: int
    pole: float
    offset: float
    loop1: bool
    loop3: bool


def _problem_scales(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray) -> np.ndarray:
    """:func:`problem_scale` of N queries (metres)."""
    return np.maximum.reduce([np.ones(len(lengths)), np.hypot(*(goals[:, :2] - starts[:, :2]).T), lengths, r_mins])


def _best_family_members(starts, goals, lengths, r_mins, scale, grid: int, build: np.ndarray | None = None
                         ) -> dict[int, Trajectory | MemberChoice]:
    """Best (paper objective) member of the +-r_min families for each query that has one: built into a
    Trajectory where ``build`` (bool per query; default every query), else as a :class:`MemberChoice`.
    ``scale``: the queries' :func:`_problem_scales` (metres)."""
    g = _terminal_families(starts, goals, r_mins)
    found, m = _solve_families(g, np.repeat(lengths, 4), np.repeat(r_mins, 4), np.repeat(LENGTH_TOL * scale, 4),
                               grid, near_poles=grid >= FINE_GRID_POINTS)
    if found.family.size == 0:
        return {}
    fam = found.family
    sub = g.take(fam)
    changeovers, peak, jump = member_keys(sub, m)
    query = fam // 4
    imprecise = np.abs(m.length - np.repeat(lengths, 4)[fam]) > PRECISE_FRACTION * LENGTH_TOL * scale[fam // 4]
    order = np.lexsort((m.k, fam, jump, peak, changeovers, imprecise, query))
    first = order[np.r_[True, query[order][1:] != query[order][:-1]]]
    built = first if build is None else first[build[query[first]]]
    paths = member_trajectories(sub, m, built, r_mins[query[built]], lengths[query[built]])
    out: dict[int, Trajectory | MemberChoice] = dict(zip(query[built].tolist(), paths))
    if build is not None:
        later = first[~build[query[first]]]
        columns = ((fam[later] % 4).tolist(), found.pole[later].tolist(), found.offset[later].tolist(),
                   found.loop1[later].tolist(), found.loop3[later].tolist())
        out.update(zip(query[later].tolist(), (MemberChoice(*c) for c in zip(*columns))))
    return out


def build_choices(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                  choices: Sequence[MemberChoice]) -> list[Trajectory]:
    """The paths of family members chosen by :func:`choose_paths` (``build=False``) for N queries.

    The families are computed and the members evaluated again, with the same elementwise operations
    as the search, so the paths are those the search would have built (``lengths``: metres, desired).
    """
    if not choices:
        return []
    n = len(choices)
    family, pole, offset, loop1, loop3 = (np.array(c) for c in zip(*choices))
    signs = np.array(SIGN_PAIRS)[family]
    g = family_geometry(starts, goals, r_mins * signs[:, 0], r_mins * signs[:, 1])  # as _terminal_families
    m = evaluate(g, pole, loop1, loop3, offset)
    return member_trajectories(g, m, np.arange(n), r_mins.tolist(), lengths.tolist())


def _paper_choice(start: Pose, goal: Pose, length: float, r_min: float, family_best: Trajectory | None,
                  candidates: Sequence[DubinsPath] | None = None):
    """Pick between the best family member and exactly matching Dubins paths (ties: family; paths within
    ``PRECISE_FRACTION`` of the length tolerance of ``length`` first, as :func:`ccc_planner.scalar.best_member`)."""
    pool = [] if family_best is None else [family_best]
    pool += _dubins_paths(start, goal, length, r_min, candidates)
    if not pool:
        return None
    precise = PRECISE_FRACTION * LENGTH_TOL * problem_scale(start, goal, length, r_min)
    # min is stable: the family member wins ties
    return min(pool, key=lambda p: (abs(p.length - length) > precise, _paper_key(p)))


def _dubins_length_match(starts, goals, lengths, r_mins, scale, pieces: np.ndarray | None = None) -> np.ndarray:
    """Which queries have a Dubins candidate of (nearly) the desired length (vectorised prefilter).

    ``scale``: the queries' :func:`_problem_scales`; ``pieces``: ``candidate_segment_lengths(starts, goals,
    r_mins)`` if the caller has it already."""
    if pieces is None:
        pieces = candidate_segment_lengths(starts, goals, r_mins)
    totals = pieces.sum(axis=1)  # (8, N)
    near = (np.abs(totals - lengths) <= 1e3 * LENGTH_TOL * scale).any(axis=0)
    looped = (np.abs(totals + TWO_PI * r_mins - lengths) <= 1e3 * LENGTH_TOL * scale).any(axis=0)
    return near | looped


def choose_paths(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                 pieces: np.ndarray | None = None, candidates: Sequence[Sequence[DubinsPath]] | None = None,
                 build: bool = True) -> list[Trajectory | MemberChoice | None]:
    """Paper-objective paths for N validated, reachable queries (``None`` where none found); with
    ``build=False`` a query whose best path is a plain family member gets its :class:`MemberChoice` instead
    (for :func:`build_choices`), the other queries their paths.

    ``pieces`` (8, 3, N) and ``candidates`` (N lists): the Dubins candidates of the queries
    (``candidate_segment_lengths`` / ``dubins_candidates``) if the caller has computed them already.
    """
    n = len(lengths)
    out: list[Trajectory | MemberChoice | None] = [None] * n
    # the queries as Python floats once (indexing numpy rows one at a time costs more than the checks)
    start_rows, goal_rows = starts.tolist(), goals.tolist()
    length_list, r_list = lengths.tolist(), r_mins.tolist()
    poses_a, poses_b = _LazyPoses(start_rows), _LazyPoses(goal_rows)
    coincident = set()
    for i in identical_poses_np(starts, goals, r_mins).tolist():  # the exact test on the few candidates
        if identical_poses(poses_a[i], poses_b[i], r_list[i]):
            coincident.add(i)
            out[i] = min(_coincident_paths(poses_a[i], length_list[i], r_list[i]), key=_paper_key)
    todo = np.array([i for i in range(n) if i not in coincident], dtype=int) if coincident else np.arange(n)
    scale = _problem_scales(starts, goals, lengths, r_mins)
    dubins_match = _dubins_length_match(starts, goals, lengths, r_mins, scale, pieces)
    matches = dubins_match.tolist()
    for grid in (GRID_POINTS, FINE_GRID_POINTS):
        if todo.size == 0:
            break
        # a member compared with Dubins paths is built here; the others may be built later
        best = _best_family_members(starts[todo], goals[todo], lengths[todo], r_mins[todo], scale[todo], grid,
                                    None if build else dubins_match[todo])
        for j, i in enumerate(todo.tolist()):
            if matches[i]:
                out[i] = _paper_choice(poses_a[i], poses_b[i], length_list[i], r_list[i], best.get(j),
                                       None if candidates is None else candidates[i])
            else:
                out[i] = best.get(j)
        todo = np.array([i for i in todo.tolist() if out[i] is None], dtype=int)
    for i in todo.tolist():  # last resort: terminal radii above r_min, then poses equal to within tolerance
        a, b, L, r = poses_a[i], poses_b[i], length_list[i], r_list[i]
        paths = (_varied_radius_paths(a, b, L, r) or _wide_loop_paths(a, b, L, r)
                 or _nearly_coincident_paths(a, b, L, r) or _largest_radius_paths(a, b, L, r))
        out[i] = min(paths, key=_paper_key) if paths else None
    return out


def _nearly_coincident_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """Start and goal equal to within 5e-10 of the scale: the k-parametrisation is chaotic there
    (d(o1, o3) ~ 1e-10), but the coincident paths end within the length tolerance of the goal."""
    scale = problem_scale(start, goal, length, r_min)
    close = math.dist(start[:2], goal[:2]) <= 5 * LENGTH_TOL * scale
    aligned = abs(math.remainder(goal.theta - start.theta, TWO_PI)) <= 5 * LENGTH_TOL * scale / r_min
    if not (close and aligned) or 0.0 < length < TWO_PI * r_min * (1 - LENGTH_TOL):
        return []
    return [p._replace(goal=goal) for p in _coincident_paths(start, length, r_min)]


def _largest_radius_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """The path of :func:`_smoothest_path` (one radius rho >= r_min throughout), if any: the last resort where the
    +-r_min families are ill-conditioned, e.g. a goal 2e-9 m from the start with a near-full loop l_m
    (d(o1, o3) ~ 1e-9 m), so that no member of a length just above l_m is found."""
    radius = largest_radius(start, goal, length, r_min)
    if radius is None or radius <= r_min:  # the search at r_min itself is what just failed (and would recurse)
        return []
    path = _smoothest_path(start, goal, length, r_min, radius)
    return [] if path is None else [path]


def _paper_candidates(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    if identical_poses(start, goal, r_min):
        return _coincident_paths(start, length, r_min)
    r1 = [s1 * r_min for s1, _ in SIGN_PAIRS]
    r3 = [s3 * r_min for _, s3 in SIGN_PAIRS]
    paths = _dubins_paths(start, goal, length, r_min) + family_paths(start, goal, length, r_min, r1, r3)
    if not paths:
        paths = family_paths(start, goal, length, r_min, r1, r3, grid=FINE_GRID_POINTS)
    if not paths:
        paths = (_varied_radius_paths(start, goal, length, r_min) or _wide_loop_paths(start, goal, length, r_min)
                 or _nearly_coincident_paths(start, goal, length, r_min)
                 or _largest_radius_paths(start, goal, length, r_min))
    return _dedupe(paths)


def _radius_grid(start: Pose, goal: Pose, length: float, r_min: float, count: int) -> np.ndarray:
    top = max(4.0 * r_min, 0.5 * max(length, math.dist(start[:2], goal[:2])))
    return r_min * np.geomspace(1.0, top / r_min, count)


def _varied_radius_paths(start: Pose, goal: Pose, length: float, r_min: float, count: int = 9) -> list[Trajectory]:
    """Members with |r1|, |r3| on a geometric grid from r_min up (paper: variation of r1 and r3)."""
    radii = _radius_grid(start, goal, length, r_min, count)
    r1, r3 = [], []
    for s1, s3 in SIGN_PAIRS:
        for m1 in radii:
            for m3 in radii:
                r1.append(s1 * m1)
                r3.append(s3 * m3)
    return family_paths(start, goal, length, r_min, r1, r3, grid=24)


def _reachable_margin(start: Pose, goal: Pose, length: float, radius: float) -> float:
    """How deep ``length`` lies inside the reachable set for minimum turning radius ``radius`` (metres): the
    distance to the nearest end of its interval, or minus the distance to the set when outside."""
    intervals = reachable_intervals_of(start, goal, radius)
    outside = math.inf
    for lo, hi in intervals:
        if lo <= length <= hi:
            return min(length - lo, hi - length)
        outside = min(outside, lo - length if length < lo else length - hi)
    return -outside


#: :func:`largest_radius` looks no further than this times the problem's scale (a straight at the straight's
#: length is reachable with any radius; far beyond the scale the pair would count as coincident).
LARGEST_RADIUS_FACTOR = 1e6


def largest_radius(start: Pose, goal: Pose, length: float, r_min: float) -> float | None:
    """The largest radius rho >= ``r_min`` (metres; until ``length`` lies within ``RADIUS_DEPTH_TOL`` of the
    scale of an end of the set, or to ``RADIUS_BRACKET_TOL`` relative; rounded down) such that ``length`` is
    reachable with minimum turning radius rho; ``None`` if ``length`` is not reachable with ``r_min`` itself.

    A path whose curvature is bounded by 1/rho2 is bounded by 1/rho1 for rho1 < rho2, so the reachable sets
    shrink as rho grows and a length's membership changes once: rho is found by bracketing (doubling) and
    Illinois regula falsi on :func:`_reachable_margin` (about seven reachable sets).  The paper's theorems
    give, for every length of the set, a CCC path whose radii are all >= rho, so no CCC path of this length
    has a larger smallest radius.
    """
    lo, f_lo = r_min, _reachable_margin(start, goal, length, r_min)
    if f_lo < 0.0:
        return None
    scale = problem_scale(start, goal, length, r_min)
    probe = r_min * (1.0 + RADIUS_PROBE_STEP)
    if f_lo <= RADIUS_DEPTH_TOL * scale and _reachable_margin(start, goal, length, probe) < 0.0:
        return r_min  # at an end of the set (l_m, l1, l2) that moves past the length as the radius grows
    hi, f_hi = lo, f_lo
    while True:  # bracket the change: double until the length is no longer reachable
        if 2.0 * hi > LARGEST_RADIUS_FACTOR * scale:
            return lo  # reachable with every radius tried: the goal straight ahead at the straight's length
        hi, f_hi = 2.0 * hi, _reachable_margin(start, goal, length, 2.0 * hi)
        if f_hi < 0.0:
            break
        lo, f_lo = hi, f_hi
    x_lo, x_hi, depth = lo, hi, f_lo  # depth: the true margin at x_lo (f_lo may be weighted down)
    side = 0
    for _ in range(200):
        if x_hi - x_lo <= RADIUS_BRACKET_TOL * x_lo or depth <= RADIUS_DEPTH_TOL * scale:
            break
        x = x_hi - f_hi * (x_hi - x_lo) / (f_hi - f_lo)
        if not x_lo < x < x_hi:
            x = 0.5 * (x_lo + x_hi)
        f = _reachable_margin(start, goal, length, x)
        if f >= 0.0:
            x_lo, f_lo, depth = x, f, f
            if side == -1:
                f_hi *= 0.5  # Illinois: the end that stayed twice is weighted down
            side = -1
        else:
            x_hi, f_hi = x, f
            if side == 1:
                f_lo *= 0.5
            side = 1
    return max(r_min, x_lo)


def _smoothest_path(start: Pose, goal: Pose, length: float, r_min: float, radius: float | None = None
                    ) -> Trajectory | None:
    """The path of ``length`` metres with the largest smallest radius (``None`` where the search fails):
    for minimum radius ``radius`` (default :func:`largest_radius`), the Dubins path of that length (the length
    is at an end of the set) or else the paper-objective path; its ``r_min`` the caller's."""
    if reachable_lengths_and_candidates(start, goal, r_min)[0].reachability_class == "coincident":
        return None  # one full loop of radius length / 2 pi (or the empty path): the coincident candidates
    if radius is None:
        radius = largest_radius(start, goal, length, r_min)
    if radius is None:
        return None
    reach, candidates = uncached_reachable_lengths(start, goal, radius)
    if not reach.contains(length):
        return None
    target = snap_length(reach.intervals, length)
    # the length is at an end of the set for this radius: l_m, l1 or l2, the length of a Dubins path (plain
    # or with a full loop), the one path of that length with these radii
    dubins = _dubins_paths(start, goal, target, radius, candidates)
    try:
        path = min(dubins, key=_smooth_key) if dubins else _solve_one(start, goal, target, radius, candidates)
    except PlanningFailure:
        return None
    # the search at that radius has tolerances relative to it: the path must meet the caller's
    if path is None or path.min_abs_radius < r_min or not _ends_at(path, goal, length, r_min):
        return None
    return path._replace(r_min=r_min, desired_length=length)


def _ends_at(path: Trajectory, goal: Pose, length: float, r_min: float) -> bool:
    """``path`` has ``length`` metres and its last segment ends at ``goal``, to the planner's tolerance for
    minimum radius ``r_min`` (1/10 of it for the pose)."""
    scale = problem_scale(path.start, goal, length, r_min)
    end = path.segments[-1].end if path.segments else path.start
    return (abs(path.length - length) <= LENGTH_TOL * scale and math.dist(end[:2], goal[:2]) <= 0.1 * LENGTH_TOL * scale
            and abs(math.remainder(end[2] - goal[2], TWO_PI))
            <= max(HEADING_TOL_FLOOR, 0.1 * LENGTH_TOL * scale / r_min))


def _smoothest_candidates(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    paths = _paper_candidates(start, goal, length, r_min)
    if identical_poses(start, goal, r_min):
        return paths
    best = _smoothest_path(start, goal, length, r_min)
    paths += [] if best is None else [best]
    paths += _varied_radius_paths(start, goal, length, r_min)
    if paths:
        best = min(paths, key=_smooth_key)
        paths += _refine_smoothest(start, goal, length, r_min, best)
    return _dedupe(paths)


def _refine_smoothest(start: Pose, goal: Pose, length: float, r_min: float, best: Trajectory) -> list[Trajectory]:
    """Local refinement of (|r1|, |r3|) around the best grid point (coordinate search)."""
    if not best.segments or math.isnan(best.k):
        return []
    s1, s3 = math.copysign(1.0, best.r1), math.copysign(1.0, best.r3)
    m1, m3 = abs(best.r1), abs(best.r3)
    found: list[Trajectory] = []
    current = best
    step = 0.25
    for _ in range(6):
        trial_r1, trial_r3 = [], []
        for f1 in (1 - step, 1.0, 1 + step):
            for f3 in (1 - step, 1.0, 1 + step):
                trial_r1.append(s1 * max(r_min, m1 * f1))
                trial_r3.append(s3 * max(r_min, m3 * f3))
        cand = family_paths(start, goal, length, r_min, trial_r1, trial_r3, grid=24)
        found += cand
        if cand:
            top = min(cand + [current], key=_smooth_key)
            if top is not current:
                current = top
                m1, m3 = abs(top.r1), abs(top.r3)
                continue
        step *= 0.5
    return found


def _solve_one(start: Pose, goal: Pose, length: float, r_min: float, candidates: Sequence[DubinsPath]
               ) -> Trajectory | None:
    """:func:`choose_paths` of one validated, reachable query: the first search on floats
    (:mod:`.scalar`, the same steps without numpy's per-call cost), the rest (finer grids, varied
    radii) vectorised where that search finds nothing.  ``candidates``: its Dubins candidates."""
    if identical_poses(start, goal, r_min):
        return min(_coincident_paths(start, length, r_min), key=_paper_key)
    ftol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    best = scalar.best_member(start, goal, length, r_min, ftol, _fixed_cut_list(GRID_POINTS),
                              _interior_fraction_list(SUBDIVISIONS))
    family_best = None if best is None else member_path(scalar.path_row(*best), r_min, length)
    path = _paper_choice(start, goal, length, r_min, family_best, candidates)
    if path is not None:
        return path
    path = choose_paths(np.array([start]), np.array([goal]), np.array([length]), np.array([r_min]), None,
                        [candidates])[0]
    return cast(Trajectory | None, path)  # built (build=True): never a MemberChoice


@functools.lru_cache(maxsize=8)
def _fixed_cut_list(grid: int) -> list[float]:
    return _fixed_cut_points(grid).tolist()


@functools.lru_cache(maxsize=4)
def _interior_fraction_list(parts: int) -> list[float]:
    return _interior_fractions(parts).tolist()


def plan_all(start: object, goal: object, length: float, r_min: float = 1.0,
             objective: str = "paper") -> list[Trajectory]:
    """Every distinct valid path of exactly ``length`` metres the search finds.

    ``paper``: the members of the four families with terminal radii +-r_min
    (plus the matching Dubins paths), ranked by the paper objective.
    ``smoothest``: additionally the path of :func:`largest_radius` and
    members with |r1|, |r3| on a grid above r_min, ranked by the smoothest
    objective (the first is the largest-radius path).  Raises
    :class:`UnreachableLengthError` outside the reachable set,
    :class:`InvalidInputError` on bad input.
    """
    a, b, L, r = validated_query(start, goal, length, r_min, objective)
    target = _checked_reachability(a, b, L, r)[1]
    if objective == "paper":
        paths = sorted(_paper_candidates(a, b, target, r), key=_paper_key)  # stable: keeps search order on ties
    else:
        paths = sorted(_smoothest_candidates(a, b, target, r), key=_smooth_key)
    if not paths:
        raise PlanningFailure(f"no CCC path of length {L!r} found from {a} to {b} (r_min {r}) although reachable")
    return [with_desired_length(p, L) for p in paths]


def plan(start: object, goal: object, length: float, r_min: float = 1.0, objective: str = "paper",
         reference: Trajectory | None = None) -> Trajectory:
    """A CCC path from ``start`` to ``goal`` of exactly ``length`` metres.

    ``start``, ``goal``: (x m, y m, heading rad).  ``r_min``: minimum turning
    radius (m).  ``objective``: ``"paper"`` (terminal radii +-r_min; fewest
    changeovers, then lowest peak curvature, then smallest curvature jump),
    ``"smoothest"`` (maximise the smallest radius on the path, tie-break
    smallest curvature jump), or one of :data:`REPLAN_OBJECTIVES`: ``"continuous"``
    (the paper's continuous deformation, :func:`ccc_planner.continuation.plan_continuous`:
    the path is a continuous function of the length) and ``"nearest"`` (keep the family
    of ``reference``, the previous path, else the candidate nearest to its remainder,
    :func:`ccc_planner.replanning.plan_nearest`).  At most three segments, G1 joins,
    every |radius| >= r_min.
    """
    if objective in REPLAN_OBJECTIVES:  # their modules build on this one: imported here
        from . import continuation, replanning

        if objective == "continuous":
            return continuation.plan_continuous(start, goal, length, r_min)
        return replanning.plan_nearest(start, goal, length, r_min, reference=reference)
    return plan_with_reachability(start, goal, length, r_min, objective)[0]


def plan_with_reachability(start: object, goal: object, length: float, r_min: float = 1.0,
                           objective: str = "paper") -> tuple[Trajectory, Reachability]:
    """:func:`plan`, and the reachable-length set the length was checked against (computed once)."""
    a, b, L, r = validated_query(start, goal, length, r_min, objective)
    reach, target, candidates = _checked_reachability(a, b, L, r)
    if objective == "paper":
        best = _solve_one(a, b, target, r, candidates)
    else:
        best = _smoothest_path(a, b, target, r)
        if best is None:  # coincident poses, or the exact search failed: the candidates' best
            best = min(_smoothest_candidates(a, b, target, r), key=_smooth_key, default=None)
    if best is None:
        raise PlanningFailure(f"no CCC path of length {L!r} found from {a} to {b} (r_min {r}) although reachable")
    return with_desired_length(best, L), reach


__all__ = ["OBJECTIVES", "REPLAN_OBJECTIVES", "MemberChoice", "build_choices", "choose_paths", "family_paths",
           "largest_radius", "member_keys", "plan", "plan_all", "plan_with_reachability", "problem_scale"]
