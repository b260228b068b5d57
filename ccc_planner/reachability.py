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
  pair has the gap, and no CCC path fills it.  When ``l1 >= l2`` there is no
  gap and the set is ``[l_m, inf)``;
* ``"coincident"`` (A = B, i.e. ``l_m == 0``): ``{0} u [2 pi r_min, inf)``; ``l1 = 0`` and
  ``l2 = 2 pi r_min`` are reported as the bounds of the gap.

Every ``>=`` test above is made with a relative tolerance ``GE_TOL`` (1e-12):
``x >= t`` is taken as ``x >= t * (1 - GE_TOL)``, so boundary cases computed with
round-off land in the larger, gap-free set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .dubins import (
    CANDIDATE_NAMES,
    DubinsPath,
    _candidate_pieces,
    _pick_shortest,
    _scale_np,
    _validated_arrays,
    dubins_candidates,
    shortest_path,
)
from .geometry import TWO_PI, Pose, as_pose, nonnegative_finite, positive_finite, turning_center

#: Relative tolerance of the ``>=`` tests in the definitions of O1-O5.
GE_TOL = 1e-12
SET_NAMES: tuple[str, ...] = ("O1", "O2", "O3", "O4", "O5")
#: Class codes of the vectorised API.
CLASS_NAMES: tuple[str, ...] = ("coincident", "CCC", "O", "Oc")


def _at_least(value: float, threshold: float) -> bool:
    return value >= threshold * (1.0 - GE_TOL)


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

    def _eps(self, length: float, tol: float) -> float:
        return tol * max(1.0, length, self.r_min)

    def contains(self, length: float, tol: float = 1e-9) -> bool:
        """Whether ``length`` (metres) is reachable, within ``tol`` relative to ``max(1, length, r_min)``."""
        eps = self._eps(length, tol)
        return any(lo - eps <= length <= hi + eps for lo, hi in self.intervals)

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


def o_sets(shortest: DubinsPath) -> tuple[str, ...]:
    """Which of O1..O5 the pair of ``shortest`` belongs to (empty for a CCC shortest path)."""
    if not shortest.is_csc:
        return ()
    r = shortest.r_min
    right = math.dist(turning_center(shortest.start, -r), turning_center(shortest.goal, -r))
    left = math.dist(turning_center(shortest.start, r), turning_center(shortest.goal, r))
    holds = (
        _at_least(shortest.eta, math.pi),
        _at_least(shortest.zeta, math.pi),
        _at_least(shortest.middle_length, 4.0 * r),
        _at_least(right, 4.0 * r),
        _at_least(left, 4.0 * r),
    )
    return tuple(name for name, ok in zip(SET_NAMES, holds) if ok)


#: Pieces this much shorter than the scale (relative) are absent when comparing paths.
SAME_PATH_TOL = 1e-9


def _compressed(word: str, lengths, eps: float) -> tuple[tuple[str, float], ...]:
    """The (letter, length) pieces of a Dubins word that are not empty."""
    return tuple((letter, length) for letter, length in zip(word, lengths) if length > eps)


def same_path(p: DubinsPath, q: DubinsPath) -> bool:
    """Whether two Dubins candidates are the same path (same non-empty pieces, lengths within tolerance)."""
    eps = SAME_PATH_TOL * max(1.0, p.r_min, p.length)
    a, b = _compressed(p.word, p.segment_lengths, eps), _compressed(q.word, q.segment_lengths, eps)
    return len(a) == len(b) and all(x[0] == y[0] and abs(x[1] - y[1]) <= eps for x, y in zip(a, b))


def chen_bounds(shortest: DubinsPath, candidates: list[DubinsPath]) -> tuple[float, float]:
    """Chen's ``(l1, l2)`` in metres for an Oc pair (paper eq. for l1, l2).

    ``candidates`` are all Dubins candidates of the pair; ``shortest`` is one of them.
    Its word, and any candidate that is the very same path, are left out of ``l2``.
    """
    short_ccc = [c.length for c in candidates if not c.is_csc and c.variant == "short"]
    long_ccc = [c.length for c in candidates if not c.is_csc and c.variant == "long" and not same_path(c, shortest)]
    other_csc = [c.length for c in candidates
                 if c.is_csc and c.word != shortest.word and not same_path(c, shortest)]
    l1 = max(short_ccc)
    l2 = min([shortest.length + TWO_PI * shortest.r_min, *long_ccc, *other_csc])
    return l1, l2


