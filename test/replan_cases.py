"""Helpers of the replanning tests and of bench/replan_bench.py, independent of ccc_planner/replanning.py's search:
the pose at an arc length of a path, and whether a path's CCC family reaches a length."""

from __future__ import annotations

import math

import numpy as np

from ccc_planner.ccc import family_geometry, member_lengths, middle_curvature
from ccc_planner.geometry import Trajectory
from ccc_planner.replanning import family_of

#: Points of the grid :func:`family_reaches` lays on a family's branch.
BRANCH_GRID = 4000


def point_on(path: Trajectory, s: float) -> tuple[float, float, float]:
    """The pose ``s`` metres along ``path`` (walks the segments)."""
    for seg in path.segments:
        if s <= seg.length:
            p = seg.pose_at(s)
            return (p.x, p.y, p.theta)
        s -= seg.length
    return tuple(path.end_pose)


def family_reaches(start, goal, length: float, r_min: float, reference: Trajectory) -> bool:
    """Whether ``reference``'s CCC family from ``start`` to ``goal`` has a member of ``length`` (m) with
    |r2| >= ``r_min``: a sign change of l(k) - length between neighbours of a ``BRANCH_GRID``-point grid on the
    branch, for the reference's terminal radii (jumps of 2 pi |r| between neighbours are no crossing). False for
    a path of no CCC family or a family without a member here."""
    family = family_of(reference)
    if family is None:
        return False
    g = family_geometry(np.array(start), np.array(goal), np.array(reference.r1), np.array(reference.r3))
    if not bool(g.exists):
        return False
    lo = -0.5 * math.pi if family[2] == "right" else 0.5 * math.pi
    k = np.linspace(lo, lo + math.pi, BRANCH_GRID + 2)[1:-1]
    lengths = member_lengths(g, k)[0]
    ok = (middle_curvature(g, k) * r_min <= 1.0 + 1e-12) & np.isfinite(lengths)
    f = lengths - length
    change = ok[:-1] & ok[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) <= 0)
    change &= np.abs(lengths[1:] - lengths[:-1]) < math.pi * min(abs(reference.r1), abs(reference.r3))
    return bool(change.any())
