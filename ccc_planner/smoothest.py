"""The smoothest objective: the path of a length with the largest smallest radius (paper Section 6, Theorem on
maximal reachable lengths).

A path whose curvature is bounded by 1/rho2 is bounded by 1/rho1 for rho1 < rho2, so the reachable sets shrink
as the minimum radius grows: :func:`largest_radius` finds the largest rho >= r_min whose reachable set still
holds the length, and :func:`smoothest_path` the path of that length with all radii >= rho.  The paper's
theorems give, for every length of the set, a CCC path whose radii are all >= rho, so no CCC path of the length
has a larger smallest radius.  Ranked by :func:`ccc_planner.objectives.smooth_key`.
"""

from __future__ import annotations

import math

from .candidates import dedupe, dubins_paths, family_paths, varied_radius_paths
from .choice import choose_path, paper_candidates
from .errors import PlanningFailure
from .geometry import TWO_PI, Pose, Trajectory, identical_poses
from .objectives import smooth_key
from .reachability import (
    reachable_intervals_of,
    reachable_lengths_and_candidates,
    snap_length,
    uncached_reachable_lengths,
)
from .tolerances import (
    HEADING_TOL_FLOOR,
    LENGTH_TOL,
    RADIUS_BRACKET_TOL,
    RADIUS_DEPTH_TOL,
    RADIUS_PROBE_STEP,
    problem_scale,
)

__all__ = ["LARGEST_RADIUS_FACTOR", "largest_radius", "largest_radius_paths", "smoothest_candidates", "smoothest_path"]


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
    # hand-written Illinois, not scipy's find_root/brentq: measurably faster here, and it keeps the reachable end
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


def smoothest_path(start: Pose, goal: Pose, length: float, r_min: float, radius: float | None = None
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
    dubins = dubins_paths(start, goal, target, radius, candidates)
    try:
        path = min(dubins, key=smooth_key) if dubins else choose_path(start, goal, target, radius, candidates)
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


def largest_radius_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """The path of :func:`smoothest_path` (one radius rho >= r_min throughout), if any: the last resort where the
    +-r_min families are ill-conditioned, e.g. a goal 2e-9 m from the start with a near-full loop l_m
    (d(o1, o3) ~ 1e-9 m), so that no member of a length just above l_m is found."""
    radius = largest_radius(start, goal, length, r_min)
    if radius is None or radius <= r_min:  # the search at r_min itself is what just failed (and would recurse)
        return []
    path = smoothest_path(start, goal, length, r_min, radius)
    return [] if path is None else [path]


def smoothest_candidates(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """Every distinct candidate of ``length`` metres for the smoothest objective (:func:`ccc_planner.solver.plan_all`):
    the paper's candidates, the :func:`smoothest_path`, members with |r1|, |r3| on a grid above r_min and a local
    refinement around the best of them."""
    paths = paper_candidates(start, goal, length, r_min)
    if identical_poses(start, goal, r_min):
        return paths
    best = smoothest_path(start, goal, length, r_min)
    paths += [] if best is None else [best]
    paths += varied_radius_paths(start, goal, length, r_min)
    if paths:
        best = min(paths, key=smooth_key)
        paths += _refine_smoothest(start, goal, length, r_min, best)
    return dedupe(paths)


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
            top = min(cand + [current], key=smooth_key)
            if top is not current:
                current = top
                m1, m3 = abs(top.r1), abs(top.r3)
                continue
        step *= 0.5
    return found
