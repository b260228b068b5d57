"""Stable replans: the objective ``nearest`` (keep the previous path's family, else the nearest candidate).

A replan starts from a point on (or near) the previous path.  The previous path's *remainder* is that path
from its point closest to the new start onward (:func:`remainder`).  The remainder of a CCC path from a
point on its first arc is a member of the same family (r1, r3 and the hyperbola of o2 do not change, so
neither does k); from a point on its middle arc it is the CC path at k_a of the family (Lemma on jump
discontinuities).  :func:`plan_nearest`

1. keeps the previous path's *family* -- the signs of r1, r3 (its terminal radii) and the branch of the
   hyperbola k lies on (right: k in [-pi/2, pi/2), left: [pi/2, 3pi/2)) -- whenever that family, from the new
   start, has a member of the new length with |r2| >= r_min: the member at the remainder's k itself when its
   length is the new length (so with no disturbance a replan returns the remainder), else the member of the
   new length on that branch nearest to the remainder;
2. otherwise takes the candidate of :func:`ccc_planner.solver.plan_all` nearest to the remainder.

"Nearest" is the symmetric Hausdorff distance between the two paths' point sets (:func:`hausdorff_distance`:
the exact distance to the other path of points sampled every ``HAUSDORFF_SAMPLES``-th of the longer path, plus
the changeover points and ends, both ways), ties to the first in ``plan_all``'s order.
"""

from __future__ import annotations

import math

import numpy as np

from . import families
from .ccc import assemble, family_geometry, jump_parameters, member_path
from .continuation import reachable_interval
from .errors import InvalidInputError, PlanningFailure
from .fast import ccc as fast_ccc
from .fast import search as fast_search
from .geometry import TWO_PI, Pose, Segment, Trajectory, arc_segment, straight_segment
from .sampling import sample_trajectory
from .solver import plan_all
from .tolerances import LENGTH_TOL, problem_scale

__all__ = ["HAUSDORFF_SAMPLES", "closest_point", "distances_to_path", "family_of", "hausdorff_distance",
           "plan_nearest", "remainder", "same_family_member"]

#: Samples along the longer path for :func:`hausdorff_distance` (its error is at most half a sample spacing).
HAUSDORFF_SAMPLES = 400
#: Uniform cut points of the k-circle for the family search of a replan (besides k_a, k_b, |r2| = r_min).
REPLAN_GRID_POINTS = 16
#: Each sign change of l(k) - L is cut into this many sub-brackets before root-finding.
REPLAN_SUBDIVISIONS = 4
#: A member is the remainder when its length and changeover points agree to this fraction of the scale.
SAME_MEMBER_TOL = 1e-9


def _closest_on_segment(seg: Segment, x: float, y: float) -> tuple[float, float]:
    """(distance m, arc length s m along ``seg``) of the point of ``seg`` closest to (x, y)."""
    if seg.signed_radius is None:
        ux, uy = math.cos(seg.start.theta), math.sin(seg.start.theta)
        s = min(max((x - seg.start.x) * ux + (y - seg.start.y) * uy, 0.0), seg.length)
        return math.hypot(seg.start.x + s * ux - x, seg.start.y + s * uy - y), s
    cx, cy = seg.center  # type: ignore[misc]
    r = seg.signed_radius
    swept = math.copysign(1.0, r) * (math.atan2(y - cy, x - cx) - math.atan2(seg.start.y - cy, seg.start.x - cx))
    swept %= TWO_PI
    options = [0.0, seg.length] + ([abs(r) * swept] if abs(r) * swept <= seg.length else [])
    best = min(options, key=lambda s: math.hypot(seg.pose_at(s).x - x, seg.pose_at(s).y - y))
    point = seg.pose_at(best)
    return math.hypot(point.x - x, point.y - y), best


def closest_point(path: Trajectory, point: tuple[float, float]) -> tuple[int, float, float]:
    """``(segment index, arc length s m into it, distance m)`` of the point of ``path`` closest to ``point``
    (the first along the path on a tie; ``(0, 0, distance to the start)`` for the empty path)."""
    x, y = float(point[0]), float(point[1])
    best = (0, 0.0, math.hypot(path.start.x - x, path.start.y - y))
    for i, seg in enumerate(path.segments):
        distance, s = _closest_on_segment(seg, x, y)
        if distance < best[2]:
            best = (i, s, distance)
    return best