def reachable_lengths(start: Pose, goal: Pose, r_min: float = 1.0) -> Reachability:
    """The reachable-length set of Chen et al. for the pair ``(start, goal)``.

    Args:
        start, goal: poses ``(x m, y m, heading rad)``.
        r_min: minimum turning radius in metres (> 0).

    Raises:
        InvalidInputError: a NaN / infinite coordinate or ``r_min <= 0``.
    """
    start, goal = as_pose(start, "start"), as_pose(goal, "goal")
    r_min = positive_finite(r_min, "r_min")
    candidates = dubins_candidates(start, goal, r_min)
    shortest = shortest_path(start, goal, r_min)
    l_m = shortest.length
    if l_m == 0.0:
        full_loop = TWO_PI * r_min
        return Reachability("coincident", (), shortest, 0.0, 0.0, full_loop, ((0.0, 0.0), (full_loop, math.inf)), r_min)
    sets = o_sets(shortest)
    if not shortest.is_csc or sets:
        cls = "O" if sets else "CCC"
        return Reachability(cls, sets, shortest, l_m, None, None, ((l_m, math.inf),), r_min)
    l1, l2 = chen_bounds(shortest, candidates)
    intervals = ((l_m, l1), (l2, math.inf)) if l1 < l2 else ((l_m, math.inf),)
    return Reachability("Oc", (), shortest, l_m, l1, l2, intervals, r_min)


def reachable_length_intervals(start: Pose, goal: Pose, r_min: float = 1.0) -> tuple[tuple[float, float], ...]:
    """Shorthand for ``reachable_lengths(start, goal, r_min).intervals`` (metres)."""
    return reachable_lengths(start, goal, r_min).intervals


def is_reachable(start: Pose, goal: Pose, length: float, r_min: float = 1.0, tol: float = 1e-9) -> bool:
    """Whether a path of ``length`` metres exists from ``start`` to ``goal``."""
    return reachable_lengths(start, goal, r_min).contains(nonnegative_finite(length, "length"), tol)


# ----------------------------------------------------------------------------------------------
# vectorised


class ReachableIntervals(NamedTuple):
    """Vectorised reachable sets of ``N`` pairs (metres).

    The set of pair ``i`` is ``[l_m, inf)`` if not ``has_gap[i]``, else ``[l_m, l1] u [l2, inf)``.
    ``l1``/``l2`` are ``nan`` where not applicable (classes ``"O"`` and ``"CCC"``).
    ``class_code`` indexes ``CLASS_NAMES``; ``sets`` is ``(N, 5)`` bool for O1..O5.
    """

    l_m: np.ndarray
    l1: np.ndarray
    l2: np.ndarray
    has_gap: np.ndarray
    class_code: np.ndarray
    sets: np.ndarray


def _ge_np(value: np.ndarray, threshold) -> np.ndarray:
    return value >= threshold * (1.0 - GE_TOL)


def _centre_distance_np(p: np.ndarray, q: np.ndarray, signed_radius: np.ndarray) -> np.ndarray:
    dx = (q[:, 0] - p[:, 0]) - signed_radius * (np.sin(q[:, 2]) - np.sin(p[:, 2]))
    dy = (q[:, 1] - p[:, 1]) + signed_radius * (np.cos(q[:, 2]) - np.cos(p[:, 2]))
    return np.hypot(dx, dy)


_LETTER_CODES = {"L": 1.0, "R": 2.0, "S": 3.0}


