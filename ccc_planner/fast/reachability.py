"""The reachable-length class of one pair on Python floats: the float twin of :mod:`ccc_planner.reachability`
(Chen et al.; paper Theorem on maximal reachable lengths, the sets O1-O5).

:func:`classify` is the twin of :func:`ccc_planner.reachability.classify`: from the piece lengths of the pair's
Dubins candidates, the class, the sets O1-O5 and Chen's bounds l1, l2 (metres), with the same tolerances.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from ..families import CANDIDATE_NAMES
from ..geometry import TWO_PI, Pose, coincident
from ..tolerances import ARTEFACT_TOL, EMPTY_MIDDLE_TOL, GE_TOL, SAME_PATH_TOL, TIE_TOL

__all__ = ["Classification", "classify"]


class Classification(NamedTuple):
    """One pair's row of :class:`ccc_planner.reachability.ReachableIntervals`, as Python floats."""

    l1: float
    l2: float
    has_gap: bool
    class_code: int
    sets: tuple[bool, ...]
    shortest_index: int


def classify(start: Pose, goal: Pose, r: float, existing: Sequence[tuple[int, tuple[float, float, float]]]
              ) -> Classification:
    """The class, sets O1-O5 and Chen's l1, l2 of one pair (metres) from the piece lengths of its Dubins
    candidates (``existing``: (index into ``CANDIDATE_NAMES``, pieces) of the words that exist): the steps
    of the vectorised :func:`ccc_planner.reachability.classify` on Python floats (a numpy call costs more than a float
    operation many times over, and one pair needs few operations).  A missing word has no pieces (``nan``)."""
    nan = math.nan
    pieces = [(nan, nan, nan)] * len(CANDIDATE_NAMES)
    for index, lengths in existing:
        pieces[index] = lengths
    totals = [p0 + p1 + p2 for p0, p1, p2 in pieces]
    finite = [math.inf if t != t else t for t in totals]
    scale = max(r, math.hypot(goal.x - start.x, goal.y - start.y))
    l_m = min(finite)
    index = next(i for i, t in enumerate(finite) if t <= l_m + TIE_TOL * scale)
    index = _prefer_csc_over_artefact(pieces, finite, index, l_m, r, scale)
    best = pieces[index]
    path_scale = max(1.0, r, l_m)
    eps = SAME_PATH_TOL * path_scale
    as_csc, two_arc = _two_arc_as_csc(best, index, r, eps)
    as_csc = _one_arc_as_csc(as_csc, index, EMPTY_MIDDLE_TOL * path_scale)
    csc = index < 4 or two_arc
    sets = (_ge(as_csc[0] / r, math.pi), _ge(as_csc[2] / r, math.pi), _ge(as_csc[1], 4.0 * r),
            _ge(_centre_distance(start, goal, -r), 4.0 * r), _ge(_centre_distance(start, goal, r), 4.0 * r))
    sets = tuple(held and csc for held in sets)
    at_start = coincident(start, goal, r)
    in_o = any(sets)
    in_oc = csc and not in_o and not at_start
    class_code = 0 if at_start else (1 if not csc else (2 if in_o else 3))
    if not (in_oc or at_start):
        return Classification(nan, nan, False, class_code, sets, index)
    compressed = [_compressed(i, p, eps) for i, p in enumerate(pieces)]
    short_rows, long_rows = (_LRL_SHORT, _RLR_SHORT), (_LRL_SHORT + 1, _RLR_SHORT + 1)
    # a short CCC word that degenerates into a CSC path is that path, not a CCC; an empty middle arc means the
    # terminal circles coincide (goal on the start's circle): the word is then one circle's arc
    empty_middle = [pieces[i][1] <= EMPTY_MIDDLE_TOL * path_scale for i in short_rows]
    short_totals = []
    for i, empty in zip(short_rows, empty_middle):
        is_csc = empty or any(_same_path(compressed[i], compressed[j], eps) and math.isfinite(totals[j])
                              for j in range(4))
        short_totals.append(-math.inf if totals[i] != totals[i] or is_csc else totals[i])
    l1 = max(max(short_totals), l_m)
    on_circle = any(empty_middle)
    duplicate = [_same_path(compressed[i], compressed[index], eps) for i in range(len(pieces))]
    for j in range(4):
        duplicate[j] = duplicate[j] or (on_circle and totals[j] <= l_m + EMPTY_MIDDLE_TOL * path_scale)
    others = [totals[j] for j in range(4) if not (totals[j] != totals[j] or j == index or duplicate[j])]
    others += [totals[j] for j in long_rows if not (totals[j] != totals[j] or duplicate[j])]
    l2 = min([l_m + TWO_PI * r, *others])
    if at_start:
        l1, l2 = l_m, TWO_PI * r
    return Classification(l1, l2, l1 < l2, class_code, sets, index)


