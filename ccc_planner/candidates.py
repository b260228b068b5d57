"""Candidate paths of one query: family members, Dubins paths with loops, coincident poses (paper Section 6).

* :func:`family_paths`: the members of given families (r1, r3) of a length (the k-parametrised CCC family of
  each, paper Section 4; root-found by :mod:`.search`);
* :func:`dubins_paths`: the Dubins paths of the length, and those of at most two pieces plus a full loop of
  radius r_min (Chen et al.'s bound ``l2 = l_m + 2 pi r_min``);
* :func:`wide_loop_paths`: a Dubins path plus one full loop wider than r_min (every length above l2);
* :func:`coincident_paths`, :func:`nearly_coincident_paths`: start = goal, the empty path or one full loop;
* :func:`varied_radius_paths`: members with |r1|, |r3| above r_min (the paper's variation of r1 and r3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .ccc import FamilyGeometry, assemble, family_geometry, member_trajectories
from .dubins import DubinsPath, dubins_candidates
from .families import SIGN_PAIRS
from .geometry import TWO_PI, Pose, Segment, Trajectory, arc_segment
from .search import FINE_GRID_POINTS, GRID_POINTS, solve_families
from .tolerances import CURVATURE_LIMIT_SLACK, LENGTH_TOL, problem_scale

__all__ = ["coincident_paths", "dedupe", "dubins_paths", "family_paths", "nearly_coincident_paths",
           "varied_radius_paths", "wide_loop_paths"]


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
    found, m = solve_families(g, length, r_min, ftol, grid, near_poles=grid >= FINE_GRID_POINTS)
    sub = g.take(found.family)
    return member_trajectories(sub, m, np.arange(found.family.size), [r_min] * found.family.size,
                                [length] * found.family.size)


def dubins_paths(start: Pose, goal: Pose, length: float, r_min: float,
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


def wide_loop_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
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


def coincident_paths(start: Pose, length: float, r_min: float) -> list[Trajectory]:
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


def nearly_coincident_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """Start and goal equal to within 5e-10 of the scale: the k-parametrisation is chaotic there
    (d(o1, o3) ~ 1e-10), but the coincident paths end within the length tolerance of the goal."""
    scale = problem_scale(start, goal, length, r_min)
    close = math.dist(start[:2], goal[:2]) <= 5 * LENGTH_TOL * scale
    aligned = abs(math.remainder(goal.theta - start.theta, TWO_PI)) <= 5 * LENGTH_TOL * scale / r_min
    if not (close and aligned) or 0.0 < length < TWO_PI * r_min * (1 - LENGTH_TOL):
        return []
    return [p._replace(goal=goal) for p in coincident_paths(start, length, r_min)]


def _radius_grid(start: Pose, goal: Pose, length: float, r_min: float, count: int) -> np.ndarray:
    top = max(4.0 * r_min, 0.5 * max(length, math.dist(start[:2], goal[:2])))
    return r_min * np.geomspace(1.0, top / r_min, count)


def varied_radius_paths(start: Pose, goal: Pose, length: float, r_min: float, count: int = 9) -> list[Trajectory]:
    """Members with |r1|, |r3| on a geometric grid from r_min up (paper: variation of r1 and r3)."""
    radii = _radius_grid(start, goal, length, r_min, count)
    r1, r3 = [], []
    for s1, s3 in SIGN_PAIRS:
        for m1 in radii:
            for m3 in radii:
                r1.append(s1 * m1)
                r3.append(s3 * m3)
    return family_paths(start, goal, length, r_min, r1, r3, grid=24)


def dedupe(paths: list[Trajectory]) -> list[Trajectory]:
    seen = {}
    for p in paths:
        key = (p.word, tuple(round(s.length, 7) for s in p.segments),
               tuple(None if s.signed_radius is None else round(s.signed_radius, 7) for s in p.segments))
        seen.setdefault(key, p)
    return list(seen.values())
