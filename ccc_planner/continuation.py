"""The paper's continuous elongation as an objective (``continuous``; paper Section 6).

The proofs of the Lemma on CSC paths with eta >= pi, the Theorems for O4 u O5 and O^c and the remark after
them build the path of every length as one continuous deformation: start from the Dubins path, vary k along
one branch of the hyperbola, and where c1 reaches a (k = k_a) or c2 reaches b (k = k_b) switch that terminal
circle (r1 or r3 from r_min to -r_min, or back) instead of letting the length jump by 2 pi |r| (Lemma on jump
discontinuities).  This module builds that deformation numerically for each reachable interval, as a
*chain*: a sequence of pieces (family (r1, r3), an interval of k where l(k) is continuous and |r2| >= r_min)
along which l(k) increases from the interval's lower end to its upper end (or to infinity), each piece
joined to the next at a member both share -- the same path:

* across a straight-line limit k = +-pi/2 where the straight runs forwards (r2 passes through infinity);
* at k_a / k_b, from the side where the first / last arc shrinks to nothing into the other family's side
  where it grows from nothing (the paper's switch of C1 or C3).

The path of length L is then the member at the first k of the chain with l(k) = L (scipy's ``brentq``), a
continuous function of L on each reachable interval.  The chain is found by a depth-first walk from every
member of the interval's lower length, in a fixed order, and kept per pair (``functools.lru_cache``).

Where no walk reaches the top of the interval -- the deformation runs into a full loop at k_a / k_b (the
length would drop by 2 pi |r|), into |r2| = r_min, or into a fold of l(k), cases the paper's proofs do not
meet -- the chain keeps the walk that got farthest and restarts from a member of the length it reached: the
path jumps there (``Chain.jumps``; none of the 1 223 reachable intervals of the 1 000 random pairs of
``bench/replan_bench.py`` needs it).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from . import families
from .ccc import curvature_limit_parameters, family_geometry, jump_parameters, member_path
from .errors import PlanningFailure, UnreachableLengthError
from .fast import ccc as fast_ccc
from .fast import search as fast_search
from .geometry import Pose, Trajectory, as_pose, check_supported, nonnegative_finite, positive_finite
from .reachability import reachable_lengths, snap_length
from .solver import plan
from .tolerances import LENGTH_TOL, problem_scale

__all__ = ["Chain", "Piece", "continuous_chain", "path_on_chain", "plan_continuous", "reachable_interval"]

#: The straight-line limits k (radians) the pieces are cut at and measured from (offsets keep precision there).
POLES = families.POLES
#: The middles of the branches (radians): cut there too, so that every piece lies within pi/2 of the pole its
#: offsets are measured from (from the far pole, cos k = -sin(offset) loses its precision near the near pole).
MIDDLES = (0.0, math.pi)
#: Lengths sampled inside each piece to check that l(k) increases along the chain (a fold would make the
#: path of the first k with l(k) = L jump where L passes the fold's length).
MONOTONE_SAMPLES = 48
#: The loop flags of a piece are read this fraction of its width inside its ends.
LOOP_PROBE = 1e-6
#: Two ends of pieces are the same path when their lengths, changeover points and middle curvatures agree to
#: this fraction of the problem's scale (the float k_a, k_b carry ~1e-15 of round-off).
SAME_PATH_TOL = 1e-8
#: A chain starts at a member whose length is within this fraction of the scale of the interval's lower end.
START_TOL = 1e-9
#: Towards a straight limit where l(k) -> inf, the increase is checked up to this multiple of the problem's scale
#: (closer to the pole the arc angles of a member reach the snap to 0 of the round-off).
CHECKED_LENGTH_RATIO = 1e6
#: Restarts a chain may have (see :func:`continuous_chain`).
MAX_JUMPS = 4
#: Pieces a chain may have (the paper's strategies use at most four: two switches and a straight limit).
MAX_PIECES = 10


class Piece(NamedTuple):
    """A stretch of one family ``f`` (``family``: its index in ``families.SIGN_PAIRS``) along which l(k) increases:
    k = pole + offset (radians) from ``off_from`` to ``off_to``; ``loop1``/``loop3`` the loop flags of its
    interval; the lengths (metres) at both ends (one-sided limits; ``len_to`` is ``inf`` at a straight limit
    where the straight would run backwards)."""

    family: int
    f: fast_ccc.FamilyGeometry
    pole: float
    off_from: float
    off_to: float
    loop1: bool
    loop3: bool
    len_from: float
    len_to: float


class Chain(NamedTuple):
    """The continuous deformation of the reachable interval ``[lo, hi]`` (metres) of a pair: its pieces, and
    the lengths (metres) where it had to restart (the path jumps there; none where the paper's deformation
    covers the interval)."""

    start: Pose
    goal: Pose
    r_min: float
    lo: float
    hi: float
    pieces: tuple[Piece, ...]
    jumps: tuple[float, ...] = ()


class _Segment(NamedTuple):
    """A continuous piece of one family between consecutive cut points (offsets from ``pole``, radians)."""

    family: int
    f: fast_ccc.FamilyGeometry
    pole: float
    off_lo: float
    off_hi: float
    loop1: bool
    loop3: bool


def _member(seg: _Segment | Piece, offset: float) -> fast_ccc.FamilyMember:
    """The member at ``pole + offset`` with the loop flags of ``seg``."""
    return fast_ccc.evaluate(seg.f, seg.family, seg.pole, offset, seg.loop1, seg.loop3)


def _nearest_pole(k: float) -> float:
    return min(POLES, key=lambda p: abs(k - p))


def _family_segments(start: Pose, goal: Pose, r_min: float, index: int) -> list[_Segment]:
    """The pieces of family ``index`` (``families.SIGN_PAIRS``, terminal radii +-r_min) where |r2| >= r_min,
    cut at k_a, k_b (Lemma on jump discontinuities), the k where |r2| = r_min, the straight limits and the
    middles of the branches."""
    s1, s3 = families.SIGN_PAIRS[index]
    f = fast_ccc.family_geometry(start, goal, s1 * r_min, s3 * r_min)
    if not f.exists:
        return []
    g = family_geometry(np.array(start, dtype=float), np.array(goal, dtype=float), np.array(s1 * r_min),
                        np.array(s3 * r_min))
    k_a, k_b = jump_parameters(g)
    cuts = [float(k_a), float(k_b), *curvature_limit_parameters(g, np.array(r_min)).tolist(), *POLES, *MIDDLES]
    cuts = sorted({k for k in cuts if math.isfinite(k)})
    segments = []
    for lo, hi in zip(cuts, cuts[1:]):
        if not hi - lo > 1e-14:
            continue
        mid = 0.5 * (lo + hi)
        pole = _nearest_pole(mid)
        probe = fast_ccc.evaluate(f, index, pole, mid - pole, False, False)
        if not (abs(probe.kappa2) * r_min <= 1.0 + 1e-12 and math.isfinite(probe.length)):
            continue  # |r2| < r_min inside (or a backwards straight throughout)
        segments.append(_Segment(index, f, pole, lo - pole, hi - pole, *_loop_flags(f, index, pole, lo - pole,
                                                                                   hi - pole)))
    return segments


def _loop_flags(f: fast_ccc.FamilyGeometry, index: int, pole: float, off_lo: float, off_hi: float) -> tuple[bool, bool]:
    """Whether the first / last arc angle is a full turn (2 pi, not 0) where it comes out 0 on the piece
    (its one-sided limit at k_a / k_b): read just inside the end where the angle is nearest 0 or 2 pi (the
    angle is continuous on the piece and reaches 0 or 2 pi at one end at most)."""
    inside = LOOP_PROBE * (off_hi - off_lo)
    probes = [fast_ccc.evaluate(f, index, pole, off, False, False) for off in (off_lo + inside, off_hi - inside)]

    def full_turn(angles: list[float]) -> bool:
        nearest = min(angles, key=lambda a: min(a, 2.0 * math.pi - a))
        return nearest > math.pi

    return full_turn([m.phi1 for m in probes]), full_turn([m.phi3 for m in probes])


def _same_path(a: fast_ccc.FamilyMember, fa: fast_ccc.FamilyGeometry, b: fast_ccc.FamilyMember,
               fb: fast_ccc.FamilyGeometry, tol: float, heading_tol: float) -> bool:
    """Whether two members (of families ``fa``, ``fb``) are the same path: total and terminal arc lengths,
    changeover points and the heading at c1 agree (metres ``tol``, radians ``heading_tol``), and a terminal
    arc that is not empty has the same signed radius (a full loop on the left and on the right circle of a
    are not the same path); these fix the middle arc too."""
    if not (math.isfinite(a.length) and math.isfinite(b.length)):
        return False
    return (abs(a.length - b.length) <= tol and abs(a.len1 - b.len1) <= tol and abs(a.len3 - b.len3) <= tol
            and (a.len1 <= tol or fa.r1 == fb.r1) and (a.len3 <= tol or fa.r3 == fb.r3)
            and math.hypot(a.c1x - b.c1x, a.c1y - b.c1y) <= tol and math.hypot(a.c2x - b.c2x, a.c2y - b.c2y) <= tol
            and abs(math.remainder(a.theta1 - b.theta1, 2.0 * math.pi)) <= heading_tol)


def _monotone_stretch(seg: _Segment, off_from: float, off_to: float, len_from: float, len_to: float,
                      tol: float, top: float) -> tuple[float, float]:
    """The end (offset, length) of the part of ``seg`` from ``off_from`` towards ``off_to`` where l(k)
    increases (to ``tol`` metres of round-off): ``(off_to, len_to)`` when it increases throughout (checked up
    to ``top`` metres where l -> inf at ``off_to``)."""
    fractions = np.linspace(0.0, 1.0, MONOTONE_SAMPLES + 1)[1:-1].tolist()
    if not math.isfinite(len_to):  # l -> inf at the pole: also approach it by decades
        fractions += (1.0 - np.geomspace(1e-3, 1e-12, 10)).tolist()
    previous_off, previous = off_from, len_from
    for t in fractions:
        off = off_from + (off_to - off_from) * t
        value = _member(seg, off).length
        if not math.isfinite(len_to) and value > top:
            break  # far enough towards the pole where l -> inf
        if not value >= previous - tol:  # a fold (or nan): the chain stops at the last increasing sample
            return previous_off, previous
        previous_off, previous = off, max(previous, value)
    if not len_to >= previous - tol:
        return previous_off, previous
    return off_to, len_to


def _walk(segments: list[_Segment], ends: list[tuple[fast_ccc.FamilyMember, fast_ccc.FamilyMember]], index: int,
          enter_hi: bool, hi: float, tol: float, heading_tol: float, visited: frozenset) -> tuple[list[Piece], bool]:
    """Depth-first: the pieces from segment ``index`` (entered at its high end if ``enter_hi``) to a length
    >= ``hi`` and ``True``; where no continuation gets there, the one reaching the longest length and
    ``False`` (no pieces if l(k) decreases from the entry)."""
    seg = segments[index]
    m_from, m_to = (ends[index][1], ends[index][0]) if enter_hi else ends[index]
    off_from, off_to = (seg.off_hi, seg.off_lo) if enter_hi else (seg.off_lo, seg.off_hi)
    end_off, end_len = _monotone_stretch(seg, off_from, off_to, m_from.length, m_to.length, tol,
                                         CHECKED_LENGTH_RATIO * max(1.0, m_from.length))
    if not end_len > m_from.length + tol:
        return [], False
    piece = Piece(seg.family, seg.f, seg.pole, off_from, end_off, seg.loop1, seg.loop3, m_from.length, end_len)
    if end_len >= hi - tol:
        return [piece], True
    best: list[Piece] = [piece]
    if end_off != off_to or len(visited) >= MAX_PIECES:
        return best, False  # a fold before the end of the segment, or too long a chain
    for j, (m_lo, m_hi) in enumerate(ends):
        for at_hi, m in ((False, m_lo), (True, m_hi)):
            key = (j, at_hi)
            if j == index or key in visited or not _same_path(m_to, seg.f, m, segments[j].f, tol, heading_tol):
                continue
            rest, complete = _walk(segments, ends, j, at_hi, hi, tol, heading_tol, visited | {key})
            if complete:
                return [piece, *rest], True
            if rest and rest[-1].len_to > best[-1].len_to:
                best = [piece, *rest]
    return best, False


def _entries(segments: list[_Segment], ends: list[tuple[fast_ccc.FamilyMember, fast_ccc.FamilyMember]], length: float,
             tol: float) -> list[tuple[int, bool]]:
    """Where a chain may start at ``length`` metres: the ends of pieces of that length, then (appended to
    ``segments`` and ``ends`` as new pieces) the first member of that length inside pieces along which the
    length passes it."""
    found = [(j, at_hi) for j, pair in enumerate(ends) for at_hi, m in ((False, pair[0]), (True, pair[1]))
             if abs(m.length - length) <= tol]
    for j, seg in enumerate(list(segments)):
        lengths = [ends[j][0].length, ends[j][1].length]
        for at_hi in (False, True):
            first, last = (lengths[1], lengths[0]) if at_hi else lengths
            if first < length - tol and last > length + tol:
                off_from, off_to = (seg.off_hi, seg.off_lo) if at_hi else (seg.off_lo, seg.off_hi)
                trial = Piece(seg.family, seg.f, seg.pole, off_from, off_to, seg.loop1, seg.loop3, first, last)
                off = _root_offset(trial, length)
                part = seg._replace(off_lo=off, off_hi=off_to) if not at_hi else seg._replace(off_lo=off_to,
                                                                                              off_hi=off)
                segments.append(part)
                ends.append((_member(part, part.off_lo), _member(part, part.off_hi)))
                found.append((len(segments) - 1, at_hi))
    return found


@functools.lru_cache(maxsize=64)
def continuous_chain(start: Pose, goal: Pose, r_min: float, lo: float, hi: float) -> Chain:
    """The continuous deformation (:class:`Chain`) of the reachable interval ``[lo, hi]`` (metres; ``hi`` may be
    ``inf``) of a validated, non-coincident pair: the first chain, in family order (``families.SIGN_PAIRS``) then
    k order, from a member of length ``lo`` along which l(k) increases to ``hi``.  Where none gets to ``hi``
    (the deformation ends at a full loop at k_a / k_b, or at |r2| = r_min), the chain reaching farthest, then
    again from a member of the length it reached (a jump of the path there, listed in ``Chain.jumps``).
    Raises :class:`PlanningFailure` where no chain covers the interval."""
    scale = problem_scale(start, goal, lo if math.isinf(hi) else hi, r_min)
    tol = SAME_PATH_TOL * scale
    heading_tol = SAME_PATH_TOL * scale / r_min
    segments = [seg for index in range(len(families.SIGN_PAIRS)) for seg in _family_segments(start, goal, r_min, index)]
    ends = [(_member(seg, seg.off_lo), _member(seg, seg.off_hi)) for seg in segments]
    pieces: list[Piece] = []
    jumps: list[float] = []
    reached = lo
    while len(jumps) <= MAX_JUMPS:
        best: list[Piece] = []
        for index, at_hi in _entries(segments, ends, reached, START_TOL * scale):
            found, complete = _walk(segments, ends, index, at_hi, hi, tol, heading_tol, frozenset({(index, at_hi)}))
            if complete:
                return Chain(start, goal, r_min, lo, hi, tuple(pieces + found), tuple(jumps))
            if found and (not best or found[-1].len_to > best[-1].len_to):
                best = found
        if not best:
            break
        pieces += best
        reached = best[-1].len_to
        jumps.append(reached)
    raise PlanningFailure(f"no continuous deformation over the reachable lengths [{lo!r}, {hi!r}] m found from "
                          f"{tuple(start)} to {tuple(goal)} (r_min {r_min!r})")


def _root_offset(piece: Piece, length: float) -> float:
    """The offset (radians) of the first member of ``piece`` of ``length`` metres (scipy's ``brentq``)."""
    if length <= piece.len_from:
        return piece.off_from
    a, b = piece.off_from, piece.off_to
    if not math.isfinite(piece.len_to):  # towards the pole by decades until l > length
        for exponent in range(1, 60):
            b = piece.off_to + (piece.off_from - piece.off_to) * 10.0 ** -exponent
            if _member(piece, b).length > length:
                break
    elif length >= piece.len_to:
        return piece.off_to
    return brentq(lambda off: _member(piece, off).length - length, a, b, xtol=1e-300,
                  rtol=4.0 * np.finfo(float).eps, maxiter=200)


def reachable_interval(start: object, goal: object, length: object, r_min: object = 1.0
                       ) -> tuple[Pose, Pose, float, float, tuple[float, float], str]:
    """Validated ``(start, goal, length, r_min)``, the reachable interval ``(lo, hi)`` (metres) holding the
    length (snapped onto it within the acceptance tolerance) and the pair's reachability class.  Raises
    :class:`InvalidInputError` on bad input, :class:`UnreachableLengthError` outside the set."""
    a, b = as_pose(start, "start"), as_pose(goal, "goal")
    r = positive_finite(r_min, "r_min")
    L = nonnegative_finite(length, "length")
    check_supported(a, b, r, L)
    reach = reachable_lengths(a, b, r)
    if not reach.contains(L):
        raise UnreachableLengthError(L, reach.intervals)
    target = snap_length(reach.intervals, L)
    interval = min(reach.intervals, key=lambda iv: max(iv[0] - target, target - iv[1], 0.0))
    return a, b, target, r, interval, reach.reachability_class


def plan_continuous(start: object, goal: object, length: float, r_min: float = 1.0) -> Trajectory:
    """The path of exactly ``length`` metres on the paper's continuous deformation (:func:`continuous_chain`)
    of the reachable interval holding it: a continuous function of the length on each interval, terminal radii
    +-r_min, at most two changeovers.  Coincident poses get ``plan``'s path (the empty path, or one loop of
    radius length / 2 pi, already continuous in the length).  Raises :class:`UnreachableLengthError`,
    :class:`InvalidInputError`, or :class:`PlanningFailure` where no deformation is found."""
    a, b, target, r, (lo, hi), reach_class = reachable_interval(start, goal, length, r_min)
    desired = float(length)
    if reach_class == "coincident":
        return plan(a, b, desired, r)
    return path_on_chain(continuous_chain(a, b, r, lo, hi), target, desired)


def path_on_chain(chain: Chain, length: float, desired_length: float | None = None) -> Trajectory:
    """The path of ``length`` metres (in ``[chain.lo, chain.hi]``) on ``chain``: the member at the first k of
    the chain where l(k) = length.  ``desired_length`` (metres) defaults to ``length``.  Raises
    :class:`PlanningFailure` if that member is not a valid path of the length."""
    start, goal, r = chain.start, chain.goal, chain.r_min
    piece = next((p for p in chain.pieces if length <= p.len_to), chain.pieces[-1])
    ftol = LENGTH_TOL * problem_scale(start, goal, length, r)
    offsets = [_root_offset(piece, length)]  # then the ends of the piece within the tolerance: at a straight end
    offsets += [off for off, end in ((piece.off_from, piece.len_from), (piece.off_to, piece.len_to))
                if abs(end - length) <= ftol]  # a root 1e-11 from the pole has a middle arc snapped to a straight
    member = next((m for m in (_member(piece, off) for off in offsets)
                   if fast_search.is_candidate(piece.f, m, length, r, ftol)
                   and fast_search.is_well_formed(piece.f, m, ftol)),
                  None)
    if member is None:
        raise PlanningFailure(f"the continuous deformation gave no valid path of length {length!r} m from "
                              f"{tuple(start)} to {tuple(goal)} (r_min {r!r})")
    return member_path(fast_ccc.path_row(piece.f, member), r, length if desired_length is None else desired_length)
