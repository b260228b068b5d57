"""Dubins shortest paths between two oriented points (Dubins 1957; paper Section 2).

The shortest curvature-bounded path with minimum turning radius ``r_min``
(metres) between two poses is one of the six words ``LSL, RSR, LSR, RSL`` (CSC)
or ``LRL, RLR`` (CCC), every arc having radius ``r_min``. Each CCC word has two
solutions: the middle circle (tangent to both terminal circles) sits on either
side of the line through the terminal circle centres. Chen et al.'s ``l1`` uses
the shorter of the two ("short" variant), ``l2`` the longer ("long").

The construction is geometric, on the circle centres of the paper's Section 2
(``turning_center``), in coordinates relative to the start position so results
are invariant under translation. Degenerate cases are handled on purpose:

* arc angles within ``ANGLE_SNAP`` of 0 or ``2*pi`` are 0 (no needless loop), so
  a goal on the start's turning circle is one arc and a goal straight ahead is
  one straight;
* terminal circles that coincide (centre distance <= ``LENGTH_SNAP * scale``)
  give a straight of length 0 and the whole turn on the last arc;
* tangency conditions (``D >= 2 r`` for LSR/RSL, ``D <= 4 r`` for CCC) are
  tested with a relative slack ``EXIST_SLACK`` and the square roots clipped
  at 0, so values that should be 0 but come out ``-1e-16`` do not remove a word.

``scale`` is ``max(r_min, |b - a|)`` in metres throughout.

Public API: ``DubinsPath``, ``dubins_candidates``, ``shortest_path`` (one pair: the pieces from the float
twin :mod:`ccc_planner.fast.dubins`) and ``candidate_segment_lengths``, ``shortest_lengths`` (with
``return_words``: the words) (vectorised, pure numpy, the same formulas).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .errors import InvalidInputError
from .families import CANDIDATE_NAMES, TURN_SIGN, WORDS
from .fast import dubins as fast_dubins
from .geometry import (
    MAX_UNREDUCED_HEADING,
    TWO_PI,
    Pose,
    Segment,
    Trajectory,
    arc_segment,
    as_number,
    as_pose,
    normal_gap,
    positive_finite,
    reduced_heading,
    straight_segment,
)
from .tolerances import ANGLE_SNAP, EXIST_SLACK, LENGTH_SNAP, TIE_TOL


@dataclass(frozen=True)
class DubinsPath:
    """One Dubins candidate path ``C S C`` or ``C C C`` with all arcs of radius ``r_min``.

    Attributes:
        word: e.g. ``"LSL"`` or ``"LRL"`` (always three letters).
        segment_lengths: lengths in metres of the three pieces (0 for an empty piece).
        r_min: turning radius in metres.
        start, goal: the poses joined (metres, radians).
        variant: ``""`` for CSC, ``"short"`` / ``"long"`` for the two CCC solutions.
    """

    word: str
    segment_lengths: tuple[float, float, float]
    r_min: float
    start: Pose
    goal: Pose
    variant: str = ""

    @cached_property
    def length(self) -> float:
        """Total length in metres (computed once: a plan compares every candidate's length several times)."""
        return math.fsum(self.segment_lengths)

    @property
    def eta(self) -> float:
        """Angle (radians) of the first arc."""
        return self.segment_lengths[0] / self.r_min

    @property
    def zeta(self) -> float:
        """Angle (radians) of the last arc."""
        return self.segment_lengths[2] / self.r_min

    @property
    def middle_length(self) -> float:
        """Length in metres of the middle piece: the straight ``d`` (CSC) or the middle arc (CCC)."""
        return self.segment_lengths[1]

    @property
    def is_csc(self) -> bool:
        """True for a Circle-Straight-Circle word."""
        return self.word[1] == "S"

    def _signed_radius(self, letter: str) -> float | None:
        return None if letter == "S" else TURN_SIGN[letter] * self.r_min

    def segments(self) -> tuple[Segment, ...]:
        """The non-empty pieces, built from ``start`` (a degenerate LSL with zero arcs is one ``S``)."""
        pieces = []
        pose = self.start
        for letter, length in zip(self.word, self.segment_lengths):
            if length <= 0.0:
                continue
            radius = self._signed_radius(letter)
            if radius is None:
                seg = straight_segment(pose, length)
            else:
                seg = arc_segment(pose, radius, length / self.r_min)
            pieces.append(seg)
            pose = seg.end
        return tuple(pieces)

    def to_trajectory(self, desired_length: float | None = None) -> Trajectory:
        """This path as a ``Trajectory`` (``desired_length`` defaults to its own length, metres)."""
        segs = self.segments()
        middle = self._signed_radius(self.word[1])
        changeovers = tuple(
            (a.end.x, a.end.y) for a, b in zip(segs, segs[1:]) if a.curvature != b.curvature
        )
        return Trajectory(
            word="".join(s.letter for s in segs),
            segments=segs,
            start=self.start,
            goal=self.goal,
            length=math.fsum(s.length for s in segs),
            desired_length=self.length if desired_length is None else float(desired_length),
            r_min=self.r_min,
            r1=TURN_SIGN[self.word[0]] * self.r_min,
            r2=math.inf if middle is None else middle,
            r3=TURN_SIGN[self.word[2]] * self.r_min,
            k=math.nan,
            changeover_points=changeovers,
        )


# ----------------------------------------------------------------------------------------------
# one pair (the pieces from the float twin, ccc_planner.fast.dubins)


def _validated(start: object, goal: object, r_min: object) -> tuple[Pose, Pose, float]:
    return as_pose(start, "start"), as_pose(goal, "goal"), positive_finite(r_min, "r_min")


def dubins_candidates(start: Pose, goal: Pose, r_min: float) -> list[DubinsPath]:
    """Every Dubins candidate that exists, in ``WORDS`` order (CCC: short then long solution).

    Args:
        start, goal: poses ``(x m, y m, heading rad)``; any positions.
        r_min: minimum turning radius in metres (> 0).

    Raises:
        InvalidInputError: a NaN / infinite coordinate or ``r_min <= 0``.
    """
    start, goal, r_min = _validated(start, goal, r_min)
    return paths_of_pieces(fast_dubins.candidate_pieces(start, goal, r_min), start, goal, r_min)


def paths_of_pieces(pieces: list[tuple[int, tuple[float, float, float]]], start: Pose, goal: Pose, r_min: float
                    ) -> list[DubinsPath]:
    """The :class:`DubinsPath` of every (index into ``CANDIDATE_NAMES``, piece lengths) of
    :func:`ccc_planner.fast.dubins.candidate_pieces`."""
    out = []
    for index, lengths in pieces:
        word, _, variant = CANDIDATE_NAMES[index].partition("_")
        out.append(DubinsPath(word, lengths, r_min, start, goal, variant))
    return out


def shortest_path(start: Pose, goal: Pose, r_min: float) -> DubinsPath:
    """The Dubins shortest path (metres). Ties within ``TIE_TOL * scale`` go to the first in ``WORDS`` order."""
    start, goal, r_min = _validated(start, goal, r_min)
    candidates = dubins_candidates(start, goal, r_min)
    best = min(c.length for c in candidates)
    tol = TIE_TOL * fast_dubins.dubins_scale(start, goal, r_min)
    return next(c for c in candidates if c.length <= best + tol)


# ----------------------------------------------------------------------------------------------
# vectorised construction (pure numpy; the float twin is ccc_planner.fast.dubins)


def _unsigned_angle(angle: np.ndarray) -> np.ndarray:
    a = angle - TWO_PI * np.floor(angle * (1.0 / TWO_PI))  # faster than np.mod; same to round-off
    return np.where((a >= TWO_PI - ANGLE_SNAP) | (a < ANGLE_SNAP), 0.0, a)


def _float_array(value: object, name: str) -> np.ndarray:
    """``value`` as a float array: numbers only (as :func:`ccc_planner.geometry.as_number`: no text, bytes or
    bools, ints within the float range)."""
    try:
        raw = np.asarray(value)
        if not isinstance(value, np.ndarray) and raw.dtype.kind in "fiu":  # nested lists: bools became numbers
            flat = np.asarray(value, dtype=object).ravel().tolist()
            if any(issubclass(kind, (str, bytes, bool, np.bool_)) for kind in set(map(type, flat))):
                raw = np.asarray(value, dtype=object)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError(name, value, "must be an array of numbers") from None
    if raw.dtype.kind == "O":  # Python objects (e.g. ints beyond int64): each must be a number
        flat = [as_number(v, name) for v in raw.ravel().tolist()]
        return np.array(flat, dtype=float).reshape(raw.shape)
    if raw.dtype.kind not in "fiu":
        raise InvalidInputError(name, value, f"must be an array of numbers, not of dtype {raw.dtype}")
    return raw.astype(float, copy=False)


def validated_arrays(starts: object, goals: object, r_min: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``starts``, ``goals`` as (N, 3) float arrays (x m, y m, heading rad) and ``r_min`` as (N,) metres, checked
    (shapes, finite, r_min > 0; headings beyond 1e4 rad reduced exactly); raises :class:`InvalidInputError`."""
    arrays = []
    for name, value in (("starts", starts), ("goals", goals)):
        arr = _float_array(value, name)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise InvalidInputError(name, value, f"must have shape (N, 3), got {arr.shape}")
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1)) if not np.isfinite(arr).all() else ()
        if len(bad):
            raise InvalidInputError(f"{name}[{bad[0]}]", arr[bad[0]].tolist(), "every coordinate must be finite")
        wide = np.flatnonzero(np.abs(arr[:, 2]) > MAX_UNREDUCED_HEADING)
        if wide.size:  # as as_pose: headings reduced modulo 2 pi (exactly)
            arr = arr.copy()
            arr[wide, 2] = [reduced_heading(theta) for theta in arr[wide, 2].tolist()]
        arrays.append(arr)
    p, q = arrays
    if p.shape != q.shape:
        raise InvalidInputError("goals", goals, f"shape {q.shape} differs from starts' {p.shape}")
    radii = np.full(p.shape[0], as_number(r_min, "r_min")) if np.ndim(r_min) == 0 else None
    if radii is None:
        radii = _float_array(r_min, "r_min")
        if radii.shape != (p.shape[0],):
            raise InvalidInputError("r_min", r_min, f"must be a scalar or shape ({p.shape[0]},)")
    bad = np.flatnonzero(~(np.isfinite(radii) & (radii > 0.0)))
    if bad.size:
        raise InvalidInputError("r_min" if np.ndim(r_min) == 0 else f"r_min[{bad[0]}]", radii[bad[0]].item(),
                                "must be finite and > 0")
    return p, q, radii


class _LocalPairs(NamedTuple):
    """Pairs with the start position at the origin, the left normals of both headings, and
    ``n(alpha) - n(beta) = (2 sin h cos m, 2 sin h sin m)`` (h = half the turn, m = alpha + h), precomputed."""

    ath: np.ndarray
    bth: np.ndarray
    bx: np.ndarray
    by: np.ndarray
    na: tuple[np.ndarray, np.ndarray]
    nb: tuple[np.ndarray, np.ndarray]
    normal_gap: tuple[np.ndarray, np.ndarray]
    sin_h_squared: np.ndarray

    @classmethod
    def of(cls, p: np.ndarray, q: np.ndarray) -> _LocalPairs:
        ath, bth = p[:, 2], q[:, 2]
        gap_x, gap_y, sin_h = normal_gap(ath, bth)
        return cls(ath, bth, q[:, 0] - p[:, 0], q[:, 1] - p[:, 1], (-np.sin(ath), np.cos(ath)),
                   (-np.sin(bth), np.cos(bth)), (gap_x, gap_y), sin_h * sin_h)

    def centre_vector(self, r1: np.ndarray, r3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``v = c3 - c1`` (metres) of the turning circles of signed radii ``r1`` at the start and
        ``r3`` at the goal, computed without cancellation (as ``ccc_planner.fast.dubins``)."""
        vx = self.bx - r1 * self.normal_gap[0] + (r3 - r1) * self.nb[0]
        vy = self.by - r1 * self.normal_gap[1] + (r3 - r1) * self.nb[1]
        return vx, vy

    def inner_tangent_squared(self, r1: np.ndarray) -> np.ndarray:
        """|c3 - c1|^2 - 4 r^2 (m^2) for r3 = -r1, without cancellation (as ``ccc_planner.fast.dubins``)."""
        sx, sy = self.na[0] + self.nb[0], self.na[1] + self.nb[1]
        return (self.bx * self.bx + self.by * self.by - 2.0 * r1 * (self.bx * sx + self.by * sy)
                - 4.0 * r1 * r1 * self.sin_h_squared)


def _word_signs(words: tuple[str, ...], position: int) -> np.ndarray | float:
    """Turn signs (+1 left, -1 right) of letter ``position`` of ``words``: a (W, 1) column (a float for one word)."""
    signs = [TURN_SIGN[w[position]] for w in words]
    return signs[0] if len(signs) == 1 else np.array(signs)[:, None]


def _csc_lengths(words, local, r, scale):
    """Piece lengths (W, 3, N) of CSC ``words`` (a word or a tuple of them, all ``s1 == s3`` or all
    ``s1 != s3``), nan where a word does not exist.  Several words at once compute exactly what one at a
    time would (the same elementwise operations), with fewer numpy calls."""
    words = (words,) if isinstance(words, str) else tuple(words)
    ath, bth = local.ath, local.bth
    s1, s3 = _word_signs(words, 0), _word_signs(words, 2)
    same_turn = words[0][0] == words[0][2]
    assert all((w[0] == w[2]) == same_turn for w in words)
    vx, vy = local.centre_vector(s1 * r, s3 * r)
    dist = np.hypot(vx, vy)
    if same_turn:
        exists = None
        coincident = dist <= LENGTH_SNAP * scale
        straight = np.where(coincident, 0.0, dist)
        phi = np.where(coincident, ath, np.arctan2(vy, vx))
    else:
        exists = dist >= 2.0 * r * (1.0 - EXIST_SLACK)
        straight = np.sqrt(np.maximum(local.inner_tangent_squared(s1 * r), 0.0))
        phi = np.arctan2(vy, vx) - np.arctan2(2.0 * s3 * r, straight)
        straight = np.where(straight <= LENGTH_SNAP * scale, 0.0, straight)
    eta = _unsigned_angle(s1 * (phi - ath)) * r
    zeta = _unsigned_angle(s3 * (bth - phi)) * r
    shape = (len(words), r.shape[-1])
    out = np.empty((len(words), 3, r.shape[-1]))
    out[:, 0], out[:, 1], out[:, 2] = eta, straight, zeta  # broadcast on assignment
    if exists is not None:
        np.copyto(out, np.nan, where=~exists.reshape(shape)[:, None, :])
    return out


def _ccc_lengths(words, local, r, scale):
    """Piece lengths (W, 2, 3, N) of both solutions of CCC ``words`` (a word or a tuple; shorter first),
    nan where a word does not exist."""
    words = (words,) if isinstance(words, str) else tuple(words)
    ath, bth = local.ath, local.bth
    s = _word_signs(words, 0)
    vx, vy = local.centre_vector(s * r, s * r)
    dist = np.hypot(vx, vy)
    exists = (dist > LENGTH_SNAP * scale) & (dist <= 4.0 * r * (1.0 + EXIST_SLACK))
    safe = np.where(exists, dist, 1.0)
    height = np.sqrt(np.maximum(4.0 * r * r - 0.25 * dist * dist, 0.0)) / safe  # per unit of v
    side = np.array([1.0, -1.0]).reshape(2, 1, 1)  # both solutions at once: axis 0
    # c2 - c1 and c2 - c3 = (c2 - c1) - v, relative vectors (no absolute coordinates); the tangent points
    # t1, t3 lie half-way, so the headings there are those of motion along these directions' normals
    e1x, e1y = 0.5 * vx - side * height * vy, 0.5 * vy + side * height * vx
    th1 = np.arctan2(s * e1x, -s * e1y)
    th3 = np.arctan2(s * (e1x - vx), -s * (e1y - vy))
    eta = _unsigned_angle(s * (th1 - ath)) * r
    mu = _unsigned_angle(-s * (th3 - th1)) * r
    zeta = _unsigned_angle(s * (bth - th3)) * r
    sols = np.empty((2, len(words), 3, r.shape[-1]))
    sols[:, :, 0], sols[:, :, 1], sols[:, :, 2] = eta, mu, zeta  # broadcast on assignment
    first, second = sols[0], sols[1]
    swap = (second[:, 0] + second[:, 1] + second[:, 2] < first[:, 0] + first[:, 1] + first[:, 2])[:, None, :]
    short = np.where(swap, second, first)
    long = np.where(swap, first, second)
    out = np.stack([short, long], axis=1)  # (W, 2, 3, N)
    np.copyto(out, np.nan, where=~exists.reshape(len(words), 1, 1, -1))
    return out


def candidate_segment_lengths(starts: object, goals: object, r_min: object) -> np.ndarray:
    """Piece lengths of every candidate, shape ``(8, 3, N)`` in metres, ``nan`` where a word does not exist.

    Axis 0 follows ``CANDIDATE_NAMES``; axis 1 is (first arc, middle piece, last arc).
    ``starts`` and ``goals`` are ``(N, 3)`` arrays of poses; ``r_min`` a scalar or ``(N,)`` (metres).
    """
    return candidate_pieces(*validated_arrays(starts, goals, r_min))


def dubins_scale(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Dubins scale ``max(r_min, |b - a|)`` (metres) of N validated pairs (rows as ``validated_arrays``)."""
    return np.maximum(r, np.hypot(q[:, 0] - p[:, 0], q[:, 1] - p[:, 1]))


def candidate_pieces(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``candidate_segment_lengths`` for validated arrays (:func:`validated_arrays`): pieces (8, 3, N), metres."""
    local = _LocalPairs.of(p, q)
    scale = dubins_scale(p, q, r)
    n = r.shape[0]
    parts = [_csc_lengths(WORDS[0:2], local, r, scale), _csc_lengths(WORDS[2:4], local, r, scale),
             _ccc_lengths(WORDS[4:6], local, r, scale).reshape(4, 3, n)]  # LSL RSR | LSR RSL | LRL RLR x short, long
    return np.concatenate(parts, axis=0)


def pick_shortest(totals: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index into ``CANDIDATE_NAMES`` of the shortest candidate (first within the tie tolerance) and its length."""
    finite = np.where(np.isnan(totals), np.inf, totals)
    best = finite.min(axis=0)
    index = np.argmax(finite <= best + TIE_TOL * scale, axis=0)
    return index, best


_CANDIDATE_WORD_INDEX = np.array([WORDS.index(name[:3]) for name in CANDIDATE_NAMES])


#: Pairs per block of :func:`shortest_lengths`: the temporaries of a block stay in cache, which is faster
#: than all pairs at once (docs/benchmarks.md); the results are the same.
SHORTEST_CHUNK = 8192


def shortest_lengths(starts: object, goals: object, r_min: object, return_words: bool = False):
    """Dubins shortest lengths in metres for ``N`` pairs (vectorised; agrees with ``shortest_path``).

    Args:
        starts, goals: ``(N, 3)`` arrays of poses ``(x m, y m, heading rad)``.
        r_min: turning radius in metres, scalar or ``(N,)``.
        return_words: also return the ``(N,)`` int array of word indices into ``WORDS``.
    """
    p, q, r = validated_arrays(starts, goals, r_min)
    parts = [pick_shortest(candidate_pieces(p[i:i + SHORTEST_CHUNK], q[i:i + SHORTEST_CHUNK],
                                              r[i:i + SHORTEST_CHUNK]).sum(axis=1),
                            dubins_scale(p[i:i + SHORTEST_CHUNK], q[i:i + SHORTEST_CHUNK], r[i:i + SHORTEST_CHUNK]))
             for i in range(0, max(len(r), 1), SHORTEST_CHUNK)]
    index, best = (parts[0] if len(parts) == 1 else
                   (np.concatenate([x for x, _ in parts]), np.concatenate([y for _, y in parts])))
    if return_words:
        return best, _CANDIDATE_WORD_INDEX[index]
    return best