def _compressed_np(pieces: np.ndarray, letters: str, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-empty (letter code, length) pieces shifted to the front: two (3, N) arrays."""
    present = pieces > eps
    slot = np.cumsum(present, axis=0) - 1
    codes, lengths = np.zeros(pieces.shape), np.zeros(pieces.shape)
    for j in range(3):
        cols = np.nonzero(present[j])[0]
        codes[slot[j, cols], cols] = _LETTER_CODES[letters[j]]
        lengths[slot[j, cols], cols] = pieces[j, cols]
    return codes, lengths


def _same_path_np(pieces: np.ndarray, best: np.ndarray, index: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(8, N): which candidates are the very same path as the shortest (vectorised :func:`same_path`)."""
    eps = SAME_PATH_TOL * scale
    words = [name.split("_")[0] for name in CANDIDATE_NAMES]
    best_letters = np.array([words[i] for i in index]) if index.size else np.array([], dtype=str)
    out = np.zeros((len(words), pieces.shape[2]), dtype=bool)
    best_codes = np.zeros((3, index.size))
    best_pieces = best.T
    for w in set(words):
        cols = np.nonzero(best_letters == w)[0]
        if cols.size:
            codes, lengths = _compressed_np(best_pieces[:, cols], w, eps[cols])
            best_codes[:, cols] = codes
            best_pieces = best_pieces.copy()
            best_pieces[:, cols] = lengths
    for c, w in enumerate(words):
        codes, lengths = _compressed_np(np.nan_to_num(pieces[c], nan=-1.0), w, eps)
        out[c] = (codes == best_codes).all(axis=0) & (np.abs(lengths - best_pieces) <= eps).all(axis=0)
    return out


def reachable_intervals(starts: object, goals: object, r_min: object = 1.0) -> ReachableIntervals:
    """Vectorised ``reachable_lengths`` for ``(N, 3)`` arrays of poses; ``r_min`` scalar or ``(N,)`` metres."""
    p, q, r = _validated_arrays(starts, goals, r_min)
    n = p.shape[0]
    pieces = _candidate_pieces(p, q, r)
    totals = pieces.sum(axis=1)
    index, l_m = _pick_shortest(totals, _scale_np(p, q, r))
    best = pieces[index, :, np.arange(n)]  # (N, 3)
    csc = index < 4
    sets = np.stack(
        [
            _ge_np(best[:, 0] / r, math.pi),
            _ge_np(best[:, 2] / r, math.pi),
            _ge_np(best[:, 1], 4.0 * r),
            _ge_np(_centre_distance_np(p, q, -r), 4.0 * r),
            _ge_np(_centre_distance_np(p, q, r), 4.0 * r),
        ],
        axis=1,
    ) & csc[:, None]
    coincident = l_m == 0.0
    in_o = sets.any(axis=1)
    in_oc = csc & ~in_o & ~coincident
    class_code = np.select([coincident, ~csc, in_o], [0, 1, 2], default=3)

    short_rows = [CANDIDATE_NAMES.index("LRL_short"), CANDIDATE_NAMES.index("RLR_short")]
    long_rows = [CANDIDATE_NAMES.index("LRL_long"), CANDIDATE_NAMES.index("RLR_long")]
    l1 = np.nanmax(np.where(np.isnan(totals[short_rows]), -np.inf, totals[short_rows]), axis=0)
    duplicate = _same_path_np(pieces, best, index, np.maximum.reduce([np.ones(n), r, l_m]))
    csc_totals = np.where(np.isnan(totals[:4]) | (np.arange(4)[:, None] == index) | duplicate[:4], np.inf, totals[:4])
    long_totals = np.where(np.isnan(totals[long_rows]) | duplicate[long_rows], np.inf, totals[long_rows])
    l2 = np.minimum.reduce([l_m + TWO_PI * r, long_totals.min(axis=0), csc_totals.min(axis=0)])

    l1 = np.where(in_oc, l1, np.nan)
    l2 = np.where(in_oc, l2, np.nan)
    l1 = np.where(coincident, 0.0, l1)
    l2 = np.where(coincident, TWO_PI * r, l2)
    has_gap = coincident | (in_oc & (l1 < l2))
    return ReachableIntervals(l_m, l1, l2, has_gap, class_code, sets)