def remainder(path: Trajectory, point: tuple[float, float]) -> Trajectory:
    """The part of ``path`` from its point closest to ``point`` (x m, y m) to its end, as a path (its start is
    that point with the path's heading there; ``r1``, ``r2``, ``r3``, ``k`` as ``path``'s)."""
    index, s, _ = closest_point(path, point)
    if not path.segments:
        return path
    seg = path.segments[index]
    here = seg.pose_at(s)
    rest = seg.length - s
    if seg.signed_radius is None:
        first = straight_segment(here, rest)
    else:
        first = arc_segment(here, seg.signed_radius, max(seg.angle - s / abs(seg.signed_radius), 0.0))
    first = first._replace(end=seg.end)  # the same end pose as the path (no round-off of the cut)
    pieces = ([first] if rest > 0.0 else []) + list(path.segments[index + 1:])
    return assemble(pieces, here, path.goal, math.fsum(p.length for p in pieces), path.r_min, path.r1, path.r2,
                    path.r3, path.k)


def distances_to_path(points: np.ndarray, path: Trajectory) -> np.ndarray:
    """Exact distance (metres) from each of ``points`` (N, 2) to the point set of ``path`` (vectorised: per
    piece, the radial foot on an arc when it lies within the arc, else the nearer end; the clamped foot on a
    straight)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    best = np.hypot(points[:, 0] - path.start.x, points[:, 1] - path.start.y)
    for seg in path.segments:
        if seg.signed_radius is None:
            ux, uy = math.cos(seg.start.theta), math.sin(seg.start.theta)
            t = np.clip((points[:, 0] - seg.start.x) * ux + (points[:, 1] - seg.start.y) * uy, 0.0, seg.length)
            d = np.hypot(seg.start.x + t * ux - points[:, 0], seg.start.y + t * uy - points[:, 1])
        else:
            cx, cy = seg.center  # type: ignore[misc]
            dx, dy = points[:, 0] - cx, points[:, 1] - cy
            start_angle = math.atan2(seg.start.y - cy, seg.start.x - cx)
            swept = np.mod(math.copysign(1.0, seg.signed_radius) * (np.arctan2(dy, dx) - start_angle), TWO_PI)
            ends = np.minimum(np.hypot(points[:, 0] - seg.start.x, points[:, 1] - seg.start.y),
                              np.hypot(points[:, 0] - seg.end.x, points[:, 1] - seg.end.y))
            d = np.where(swept <= seg.angle, np.abs(np.hypot(dx, dy) - abs(seg.signed_radius)), ends)
        best = np.minimum(best, d)
    return best


def hausdorff_distance(a: Trajectory, b: Trajectory) -> float:
    """Symmetric Hausdorff distance (metres) between the point sets of two paths: the exact distance to the
    other path (:func:`distances_to_path`) of points of each, sampled every ``1 / HAUSDORFF_SAMPLES`` of the
    longer path and at the changeover points and ends (so it can miss the true value by at most how much the
    distance changes over half a sample spacing)."""
    step = max(a.length, b.length, 1e-300) / HAUSDORFF_SAMPLES
    pa, pb = (np.column_stack([sm.x, sm.y]) for sm in (sample_trajectory(a, step), sample_trajectory(b, step)))
    return float(max(distances_to_path(pa, b).max(), distances_to_path(pb, a).max()))


def family_of(path: Trajectory) -> tuple[float, float, str] | None:
    """The family of a CCC member: (sign r1, sign r3, ``"right"`` or ``"left"`` branch of k), or ``None`` when
    the path carries no k (a Dubins or looped path)."""
    if not math.isfinite(path.k):
        return None
    branch = "right" if -0.5 * math.pi <= path.k < 0.5 * math.pi else "left"
    return math.copysign(1.0, path.r1), math.copysign(1.0, path.r3), branch


def _branch(k: float) -> str:
    return "right" if -0.5 * math.pi <= (k + 0.5 * math.pi) % TWO_PI - 0.5 * math.pi < 0.5 * math.pi else "left"


def _at(f: fast_ccc.FamilyGeometry, k: float, loop1: bool, loop3: bool) -> fast_ccc.FamilyMember:
    pole = min(families.POLES, key=lambda p: abs(k - p))
    return fast_ccc.evaluate(f, 0, pole, k - pole, loop1, loop3)


def _same_pieces(p: Trajectory, q: Trajectory, tol: float) -> bool:
    """Whether two paths have the same pieces: lengths and end points within ``tol`` metres."""
    return len(p.segments) == len(q.segments) and all(
        abs(s.length - t.length) <= tol and math.hypot(s.end.x - t.end.x, s.end.y - t.end.y) <= tol
        for s, t in zip(p.segments, q.segments))


def _remainder_k(f: fast_ccc.FamilyGeometry, rest: Trajectory, k_ref: float, r_min: float, tol: float
                 ) -> tuple[float, bool, bool]:
    """The k (radians) and loop flags of the member of ``f`` that is the remainder ``rest``: the previous k
    (new start on the first arc), k_a (on the middle arc) or k_b; ``k_ref`` when none is."""
    g = family_geometry(np.array(f[:3], dtype=float), np.array(f[3:6], dtype=float), np.array(f.r1),
                        np.array(f.r3))
    k_a, k_b = (float(k) for k in jump_parameters(g))
    first_angle = rest.segments[0].angle if rest.segments and rest.segments[0].signed_radius == f.r1 else 0.0
    last_angle = rest.segments[-1].angle if rest.segments and rest.segments[-1].signed_radius == f.r3 else 0.0
    loop1, loop3 = first_angle > math.pi, last_angle > math.pi
    for k in (k_ref, k_a, k_b):
        if math.isfinite(k):
            m = _at(f, k, loop1, loop3)
            if abs(m.length - rest.length) <= tol and _same_pieces(
                    member_path(fast_ccc.path_row(f, m), r_min, m.length), rest, tol):
                return k, loop1, loop3
    return k_ref, loop1, loop3


def same_family_member(start: Pose, goal: Pose, length: float, r_min: float, reference: Trajectory
                       ) -> Trajectory | None:
    """The member of ``reference``'s family (:func:`family_of`) from ``start`` to ``goal`` of ``length``
    metres with |r2| >= r_min nearest to the reference's remainder from ``start``, or ``None`` if the family
    has none (validated inputs, ``length`` reachable)."""
    family = family_of(reference)
    if family is None or min(abs(reference.r1), abs(reference.r3)) < r_min * (1.0 - 1e-12):
        return None
    rest = remainder(reference, start[:2])
    scale = problem_scale(start, goal, length, r_min)
    ftol = LENGTH_TOL * scale
    f = fast_ccc.family_geometry(start, goal, reference.r1, reference.r3)
    if not f.exists:
        return None
    k0, loop1, loop3 = _remainder_k(f, rest, reference.k, r_min, SAME_MEMBER_TOL * scale)
    branch = _branch(k0)
    m = _at(f, k0, loop1, loop3)
    if fast_search.is_candidate(f, m, length, r_min, ftol) and fast_search.is_well_formed(f, m, ftol):
        return member_path(fast_ccc.path_row(f, m), r_min, length)  # no change of length: the remainder itself
    grid = np.linspace(-0.5 * math.pi, 1.5 * math.pi, REPLAN_GRID_POINTS + 1).tolist()
    fractions = (np.arange(1, REPLAN_SUBDIVISIONS) / REPLAN_SUBDIVISIONS).tolist()
    found = [member for _, member in fast_search.solve_families([f], length, r_min, ftol,
                                                                 sorted(set(grid) | set(families.POLES)), fractions)]
    paths = [member_path(fast_ccc.path_row(f, member), r_min, length) for member in found
             if _branch(member.k) == branch and fast_search.is_well_formed(f, member, ftol)]
    if len(paths) <= 1:
        return paths[0] if paths else None
    return min(paths, key=lambda p: (hausdorff_distance(p, rest), p.k))


def plan_nearest(start: object, goal: object, length: float, r_min: float = 1.0,
                 reference: Trajectory | None = None) -> Trajectory:
    """A path of exactly ``length`` metres from ``start`` to ``goal`` that keeps ``reference``'s family
    whenever it can (:func:`same_family_member`), else the :func:`~ccc_planner.solver.plan_all` candidate
    nearest (:func:`hausdorff_distance`) to ``reference``'s :func:`remainder` from ``start``.  ``reference``:
    the previous path (a :class:`Trajectory`).  Raises :class:`InvalidInputError` (also for a missing or
    malformed reference), :class:`UnreachableLengthError`, :class:`PlanningFailure`."""
    if not isinstance(reference, Trajectory):
        raise InvalidInputError("reference", reference, "the objective 'nearest' needs the previous path (a "
                                                        "Trajectory) as reference")
    a, b, target, r, _, _ = reachable_interval(start, goal, length, r_min)
    desired = float(length)
    kept = same_family_member(a, b, target, r, reference)
    if kept is not None:
        return kept._replace(desired_length=desired)
    rest = remainder(reference, a[:2])
    candidates = plan_all(a, b, desired, r)
    if not candidates:
        raise PlanningFailure(f"no CCC path of length {desired!r} found from {a} to {b} (r_min {r!r})")
    return min(candidates, key=lambda p: hausdorff_distance(p, rest))
