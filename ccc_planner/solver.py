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
   jumps) and root-find l(k) = L between sign changes (vectorised Illinois);
3. rank the valid paths by the objective.

``paper``: terminal radii +-r_min; fewest changeovers, then lowest peak
curvature, then smallest curvature jump.  ``smoothest``: also varies |r1|,
|r3| >= r_min to maximise the smallest radius on the path (lowest peak lateral
acceleration), tie-break smallest curvature jump.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .ccc import (
    HALF_PI,
    FamilyGeometry,
    FamilyMember,
    curvature_limit_parameters,
    evaluate,
    family_geometry,
    jump_parameters,
    member_trajectory,
)
from .dubins import dubins_candidates
from .errors import InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import TWO_PI, Pose, Segment, Trajectory, arc_segment, as_pose, nonnegative_finite, positive_finite
from .reachability import Reachability, reachable_lengths

OBJECTIVES = ("paper", "smoothest")
#: Terminal-radius signs (r1, r3) of the four families of the paper's strategies.
SIGN_PAIRS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))
GRID_POINTS = 48
#: Relative length tolerance of the returned paths (the tests ask for 1e-9).
LENGTH_TOL = 1e-10


def problem_scale(start: Pose, goal: Pose, length: float, r_min: float) -> float:
    """Scale (metres) that tolerances are relative to."""
    return max(1.0, math.dist(start[:2], goal[:2]), length, r_min)


def _validate(start: object, goal: object, length: object, r_min: object, objective: str) -> tuple:
    a = as_pose(start, "start")
    b = as_pose(goal, "goal")
    r = positive_finite(r_min, "r_min")
    L = nonnegative_finite(length, "length")
    if objective not in OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}")
    return a, b, L, r


# ---------------------------------------------------------------------------
# Bracketing and root-finding on l(k) over many families at once
# ---------------------------------------------------------------------------

def _cut_points(g: FamilyGeometry, r_min: np.ndarray, grid: int) -> np.ndarray:
    """Sorted k (F, P) cutting each family's k-circle into continuous pieces."""
    n = g.r1.shape[0]
    base = np.linspace(-HALF_PI, 1.5 * math.pi, grid + 1)
    k_a, k_b = jump_parameters(g)
    extra = np.concatenate([k_a[:, None], k_b[:, None], curvature_limit_parameters(g, r_min)], axis=1)
    extra = np.where(np.isfinite(extra), extra, -HALF_PI)
    pts = np.concatenate([np.broadcast_to(base, (n, base.size)), extra], axis=1)
    return np.sort(pts, axis=1)


def _valid(m: FamilyMember, g: FamilyGeometry, r_min: np.ndarray, slack: float) -> np.ndarray:
    return g.exists & np.isfinite(m.length) & (np.abs(m.kappa2) * r_min <= 1.0 + slack)


def _approach_pole(g: FamilyGeometry, lo, hi, loop1, loop3, target, pole_at_hi):
    """Move the infinite end of each bracket towards the pole until l > target."""
    width = hi - lo
    best = np.where(pole_at_hi, lo, hi)
    f_best = np.full(lo.shape, np.nan)
    for exponent in range(1, 16):
        d = width * 10.0 ** (-exponent)
        k = np.where(pole_at_hi, hi - d, lo + d)
        m = evaluate(g, k, loop1, loop3)
        f = m.length - target
        take = np.isnan(f_best) & np.isfinite(f) & (f > 0)
        best = np.where(take, k, best)
        f_best = np.where(take, f, f_best)
    return best, f_best


