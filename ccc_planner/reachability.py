"""Reachable-length set between two oriented points (Chen et al.; paper Theorem "maximal reachable lengths").

With ``Lambda_m`` the Dubins shortest path (length ``l_m``) from A to B and
``eta``, ``zeta`` the **angles** of its first and last arcs, ``d`` its straight's
length (paper eq. for the sets O1-O5):

* O1: CSC with ``eta >= pi``;  O2: CSC with ``zeta >= pi``;  O3: CSC with ``d >= 4 r_min``;
* O4: CSC with ``d(c^r_A, c^r_B) >= 4 r_min`` (right-turn circle centres);
* O5: CSC with ``d(c^l_A, c^l_B) >= 4 r_min`` (left-turn circle centres);
* O = O1 u ... u O5, Oc = CSC pairs not in O; CCC pairs are in neither.

Reachable lengths (metres):

* ``"CCC"`` and ``"O"``: ``[l_m, inf)``;
* ``"Oc"``: ``[l_m, l1] u [l2, inf)`` with ``l1 = max{l^s_LRL, l^s_RLR}`` and
  ``l2 = min{l_m + 2 pi r_min, l^l_LRL, l^l_RLR, CSC lengths without the shortest word}``
  (only the one shortest word is dropped; missing words are skipped). A word
  whose path degenerates to the *very same path* as the shortest (e.g. goal
  straight ahead: LSL and RSR are both the bare straight) is that path, not an
  anti-parallel CSC path of Chen's lemma, so it is dropped too -- a perturbed
  pair has the gap, and no CCC path fills it.  A pair whose short CCC word has an
  empty middle arc (goal on the start's circle, to ``EMPTY_MIDDLE_TOL``) keeps
  that pair's gap in both bounds: the short words leave l1, and CSC words as long
  as ``l_m`` to the same tolerance leave l2.  When ``l1 >= l2`` there is no
  gap and the set is ``[l_m, inf)``;
* ``"coincident"`` (A = B to within ``COINCIDENT_TOL``; ``l_m`` is 0 or round-off):
  ``{l_m} u [2 pi r_min, inf)``; ``l1 = l_m`` and
  ``l2 = 2 pi r_min`` are reported as the bounds of the gap.

Every ``>=`` test above is made with a relative tolerance ``GE_TOL`` (1e-12):
``x >= t`` is taken as ``x >= t * (1 - GE_TOL)``, so boundary cases computed with
round-off land in the larger, gap-free set.

One pair (:func:`reachable_lengths`) is classified on floats by the twin :mod:`ccc_planner.fast.reachability`
(:mod:`ccc_planner.fast.dubins` for its Dubins candidates); N pairs (:func:`reachable_intervals`) vectorised,
by :func:`classify`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .dubins import (
    DubinsPath,
    candidate_pieces,
    dubins_scale,
    paths_of_pieces,
    pick_shortest,
    validated_arrays,
)
from .families import CANDIDATE_NAMES
from .fast import dubins as fast_dubins
from .fast import reachability as fast_reachability
from .fast.reachability import Classification
from .geometry import (
    TWO_PI,
    Pose,
    as_pose,
    check_supported,
    check_supported_rows,
    coincident_np,
    positive_finite,
)
from .tolerances import (
    ACCEPT_TOL,
    ARTEFACT_TOL,
    EMPTY_MIDDLE_TOL,
    GE_TOL,
    SAME_PATH_TOL,
)

SET_NAMES: tuple[str, ...] = ("O1", "O2", "O3", "O4", "O5")
#: Class codes of the vectorised API.
CLASS_NAMES: tuple[str, ...] = ("coincident", "CCC", "O", "Oc")


@dataclass(frozen=True)
class Reachability:
    """The set of lengths (metres) of curvature-bounded paths from ``start`` to ``goal``.

    Attributes:
        reachability_class: ``"O"``, ``"Oc"``, ``"CCC"`` or ``"coincident"``.
        sets: which of ``"O1"`` .. ``"O5"`` hold (empty unless the shortest path is CSC).
        shortest: the Dubins shortest path.
        l_m: its length in metres.
        l1, l2: Chen's bounds in metres (``None`` for the classes ``"O"`` and ``"CCC"``).
        intervals: closed intervals ``(lo, hi)`` in metres, sorted and disjoint; ``hi = inf`` for the last.
        r_min: turning radius in metres.
    """

    reachability_class: str
    sets: tuple[str, ...]
    shortest: DubinsPath
    l_m: float
    l1: float | None
    l2: float | None
    intervals: tuple[tuple[float, float], ...]
    r_min: float

    @property
    def has_gap(self) -> bool:
        """True when some lengths above ``l_m`` are unreachable."""
        return len(self.intervals) > 1

    def contains(self, length: float, tol: float = ACCEPT_TOL) -> bool:
        """Whether ``length`` (metres) is reachable, within ``tol`` relative to ``max(1, length, r_min)``."""
        return intervals_contain(self.intervals, length, self.r_min, tol)

    def nearest_below(self, length: float) -> float | None:
        """The largest reachable length <= ``length`` (metres), or ``None``."""
        below = [min(hi, length) for lo, hi in self.intervals if lo <= length]
        return max(below) if below else None

    def nearest_above(self, length: float) -> float | None:
        """The smallest reachable length >= ``length`` (metres); every length above ``l_m`` has one."""
        above = [max(lo, length) for lo, hi in self.intervals if hi >= length]
        return min(above) if above else None

    def to_dict(self) -> dict:
        """JSON-ready dictionary (``hi = None`` for the unbounded interval)."""
        return {
            "class": self.reachability_class,
            "sets": list(self.sets),
            "shortest": {"word": self.shortest.word, "length": self.shortest.length},
            "l1": self.l1,
            "l2": self.l2,
            "reachable": [[lo, None if math.isinf(hi) else hi] for lo, hi in self.intervals],
        }


def reachable_lengths(start: Pose, goal: Pose, r_min: float = 1.0) -> Reachability:
    """The reachable-length set of Chen et al. for the pair ``(start, goal)``.

    Computed by :func:`reachable_intervals` for this one pair, so the scalar and
    vectorised answers agree (``l_m`` is the fsum of the shortest path's pieces).

    Args:
        start, goal: poses ``(x m, y m, heading rad)``.
        r_min: minimum turning radius in metres (> 0).

    Raises:
        InvalidInputError: a NaN / infinite coordinate, ``r_min <= 0``, or a problem outside the supported
            range (:func:`ccc_planner.geometry.check_supported`).
    """
    start, goal = as_pose(start, "start"), as_pose(goal, "goal")
    r_min = positive_finite(r_min, "r_min")
    check_supported(start, goal, r_min)
    return reachable_lengths_and_candidates(start, goal, r_min)[0]


#: Pairs whose reachable sets are kept (least recently used out): a node replanning one start and goal for
#: new desired lengths (arrival times) computes the set once.
REACHABILITY_CACHE_SIZE = 64


def reachable_lengths_and_candidates(start: Pose, goal: Pose, r_min: float
                                     ) -> tuple[Reachability, tuple[DubinsPath, ...]]:
    """:func:`reachable_lengths` of validated input, with the Dubins candidates it was computed from.

    Cached per exact input (signs of zeros included: ``-0.0 == 0.0`` but may round differently)."""
    signs = tuple(math.copysign(1.0, v) for v in (*start, *goal))
    return _cached_reachable_lengths(tuple(start), tuple(goal), r_min, signs)


@functools.lru_cache(maxsize=REACHABILITY_CACHE_SIZE)
def _cached_reachable_lengths(start: tuple, goal: tuple, r_min: float, signs: tuple
                              ) -> tuple[Reachability, tuple[DubinsPath, ...]]:
    return uncached_reachable_lengths(Pose(*start), Pose(*goal), r_min)


def uncached_reachable_lengths(start: Pose, goal: Pose, r_min: float
                               ) -> tuple[Reachability, tuple[DubinsPath, ...]]:
    """:func:`reachable_lengths` of validated input and its Dubins candidates, not cached (for searches over
    r_min that would only flush the cache)."""
    pieces = fast_dubins.candidate_pieces(start, goal, r_min)
    candidates = tuple(paths_of_pieces(pieces, start, goal, r_min))
    classification = fast_reachability.classify(start, goal, r_min, pieces)
    return _reachability_of(start, goal, r_min, classification, candidates), candidates


def reachable_intervals_of(start: Pose, goal: Pose, r_min: float) -> tuple[tuple[float, float], ...]:
    """``reachable_lengths(start, goal, r_min).intervals`` (metres) of validated input, without the
    :class:`Reachability` and its Dubins paths (a search over r_min asks for thousands)."""
    pieces = fast_dubins.candidate_pieces(start, goal, r_min)
    v = fast_reachability.classify(start, goal, r_min, pieces)
    return _class_intervals(math.fsum(dict(pieces)[v.shortest_index]), v, r_min)


def _class_intervals(l_m: float, v: Classification, r_min: float) -> tuple[tuple[float, float], ...]:
    """The set (metres) of a classified pair with shortest length ``l_m``: [l_m, inf) but for the classes
    with a gap (see :func:`length_intervals`)."""
    if CLASS_NAMES[v.class_code] not in ("coincident", "Oc"):
        return ((l_m, math.inf),)
    return length_intervals(l_m, v.l1, v.l2, v.has_gap, CLASS_NAMES[v.class_code] == "coincident", r_min)


def _reachability_of(start: Pose, goal: Pose, r_min: float, v: Classification,
                     candidates: Sequence[DubinsPath]) -> Reachability:
    word, _, variant = CANDIDATE_NAMES[v.shortest_index].partition("_")
    shortest = next(c for c in candidates if c.word == word and c.variant == variant)
    l_m = shortest.length  # the fsum of the pieces
    cls = CLASS_NAMES[v.class_code]
    sets = tuple(name for name, held in zip(SET_NAMES, v.sets) if held)
    intervals = _class_intervals(l_m, v, r_min)
    if cls not in ("coincident", "Oc"):
        return Reachability(cls, sets, shortest, l_m, None, None, intervals, r_min)
    if cls == "coincident":
        return Reachability(cls, (), shortest, l_m, l_m, TWO_PI * r_min, intervals, r_min)
    return Reachability("Oc", (), shortest, l_m, max(v.l1, l_m), v.l2, intervals, r_min)


def length_intervals(l_m: float, l1: float, l2: float, has_gap: bool, coincident: bool, r_min: float
                     ) -> tuple[tuple[float, float], ...]:
    """The reachable set (metres) as sorted closed intervals, from one pair of :class:`ReachableIntervals`:
    ``[l_m, inf)`` without a gap, ``{l_m} u [2 pi r_min, inf)`` for coincident poses, else
    ``[l_m, l1] u [l2, inf)`` (``l1`` at least ``l_m``; no gap if that closes it)."""
    if not has_gap:
        return ((l_m, math.inf),)
    if coincident:
        return ((l_m, l_m), (TWO_PI * r_min, math.inf))
    l1 = max(l1, l_m)
    return ((l_m, l1), (l2, math.inf)) if l1 < l2 else ((l_m, math.inf),)


def intervals_contain(intervals: tuple[tuple[float, float], ...], length: float, r_min: float,
                      tol: float = ACCEPT_TOL) -> bool:
    """Whether ``length`` (metres) lies in ``intervals``, within ``tol`` relative to ``max(1, length, r_min)``."""
    eps = tol * max(1.0, length, r_min)
    return any(lo - eps <= length <= hi + eps for lo, hi in intervals)


def snap_length(intervals: tuple[tuple[float, float], ...], length: float) -> float:
    """``length`` (metres) moved onto the nearest point of ``intervals`` (unchanged if inside).

    Lengths accepted by :meth:`Reachability.contains` within its tolerance, but just
    outside the exact set (e.g. ``l_m - 1e-12``), are planned at the nearest reachable
    length; the result differs from the request by at most that tolerance.
    """
    best, gap = length, math.inf
    for lo, hi in intervals:
        nearest = min(max(length, lo), hi)
        if abs(nearest - length) < gap:
            best, gap = nearest, abs(nearest - length)
    return best


# ----------------------------------------------------------------------------------------------
# vectorised


class ReachableIntervals(NamedTuple):
    """Vectorised reachable sets of ``N`` pairs (metres).

    The set of pair ``i`` is ``[l_m, inf)`` if not ``has_gap[i]``, else ``[l_m, l1] u [l2, inf)``.
    ``l1``/``l2`` are ``nan`` where not applicable (classes ``"O"`` and ``"CCC"``).
    ``class_code`` indexes ``CLASS_NAMES``; ``sets`` is ``(N, 5)`` bool for O1..O5;
    ``shortest_index`` indexes ``CANDIDATE_NAMES``: the shortest word that classifies the pair.
    """

    l_m: np.ndarray
    l1: np.ndarray
    l2: np.ndarray
    has_gap: np.ndarray
    class_code: np.ndarray
    sets: np.ndarray
    shortest_index: np.ndarray


def _ge(value: np.ndarray, threshold) -> np.ndarray:
    return value >= threshold * (1.0 - GE_TOL)


def _centre_distance(p: np.ndarray, q: np.ndarray, signed_radius: np.ndarray) -> np.ndarray:
    dx = (q[:, 0] - p[:, 0]) - signed_radius * (np.sin(q[:, 2]) - np.sin(p[:, 2]))
    dy = (q[:, 1] - p[:, 1]) + signed_radius * (np.cos(q[:, 2]) - np.cos(p[:, 2]))
    return np.hypot(dx, dy)


_LETTER_CODES = {"L": 1.0, "R": 2.0, "S": 3.0}


#: Letter codes (8, 3) of the pieces of every candidate, in ``CANDIDATE_NAMES`` order.
_CANDIDATE_CODES = np.array([[_LETTER_CODES[ch] for ch in name[:3]] for name in CANDIDATE_NAMES])


def _compressed(pieces: np.ndarray, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-empty (letter code, length) pieces of every candidate shifted to the front: two (8, 3, N) arrays.

    ``pieces`` is (8, 3, N) (``nan`` where a word does not exist: no piece is present then).
    """
    vals = np.where(np.isnan(pieces), -1.0, pieces)
    present = vals > eps
    order = np.argsort(~present, axis=1, kind="stable")  # present pieces first, in their order
    codes = np.take_along_axis(np.where(present, _CANDIDATE_CODES[:, :, None], 0.0), order, axis=1)
    lengths = np.take_along_axis(np.where(present, vals, 0.0), order, axis=1)
    return codes, lengths


def _same_path(codes: np.ndarray, lengths: np.ndarray, ref_codes: np.ndarray, ref_lengths: np.ndarray,
                  eps: np.ndarray) -> np.ndarray:
    """Which compressed candidates (..., 3, N) are the very same path as the reference (3, N) (vectorised
    path comparison): same letters and piece lengths within ``eps`` (metres)."""
    return (codes == ref_codes).all(axis=-2) & (np.abs(lengths - ref_lengths) <= eps).all(axis=-2)


def reachable_intervals(starts: object, goals: object, r_min: object = 1.0) -> ReachableIntervals:
    """Vectorised ``reachable_lengths`` for ``(N, 3)`` arrays of poses; ``r_min`` scalar or ``(N,)`` metres."""
    return reachable_intervals_and_pieces(starts, goals, r_min)[0]


def reachable_intervals_and_pieces(starts: object, goals: object, r_min: object = 1.0
                                   ) -> tuple[ReachableIntervals, np.ndarray]:
    """:func:`reachable_intervals` and the Dubins candidate pieces ``(8, 3, N)`` (metres) it was computed
    from (:func:`ccc_planner.dubins.candidate_segment_lengths` of the same pairs), for callers that need both.
    Raises :class:`InvalidInputError` for bad input, or a pair outside the supported range (as
    :func:`reachable_lengths`: :func:`ccc_planner.geometry.check_supported`)."""
    p, q, r = validated_arrays(starts, goals, r_min)
    check_supported_rows(p, q, r)
    return intervals_and_pieces_unchecked(p, q, r)


def intervals_and_pieces_unchecked(p: np.ndarray, q: np.ndarray, r: np.ndarray
                                   ) -> tuple[ReachableIntervals, np.ndarray]:
    """:func:`reachable_intervals_and_pieces` of validated (N, 3), (N, 3), (N,) float arrays."""
    pieces = candidate_pieces(p, q, r)
    return classify(p, q, r, pieces), pieces


def classify(p: np.ndarray, q: np.ndarray, r: np.ndarray, pieces: np.ndarray) -> ReachableIntervals:
    """The class, sets O1-O5 and Chen's l1, l2 (metres) of N validated pairs (rows as
    :func:`ccc_planner.dubins.validated_arrays`) from the piece lengths (8, 3, N) of their Dubins candidates
    (``nan`` where a word does not exist); the float twin is :func:`ccc_planner.fast.reachability.classify`."""
    n = p.shape[0]
    totals = pieces.sum(axis=1)
    scale = dubins_scale(p, q, r)
    index, l_m = pick_shortest(totals, scale)
    index = _prefer_csc_over_artefact(pieces, totals, index, l_m, r, scale)
    best = pieces[index, :, np.arange(n)]  # (N, 3)
    path_scale = np.maximum.reduce([np.ones(n), r, l_m])
    eps = SAME_PATH_TOL * path_scale
    as_csc, two_arc = _two_arc_as_csc(best, index, r, eps)
    as_csc = _one_arc_as_csc(as_csc, index, EMPTY_MIDDLE_TOL * path_scale)
    csc = (index < 4) | two_arc
    sets = np.stack(
        [
            _ge(as_csc[:, 0] / r, math.pi),
            _ge(as_csc[:, 2] / r, math.pi),
            _ge(as_csc[:, 1], 4.0 * r),
            _ge(_centre_distance(p, q, -r), 4.0 * r),
            _ge(_centre_distance(p, q, r), 4.0 * r),
        ],
        axis=1,
    ) & csc[:, None]
    coincident = coincident_np(p, q, r)
    in_o = sets.any(axis=1)
    in_oc = csc & ~in_o & ~coincident
    class_code = np.where(coincident, 0, np.where(~csc, 1, np.where(in_o, 2, 3)))
    if not (in_oc | coincident).any():  # no pair has a gap: l1 and l2 do not apply (nan below anyway)
        nan = np.full(n, np.nan)
        return ReachableIntervals(l_m, nan, nan.copy(), np.zeros(n, dtype=bool), class_code, sets, index)

    short_rows = [CANDIDATE_NAMES.index("LRL_short"), CANDIDATE_NAMES.index("RLR_short")]
    long_rows = [CANDIDATE_NAMES.index("LRL_long"), CANDIDATE_NAMES.index("RLR_long")]
    codes, lengths = _compressed(pieces, eps)
    # a short CCC word that degenerates into a CSC path is that path, not a CCC
    same = _same_path(codes[short_rows][:, None], lengths[short_rows][:, None], codes[None, :4],
                         lengths[None, :4], eps)  # (2, 4, N)
    short_is_csc = (same & np.isfinite(totals[:4])).any(axis=1)
    # an empty middle arc means the terminal circles coincide (goal on the start's circle): the word is
    # then one circle's arc, a CSC path with an empty straight, whatever round-off did to that CSC word
    empty_middle = pieces[short_rows, 1] <= EMPTY_MIDDLE_TOL * path_scale  # (2, N)
    short_is_csc |= empty_middle
    short_totals = np.where(np.isnan(totals[short_rows]) | short_is_csc, -np.inf, totals[short_rows])
    l1 = np.maximum(short_totals.max(axis=0), l_m)
    cols = np.arange(n)
    duplicate = _same_path(codes, lengths, codes[index, :, cols].T, lengths[index, :, cols].T, eps)
    # a pair classified as "goal on the start's circle" (an empty short middle arc, above) keeps that pair's
    # gap: a CSC word as long as l_m to the same tolerance is that one arc too (e.g. L + 1e-8 R), not a path
    # of Chen's lemma that would close the gap
    on_circle = empty_middle.any(axis=0)
    duplicate[:4] |= on_circle & (totals[:4] <= l_m + EMPTY_MIDDLE_TOL * path_scale)
    csc_totals = np.where(np.isnan(totals[:4]) | (np.arange(4)[:, None] == index) | duplicate[:4], np.inf, totals[:4])
    long_totals = np.where(np.isnan(totals[long_rows]) | duplicate[long_rows], np.inf, totals[long_rows])
    l2 = np.minimum.reduce([l_m + TWO_PI * r, long_totals.min(axis=0), csc_totals.min(axis=0)])

    l1 = np.where(in_oc, l1, np.nan)
    l2 = np.where(in_oc, l2, np.nan)
    l1 = np.where(coincident, l_m, l1)
    l2 = np.where(coincident, TWO_PI * r, l2)
    has_gap = (coincident | in_oc) & (l1 < l2)
    return ReachableIntervals(l_m, l1, l2, has_gap, class_code, sets, index)


def _two_arc_as_csc(best: np.ndarray, index: np.ndarray, r: np.ndarray, eps: np.ndarray):
    """A CCC shortest word with an empty outer arc and a middle arc under pi r_min is a
    two-arc CSC path with an empty straight (LRL (0, m, z) = RSL (m, 0, z); (e, m, 0) = LSR (e, 0, m)).

    Returns the (eta, d, zeta) pieces (N, 3) to classify with, and where that applies.
    """
    first_empty, last_empty = best[:, 0] <= eps, best[:, 2] <= eps
    two_arc = (index >= 4) & (best[:, 1] < math.pi * r * (1 - ARTEFACT_TOL)) & (first_empty | last_empty)
    shifted = np.zeros_like(best)  # (e, m, 0) -> (e, 0, m);  (0, m, z) -> (m, 0, z)
    shifted[:, 0] = np.where(first_empty, best[:, 1], best[:, 0])
    shifted[:, 2] = np.where(first_empty, best[:, 2], best[:, 1])
    return np.where(two_arc[:, None], shifted, best), two_arc


def _one_arc_as_csc(pieces: np.ndarray, index: np.ndarray, empty: np.ndarray) -> np.ndarray:
    """An LSL or RSR shortest word whose straight is empty (at most ``empty`` metres, (N,)) is one arc: its two
    circles are one (the goal on the start's circle), so it is classified as that arc, ``(eta1 + eta3, 0, 0)``
    or ``(0, 0, eta1 + eta3)`` (N, 3; the arc in the place of the longer part): the arc's whole angle decides O1 /
    O2 (an arc of pi r_min or more reaches every longer length, Lemma on CSC paths with eta >= pi), not the
    arbitrary split of it that nearly coincident centres give."""
    one_arc = (index < 2) & (pieces[:, 1] <= empty)
    total = pieces[:, 0] + pieces[:, 2]
    first = pieces[:, 0] >= pieces[:, 2]
    whole = np.zeros_like(pieces)
    whole[:, 0] = np.where(first, total, 0.0)
    whole[:, 2] = np.where(first, 0.0, total)
    return np.where(one_arc[:, None], whole, pieces)


def _prefer_csc_over_artefact(pieces, totals, index, l_m, r, scale) -> np.ndarray:
    """Classify by the CSC word when the numerically shortest CCC word cannot be optimal.

    Dubins: an optimal CCC path has a middle arc longer than pi r_min.  A CCC
    word with a shorter middle arc that ties (to ``ARTEFACT_TOL``) with a CSC
    word only wins by round-off in a degenerate CSC word (e.g. the straight of
    LSR is sqrt(D^2 - 4 r^2) with D ~ 2r), so the CSC word classifies the pair.
    """
    n = index.size
    middle = pieces[index, 1, np.arange(n)]
    csc_totals = np.where(np.isnan(totals[:4]), np.inf, totals[:4])
    near = csc_totals <= l_m + ARTEFACT_TOL * scale
    artefact = (index >= 4) & (middle < math.pi * r * (1 - ARTEFACT_TOL)) & near.any(axis=0)
    return np.where(artefact, np.argmax(near, axis=0), index)
