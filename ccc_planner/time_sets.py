"""Closed-interval algebra of arrival times (seconds) for fleets (issue 12).

A vehicle's reachable-length set (Chen et al.; the paper's Theorem on maximal reachable lengths) is
``[l_m, inf)`` or ``[l_m, l1] u [l2, inf)`` (with ``l1 = l_m`` for coincident poses: an isolated
point).  In time, for speed ``v`` and arrival offset ``d``, it is ``[a, inf)`` minus at most one
*open* gap ``(b, c)``: ``a = l_m / v - d``, ``b = l1 / v - d``, ``c = l2 / v - d``.  The common
arrival times of a fleet are then ``[max a, inf)`` minus the union of every vehicle's gap, which
:func:`common_times` computes vectorised (sort the gaps, merge overlapping ones, keep what lies
between).  Intervals are tuples ``(lo, hi)`` with ``hi = inf`` for the unbounded one; ``lo == hi``
is an isolated point.  No tolerance is applied: closed sets are intersected exactly in floats.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Interval = tuple[float, float]


def common_times(first: np.ndarray, gap_lo: np.ndarray, gap_hi: np.ndarray, earliest: float = -math.inf,
                 latest: float = math.inf) -> tuple[Interval, ...]:
    """``[max(first), inf) n [earliest, latest]`` minus the open gaps ``(gap_lo[i], gap_hi[i])`` (seconds).

    ``first``: every member's earliest time (N,); ``gap_lo``, ``gap_hi``: the gaps of the members that
    have one (M,), each with ``gap_lo < gap_hi``.  Returns the sorted, disjoint closed intervals
    (possibly isolated points, where two open gaps touch or the window meets a gap's end).
    """
    lower = max(float(np.max(first)), earliest) if len(first) else earliest
    order = np.argsort(gap_lo, kind="stable")
    lo, hi = np.asarray(gap_lo, dtype=float)[order], np.asarray(gap_hi, dtype=float)[order]
    if lo.size:
        reach = np.maximum.accumulate(hi)  # right end of the union so far
        new = np.r_[True, lo[1:] >= reach[:-1]]  # open gaps that only touch leave their common end
        starts = np.flatnonzero(new)
        merged_lo = lo[starts]
        merged_hi = reach[np.r_[starts[1:] - 1, lo.size - 1]]
    else:
        merged_lo = merged_hi = np.empty(0)
    piece_lo = np.maximum(np.r_[-math.inf, merged_hi], lower)
    piece_hi = np.minimum(np.r_[merged_lo, math.inf], latest)
    keep = piece_lo <= piece_hi
    return tuple(zip(piece_lo[keep].tolist(), piece_hi[keep].tolist()))


def nearest_time(intervals: Sequence[Interval], desired: float) -> float | None:
    """The point of ``intervals`` nearest to ``desired`` (seconds; ``desired`` itself when inside);
    between two equally near points the later one.  ``None`` for the empty set."""
    best: float | None = None
    for lo, hi in intervals:
        point = min(max(desired, lo), hi)
        if best is None or abs(point - desired) <= abs(best - desired):  # sorted: ties go to the later one
            best = point
    return best


def contains(intervals: Sequence[Interval], time: float) -> bool:
    """Whether ``time`` (seconds) lies in one of the closed ``intervals`` (exactly, no tolerance)."""
    return any(lo <= time <= hi for lo, hi in intervals)


def clipped(intervals: Sequence[Interval], earliest: float, latest: float) -> tuple[Interval, ...]:
    """``intervals`` intersected with the window ``[earliest, latest]`` (seconds)."""
    out = ((max(lo, earliest), min(hi, latest)) for lo, hi in intervals)
    return tuple((lo, hi) for lo, hi in out if lo <= hi)