def _illinois(g: FamilyGeometry, a, b, fa, fb, loop1, loop3, target, ftol):
    """Vectorised Illinois (regula falsi) with periodic bisection; returns k."""
    side = np.zeros(a.shape)
    c = 0.5 * (a + b)
    done = np.zeros(a.shape, dtype=bool)
    for it in range(200):
        denom = fb - fa
        rf = np.where(denom != 0, (a * fb - b * fa) / np.where(denom != 0, denom, 1.0), 0.5 * (a + b))
        bad = ~((rf > np.minimum(a, b)) & (rf < np.maximum(a, b))) | (it % 5 == 4)
        c_new = np.where(bad, 0.5 * (a + b), rf)
        c = np.where(done, c, c_new)
        fc = evaluate(g, c, loop1, loop3).length - target
        done = done | (np.abs(fc) <= ftol) | (np.abs(b - a) <= 4e-16 * np.maximum(np.abs(c), 1.0))
        same_b = np.sign(fc) == np.sign(fb)
        upd_b = ~done & same_b
        upd_a = ~done & ~same_b
        fa = np.where(upd_b & (side == -1), 0.5 * fa, fa)
        fb = np.where(upd_a & (side == 1), 0.5 * fb, fb)
        b, fb = np.where(upd_b, c, b), np.where(upd_b, fc, fb)
        a, fa = np.where(upd_a, c, a), np.where(upd_a, fc, fa)
        side = np.where(upd_b, -1, np.where(upd_a, 1, side))
        if done.all():
            break
    return c