_LRL_SHORT, _RLR_SHORT = CANDIDATE_NAMES.index("LRL_short"), CANDIDATE_NAMES.index("RLR_short")
#: Letter codes of the pieces of every candidate, in ``CANDIDATE_NAMES`` order (as ``_CANDIDATE_CODES``).
_CODES = tuple(tuple("LRS".index(ch) + 1.0 for ch in name[:3]) for name in CANDIDATE_NAMES)


def _ge(value: float, threshold: float) -> bool:
    return value >= threshold * (1.0 - GE_TOL)


def _centre_distance(p: Pose, q: Pose, signed_radius: float) -> float:
    """Distance (metres) between the turning centres of ``signed_radius`` at ``p`` and ``q``."""
    dx = (q.x - p.x) - signed_radius * (math.sin(q.theta) - math.sin(p.theta))
    dy = (q.y - p.y) + signed_radius * (math.cos(q.theta) - math.cos(p.theta))
    return math.hypot(dx, dy)


def _compressed(index: int, pieces: tuple[float, float, float], eps: float
                ) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(letter codes, lengths) of the pieces of candidate ``index`` longer than ``eps`` (metres), in order,
    padded with zeros to three (as ``ccc_planner.reachability._compressed``; a missing word has none)."""
    kept = [(code, p) for code, p in zip(_CODES[index], pieces) if p > eps]
    codes, lengths = zip(*(kept + [(0.0, 0.0)] * (3 - len(kept))))
    return codes, lengths


def _same_path(a: tuple, b: tuple, eps: float) -> bool:
    """Whether two compressed candidates are the very same path: same letters, lengths within ``eps``."""
    return a[0] == b[0] and all(abs(x - y) <= eps for x, y in zip(a[1], b[1]))


def _prefer_csc_over_artefact(pieces: list, totals: list[float], index: int, l_m: float, r: float,
                                scale: float) -> int:
    """``ccc_planner.reachability._prefer_csc_over_artefact`` of one pair (``totals``: ``inf`` for missing words)."""
    if index < 4 or not pieces[index][1] < math.pi * r * (1 - ARTEFACT_TOL):
        return index
    near = [j for j in range(4) if totals[j] <= l_m + ARTEFACT_TOL * scale]
    return near[0] if near else index


def _one_arc_as_csc(pieces: tuple[float, float, float], index: int, empty: float) -> tuple[float, float, float]:
    """``ccc_planner.reachability._one_arc_as_csc`` of one pair."""
    if not (index < 2 and pieces[1] <= empty):
        return pieces
    total = pieces[0] + pieces[2]
    return (total, 0.0, 0.0) if pieces[0] >= pieces[2] else (0.0, 0.0, total)


def _two_arc_as_csc(best: tuple[float, float, float], index: int, r: float, eps: float
                      ) -> tuple[tuple[float, float, float], bool]:
    """``ccc_planner.reachability._two_arc_as_csc`` of one pair."""
    first_empty, last_empty = best[0] <= eps, best[2] <= eps
    if not (index >= 4 and best[1] < math.pi * r * (1 - ARTEFACT_TOL) and (first_empty or last_empty)):
        return best, False
    return ((best[1], 0.0, best[2]) if first_empty else (best[0], 0.0, best[1])), True