def solve_families(g: FamilyGeometry, target: np.ndarray, r_min: np.ndarray, ftol: np.ndarray,
                   grid: int = GRID_POINTS) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All members of families ``g`` (1-D, F of them) with length ``target``.

    ``target``, ``r_min``, ``ftol`` broadcast against the F families.
    Returns (family index, k, loop1, loop3) arrays of the solutions found.
    """
    target = np.broadcast_to(np.asarray(target, dtype=float), g.r1.shape)
    r_min = np.broadcast_to(np.asarray(r_min, dtype=float), g.r1.shape)
    ftol = np.broadcast_to(np.asarray(ftol, dtype=float), g.r1.shape)
    pts = _cut_points(g, r_min, grid)
    lo, hi = pts[:, :-1], pts[:, 1:]
    gg = _expand(g)
    mid = evaluate(gg, 0.5 * (lo + hi))
    tgt, rm, tol = target[:, None], r_min[:, None], ftol[:, None]
    ok = (hi - lo > 0) & _valid(mid, gg, rm, 1e-12)
    loop1, loop3 = mid.phi1 > math.pi, mid.phi3 > math.pi
    m_lo, m_hi = evaluate(gg, lo, loop1, loop3), evaluate(gg, hi, loop1, loop3)
    f_lo, f_hi = m_lo.length - tgt, m_hi.length - tgt
    fam = np.broadcast_to(np.arange(g.r1.shape[0])[:, None], lo.shape)
    out = []
    for k_end, f_end, m_end in ((lo, f_lo, m_lo), (hi, f_hi, m_hi)):
        hit = ok & (np.abs(f_end) <= tol) & _valid(m_end, gg, rm, 1e-9)
        out.append((fam[hit], k_end[hit], loop1[hit], loop3[hit]))
    # poles: a straight middle running backwards makes l infinite at k = +-pi/2
    pole_hi = ok & np.isinf(f_hi) & np.isfinite(f_lo) & (f_lo < 0)
    pole_lo = ok & np.isinf(f_lo) & np.isfinite(f_hi) & (f_hi < 0)
    pole = pole_hi | pole_lo
    if pole.any():
        idx = np.nonzero(pole)
        sub = _take2(gg, idx)
        k_new, f_new = _approach_pole(sub, lo[idx], hi[idx], loop1[idx], loop3[idx], tgt[idx[0], 0], pole_hi[idx])
        hi_i = np.where(pole_hi[idx], k_new, hi[idx])
        lo_i = np.where(pole_lo[idx], k_new, lo[idx])
        fh = np.where(pole_hi[idx], f_new, f_hi[idx])
        fl = np.where(pole_lo[idx], f_new, f_lo[idx])
        hi = hi.copy()
        lo = lo.copy()
        f_hi = f_hi.copy()
        f_lo = f_lo.copy()
        hi[idx], lo[idx], f_hi[idx], f_lo[idx] = hi_i, lo_i, fh, fl
    bracket = ok & np.isfinite(f_lo) & np.isfinite(f_hi) & (np.sign(f_lo) * np.sign(f_hi) < 0)
    bracket &= ~(np.abs(f_lo) <= tol) & ~(np.abs(f_hi) <= tol)
    if bracket.any():
        idx = np.nonzero(bracket)
        sub = _take2(gg, idx)
        k = _illinois(sub, lo[idx], hi[idx], f_lo[idx], f_hi[idx], loop1[idx], loop3[idx],
                      tgt[idx[0], 0], tol[idx[0], 0])
        m = evaluate(sub, k, loop1[idx], loop3[idx])
        good = (np.abs(m.length - tgt[idx[0], 0]) <= tol[idx[0], 0]) & _valid(m, sub, rm[idx[0], 0], 1e-9)
        out.append((idx[0][good], k[good], loop1[idx][good], loop3[idx][good]))
    return tuple(np.concatenate([o[i] for o in out]) for i in range(4))


def _expand(g: FamilyGeometry) -> FamilyGeometry:
    """Add a trailing axis to every field so k of shape (F, P) broadcasts."""
    return FamilyGeometry(**{f: getattr(g, f)[:, None] for f in g.__dataclass_fields__})


def _take2(g: FamilyGeometry, idx) -> FamilyGeometry:
    """Fields of an expanded geometry at 2-D index ``idx`` (row indices only matter)."""
    return FamilyGeometry(**{f: getattr(g, f)[idx[0], 0] for f in g.__dataclass_fields__})


# ---------------------------------------------------------------------------
# Candidates for one query
# ---------------------------------------------------------------------------

def _families(start: Pose, goal: Pose, r1: Sequence[float], r3: Sequence[float]) -> FamilyGeometry:
    n = len(r1)
    s = np.broadcast_to(np.asarray(start, dtype=float), (n, 3))
    e = np.broadcast_to(np.asarray(goal, dtype=float), (n, 3))
    return family_geometry(s, e, np.asarray(r1, dtype=float), np.asarray(r3, dtype=float))


def _family_paths(start: Pose, goal: Pose, length: float, r_min: float, r1: Sequence[float],
                  r3: Sequence[float], grid: int = GRID_POINTS) -> list[Trajectory]:
    """Valid paths of length ``length`` in the families (r1[i], r3[i])."""
    g = _families(start, goal, r1, r3)
    ftol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    fam, ks, l1s, l3s = solve_families(g, length, r_min, ftol, grid)
    paths = []
    for f, k, loop1, loop3 in zip(fam, ks, l1s, l3s):
        gi = g.take(np.array(f))
        m = evaluate(gi, np.array(k), bool(loop1), bool(loop3))
        paths.append(member_trajectory(gi, m, r_min, length))
    return paths


def _dubins_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """Dubins candidates (members of the r_min families) whose length matches exactly."""
    tol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    return [p.to_trajectory(length) for p in dubins_candidates(start, goal, r_min) if abs(p.length - length) <= tol]


def _coincident_paths(start: Pose, length: float, r_min: float) -> list[Trajectory]:
    """A = B: the empty path (length 0) or one full loop of radius length / 2pi."""
    if length == 0.0:
        return [Trajectory("", (), start, start, 0.0, 0.0, r_min, r_min, math.inf, r_min, math.nan, ())]
    radius = length / TWO_PI
    paths = []
    for sign in (1.0, -1.0):
        center = arc_segment(start, sign * radius, 0.0).center
        seg = Segment(sign * radius, center, start, start, TWO_PI, length)
        paths.append(Trajectory(seg.letter, (seg,), start, start, length, length, r_min, sign * radius,
                                math.inf, sign * radius, math.nan, ()))
    return paths


def _is_coincident(start: Pose, goal: Pose, r_min: float) -> bool:
    scale = max(1.0, r_min)
    dth = math.remainder(goal.theta - start.theta, TWO_PI)
    return math.dist(start[:2], goal[:2]) <= 1e-12 * scale and abs(dth) <= 1e-12


def _dedupe(paths: list[Trajectory]) -> list[Trajectory]:
    seen = {}
    for p in paths:
        key = (p.word, tuple(round(s.length, 7) for s in p.segments),
               tuple(None if s.signed_radius is None else round(s.signed_radius, 7) for s in p.segments))
        seen.setdefault(key, p)
    return list(seen.values())


def _paper_key(p: Trajectory) -> tuple:
    peak = max((abs(s.curvature) for s in p.segments), default=0.0)
    return (len(p.changeover_points), round(peak, 12), round(p.max_curvature_jump, 12), p.word, p.r1, p.r3,
            0.0 if math.isnan(p.k) else p.k)


def _smooth_key(p: Trajectory) -> tuple:
    return (-round(p.min_abs_radius, 9), round(p.max_curvature_jump, 12)) + _paper_key(p)


def _reachability_or_raise(start: Pose, goal: Pose, length: float, r_min: float) -> Reachability:
    reach = reachable_lengths(start, goal, r_min)
    if not reach.contains(length):
        raise UnreachableLengthError(length, reach.intervals)
    return reach


def _paper_candidates(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    if _is_coincident(start, goal, r_min):
        return _coincident_paths(start, length, r_min)
    r1 = [s1 * r_min for s1, _ in SIGN_PAIRS]
    r3 = [s3 * r_min for _, s3 in SIGN_PAIRS]
    paths = _dubins_paths(start, goal, length, r_min) + _family_paths(start, goal, length, r_min, r1, r3)
    if not paths:
        paths = _family_paths(start, goal, length, r_min, r1, r3, grid=16 * GRID_POINTS)
    return _dedupe(paths)


def _radius_grid(start: Pose, goal: Pose, length: float, r_min: float, count: int) -> np.ndarray:
    top = max(4.0 * r_min, 0.5 * max(length, math.dist(start[:2], goal[:2])))
    return r_min * np.geomspace(1.0, top / r_min, count)


def _smoothest_candidates(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    paths = _paper_candidates(start, goal, length, r_min)
    if _is_coincident(start, goal, r_min):
        return paths
    radii = _radius_grid(start, goal, length, r_min, 9)
    r1, r3 = [], []
    for s1, s3 in SIGN_PAIRS:
        for m1 in radii:
            for m3 in radii:
                r1.append(s1 * m1)
                r3.append(s3 * m3)
    paths += _family_paths(start, goal, length, r_min, r1, r3, grid=24)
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
        cand = _family_paths(start, goal, length, r_min, trial_r1, trial_r3, grid=24)
        found += cand
        if cand:
            top = min(cand + [current], key=_smooth_key)
            if top is not current:
                current = top
                m1, m3 = abs(top.r1), abs(top.r3)
                continue
        step *= 0.5
    return found


def plan_all(start: object, goal: object, length: float, r_min: float = 1.0,
             objective: str = "paper") -> list[Trajectory]:
    """Every distinct valid path of exactly ``length`` metres the search finds.

    ``paper``: the members of the four families with terminal radii +-r_min
    (plus the matching Dubins paths), ranked by the paper objective.
    ``smoothest``: additionally members with |r1|, |r3| on a grid above
    r_min, ranked by the smoothest objective.  Raises
    :class:`UnreachableLengthError` outside the reachable set,
    :class:`InvalidInputError` on bad input.
    """
    a, b, L, r = _validate(start, goal, length, r_min, objective)
    _reachability_or_raise(a, b, L, r)
    if objective == "paper":
        paths = sorted(_paper_candidates(a, b, L, r), key=_paper_key)
    else:
        paths = sorted(_smoothest_candidates(a, b, L, r), key=_smooth_key)
    if not paths:
        raise PlanningFailure(f"no CCC path of length {L!r} found from {a} to {b} (r_min {r}) although reachable")
    return paths


def plan(start: object, goal: object, length: float, r_min: float = 1.0, objective: str = "paper") -> Trajectory:
    """A CCC path from ``start`` to ``goal`` of exactly ``length`` metres.

    ``start``, ``goal``: (x m, y m, heading rad).  ``r_min``: minimum turning
    radius (m).  ``objective``: ``"paper"`` (terminal radii +-r_min; fewest
    changeovers, then lowest peak curvature, then smallest curvature jump) or
    ``"smoothest"`` (maximise the smallest radius on the path, tie-break
    smallest curvature jump).  At most three segments, G1 joins, every
    |radius| >= r_min.
    """
    return plan_all(start, goal, length, r_min, objective)[0]


__all__ = ["OBJECTIVES", "plan", "plan_all", "problem_scale", "solve_families"]
