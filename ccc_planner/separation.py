"""The smallest distance between two vehicles of a fleet at equal sample times (:func:`min_separation`).

Vehicle ``i`` follows its path at constant speed ``v_i`` from ``t = 0`` until it arrives at ``travel_times[i]``;
sample times are ``t_k = k dt``.  The result is EXACTLY that of comparing every pair at every sample time while
both travel (the same float positions and distances; ties: the earliest time, then the lowest pair): small fleets
screen every pair by blocks of samples, large ones find the pairs within reach on a uniform grid (every span of
sample times at once), and only what the bounds of the motion (speeds; relative velocity and curvature) cannot rule
out is compared.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterator, Sequence
from typing import NamedTuple

import numpy as np

from . import native
from .geometry import Trajectory
from .tolerances import PAIR_SEARCH_ROUND_OFF, SEPARATION_ROUND_OFF

#: Default arc-length step (metres) of the fastest vehicle between separation samples (the node's
#: ``path_resolution`` default).
SEPARATION_RESOLUTION = 0.05
#: At most this many sample times for the separation; a coarser time step beyond (reported).
MAX_SEPARATION_STEPS = 100_000
#: Fleets up to this size screen every pair (:func:`_all_pairs`); larger ones search the pairs within reach on a
#: grid (:func:`pairs_within_reach`).
ALL_PAIRS_VEHICLES = 40
#: (pair, block) candidates scanned at once, and pair distances at block middles computed at once (memory).
CANDIDATE_CHUNK = 32_768
MIDDLE_CHUNK = 1 << 18
#: Sample steps per span of a large fleet's pair search (longer spans: fewer positions, more pairs each); ``None``:
#: chosen per fleet (:func:`span_steps`).
SPAN_STEPS: int | None = None
#: :func:`span_steps` counts the pairs within reach for spans of ``PROBE_SPAN`` steps at ``PROBE_TIMES`` times.
PROBE_SPAN = 64
PROBE_TIMES = 2
#: What one span costs, in found pairs (refined) per vehicle (its positions and grid cells): :func:`span_steps`
#: balances the two.
SPAN_COST_PAIRS = 0.2
#: The span :func:`span_steps` chooses lies in this range (sample steps; powers of two).
SPAN_STEPS_RANGE = (8, 1024)
#: Vehicle positions at span middles computed (and searched for pairs) at once in large fleets (spans times vehicles),
#: at most, and about how many pairs within reach such a group of spans may hold (fewer spans where the fleet is dense).
SPAN_GROUP_POINTS = 1 << 16
SPAN_GROUP_PAIRS = 1 << 18
#: Candidate pairs (neighbouring grid cells) the pair search compares at once (memory).
PAIR_SEARCH_CANDIDATES = 1 << 21
#: Block widths (sample steps) a large fleet's spans are refined through before the last is scanned; ``None``: the
#: halvings of the span down to ``REFINE_LAST`` steps.
REFINE_BLOCKS: tuple[int, ...] | None = None
REFINE_LAST = 4
#: Positions evaluated at once (their temporaries stay small: fewer fresh memory pages to fault in, the same values).
EVALUATION_CHUNK = 1 << 13
#: Speed classes of the pair search: class ``c`` holds the vehicles with speeds in ``(v_max / 2^(c+1), v_max / 2^c]``
#: (the last class every slower one); the pairs of two classes are searched within the reach of their fastest
#: speeds, so slow vehicles are not searched as far as the fastest vehicle could close.
SPEED_CLASSES = 2
#: Grid cells across a span of the pair search, at most (cells widened beyond the reach: the cell keys stay small).
MAX_GRID_SIDE = 1 << 20
#: Sample times per screened block: pairs farther apart at the block's middle than the best distance so far
#: plus what they can close in half a block are not compared at the block's sample times.
SCREEN_BLOCK = 16


class PathTable(NamedTuple):
    """N paths as arrays over (path, segment slot) (N, 3), for :func:`positions_at`: the arc length where
    each slot starts (m), its curvature (1/m) and the complex coefficients (m) of its positions
    ``base + radial e^(i u kappa) + u direction`` at ``u`` metres into the slot (a straight from ``p0`` at
    heading ``theta0``: ``base = p0``, ``radial = 0``, ``direction = e^(i theta0)``; an arc of signed radius
    ``r`` and centre ``c``: ``base = c``, ``radial = -i r e^(i theta0)``, ``direction = 0``), and each path's
    length (N,) (m).  Missing slots are empty, at the path's end."""

    begin: np.ndarray
    kappa: np.ndarray
    base: np.ndarray
    radial: np.ndarray
    direction: np.ndarray
    length: np.ndarray


def path_table(paths: Sequence[Trajectory]) -> PathTable:
    """The :class:`PathTable` of ``paths``."""
    n = len(paths)
    rows = []  # per slot: x0, y0, theta0, kappa, length, cx, cy, arc (1.0) or straight (0.0)
    append = rows.append
    for path in paths:
        segments = path.segments
        for radius, center, start, _end, _angle, length in segments[:3]:  # the Segment fields
            if center is None:
                append((*start, 0.0, length, 0.0, 0.0, 0.0))
            else:
                append((*start, 1.0 / radius, length, *center, 1.0))
        if len(segments) < 3:  # missing slots: empty straights at the path's end
            end = segments[-1].end if segments else path.start
            rows.extend([(*end, 0.0, 0.0, 0.0, 0.0, 0.0)] * (3 - len(segments)))
    table = np.fromiter(itertools.chain.from_iterable(rows), dtype=float, count=24 * n).reshape(n, 3, 8)
    x0, y0, theta0, kappa, length, cx, cy, arc = table.transpose(2, 0, 1)
    heading = np.cos(theta0) + 1j * np.sin(theta0)
    is_arc = arc == 1.0
    base = np.where(is_arc, cx + 1j * cy, x0 + 1j * y0)
    radial = np.where(is_arc, -1j * heading / np.where(is_arc, kappa, 1.0), 0.0)
    direction = np.where(is_arc, 0.0, heading)
    begin = np.zeros((n, 3))
    np.cumsum(length[:, :2], axis=1, out=begin[:, 1:])
    total = np.fromiter((path.length for path in paths), dtype=float, count=n)
    return PathTable(begin, np.ascontiguousarray(kappa), base, radial, direction, total)


def positions_at(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None = None) -> np.ndarray:
    """Positions (..., M) as complex numbers (metres) at arc lengths ``arc_length`` (..., M) in metres, clamped
    to each path, of the paths ``paths`` (M indices into ``table``; default all N): ``p0 + u e^(i theta0)`` on
    a straight, ``c - i r e^(i (theta0 + u / r))`` on an arc of signed radius ``r`` and centre ``c`` (the
    position ``u`` metres into the segment; :class:`PathTable`)."""
    return _evaluated(table, arc_length, paths, tangents=False)[0]


def motion_at(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`positions_at` and the unit tangents there (complex, the direction of travel: ``e^(i theta0)`` on a
    straight, ``e^(i (theta0 + u / r))`` on an arc), at the clamped arc lengths."""
    positions, tangents = _evaluated(table, arc_length, paths, tangents=True)
    return positions, tangents  # type: ignore[return-value]


@functools.lru_cache(maxsize=16)
def _slot_starts(n: int) -> np.ndarray:
    """``3 i`` for every path ``i`` of ``n``: the flat index of its first slot (read-only)."""
    out = 3 * np.arange(n)
    out.flags.writeable = False
    return out


def _evaluated(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None, tangents: bool
               ) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`motion_at` (the tangents if ``tangents``), ``EVALUATION_CHUNK`` positions at a time (along the first
    axis; the same values)."""
    arc_length = np.asarray(arc_length, dtype=float)
    along = paths is not None and arc_length.ndim == 1  # one path per arc length: cut the paths too
    rows = arc_length.shape[0] if along or arc_length.ndim > 1 else 1  # (every path's arc lengths: one row)
    step = max(1, EVALUATION_CHUNK * rows // max(1, arc_length.size))
    if rows <= step:
        return _evaluated_block(table, arc_length, paths, tangents)
    out = np.empty(arc_length.shape, dtype=complex)
    tangent = np.empty(arc_length.shape, dtype=complex) if tangents else None
    for lo in range(0, rows, step):
        part = slice(lo, lo + step)
        got = _evaluated_block(table, arc_length[part], paths[part] if along else paths, tangents)  # type: ignore[index]
        out[part] = got[0]
        if tangent is not None:
            tangent[part] = got[1]
    return out, tangent


def _evaluated_block(table: PathTable, arc_length: np.ndarray, paths: np.ndarray | None, tangents: bool
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    if paths is None:  # every path
        begin, length, first = table.begin, table.length, _slot_starts(table.length.size)
    else:
        rows = np.asarray(paths, dtype=np.intp)
        begin, length, first = table.begin[rows], table.length[rows], 3 * rows
    s = np.minimum(np.maximum(arc_length, 0.0), length)  # clamped to the path
    flat = (s > begin[:, 1]).astype(np.intp)  # a join: the segment ending there
    flat += s > begin[:, 2]
    flat += first
    u = s - table.begin.ravel()[flat]
    kappa = table.kappa.ravel()[flat]
    phase = u * kappa
    turn = np.empty(phase.shape, dtype=complex)
    np.cos(phase, out=turn.real)
    np.sin(phase, out=turn.imag)
    radial = table.radial.ravel()[flat] * turn
    direction = table.direction.ravel()[flat]
    out = radial + table.base.ravel()[flat]
    out += u * direction
    if not tangents:
        return out, None
    # d/du of radial e^(i u kappa) is i kappa radial e^(i u kappa); a straight's radial is 0, an arc's direction 0
    radial *= 1j * kappa
    radial += direction
    return out, radial


def min_separation(paths: Sequence[Trajectory], speeds: Sequence[float], travel_times: Sequence[float],
                   resolution: float = SEPARATION_RESOLUTION) -> tuple[float, int, int, float, float] | None:
    """The smallest distance between two vehicles at equal times while both travel.

    Vehicle ``i`` follows ``paths[i]`` at ``speeds[i]`` m/s from ``t = 0`` to ``travel_times[i]``
    seconds.  Sample times are ``t_k = k dt`` with ``dt = resolution / max(speeds)`` (each vehicle moves
    at most ``resolution`` metres between samples; coarser if that would exceed ``MAX_SEPARATION_STEPS``
    samples).  Returns ``(distance m, i, j, t s, dt s)``, or ``None`` for fewer than two vehicles; ties go to
    the earliest time, then the lowest pair ``(i, j)``.  Pairs are screened per block of ``SCREEN_BLOCK``
    samples in small fleets (every pair); in large ones a grid search per span of samples (:func:`span_steps`,
    :func:`pairs_within_reach`) finds the pairs within reach and their blocks are refined through halving widths;
    the result is that of comparing every pair at every sample time.
    """
    n = len(paths)
    if n < 2:
        return None
    speeds = np.asarray(speeds, dtype=float)
    ends = np.asarray(travel_times, dtype=float)
    horizon = float(ends.max())
    dt = resolution / float(speeds.max())
    if horizon / dt > MAX_SEPARATION_STEPS:
        dt = horizon / MAX_SEPARATION_STEPS
    steps = int(math.floor(horizon / dt)) + 1
    table = path_table(paths)
    at_start = positions_at(table, np.zeros(n))  # every vehicle travels at t = 0
    together = _together_at_start(at_start)
    if together is not None:  # distance 0 at the first sample time: nothing comes nearer or earlier
        return 0.0, together[0], together[1], 0.0, dt
    best = _all_pairs(table, speeds, ends, dt, steps) if n <= ALL_PAIRS_VEHICLES else _grid_pairs(
        table, speeds, ends, dt, steps, at_start)
    distance, when, i, j = best
    return distance, i, j, when, dt


def _together_at_start(at_start: np.ndarray) -> tuple[int, int] | None:
    """The lowest pair ``(i, j)`` of vehicles at one position at t = 0 (``at_start``: their positions, complex
    metres), or ``None``: the separation then, 0 at the earliest time (the screens would compare every such pair at
    every sample time to learn it: seconds for a few hundred vehicles starting from one pose)."""
    order = np.lexsort((np.arange(at_start.size), at_start.imag, at_start.real))  # by position, then index
    ordered = at_start[order]
    same = np.flatnonzero(ordered[1:] == ordered[:-1])
    if same.size == 0:
        return None
    pairs = np.stack([order[same], order[same + 1]], axis=1)  # (lower, higher) index of neighbours in a group
    first = np.lexsort((pairs[:, 1], pairs[:, 0]))[0]
    return int(pairs[first, 0]), int(pairs[first, 1])


#: The best separation so far: (distance m, time s, i, j), ordered as ties are broken.
_Best = tuple[float, float, int, int]


def _scan(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, k0: np.ndarray, k1: np.ndarray,
          i: np.ndarray, j: np.ndarray, best: _Best, width: int | None = None) -> _Best:
    """The nearest of ``best`` and candidates ``c``: pair ``(i[c], j[c])`` at every sample step of
    ``[k0[c], k1[c])`` (at most ``width`` steps, default ``SCREEN_BLOCK``) while both travel; ``CANDIDATE_CHUNK``
    at a time."""
    offsets = np.arange(SCREEN_BLOCK if width is None else width)
    for lo in range(0, i.size, CANDIDATE_CHUNK):
        a, b = i[lo:lo + CANDIDATE_CHUNK], j[lo:lo + CANDIDATE_CHUNK]
        k = k0[lo:lo + CANDIDATE_CHUNK, None] + offsets
        valid = k < k1[lo:lo + CANDIDATE_CHUNK, None]
        times = np.where(valid, k, 0) * dt  # (C, B) seconds
        both = np.concatenate([a, b])  # one evaluation for the two vehicles of every candidate
        arc = np.concatenate([times, times]) * speeds[both][:, None]
        p_a, p_b = np.split(positions_at(table, arc.T, both), 2, axis=1)
        live = (valid & (times <= ends[a][:, None]) & (times <= ends[b][:, None])).T
        dist = np.where(live, np.abs(p_a - p_b), np.inf)  # (B, C)
        least = float(dist.min())
        if least > best[0]:
            continue
        step, column = np.nonzero(dist == least)
        pick = np.lexsort((b[column], a[column], k[column, step]))[0]  # ties: earliest time, then lowest pair
        step, column = step[pick], column[pick]
        best = min(best, (least, float(times[column, step]), int(a[column]), int(b[column])))
    return best


def _screen_pairs(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, starts: np.ndarray,
                  stops: np.ndarray, first: np.ndarray, second: np.ndarray, best: _Best) -> _Best:
    """The nearest of ``best`` and pairs ``(first, second)`` over the blocks ``[starts, stops)`` of sample steps:
    a pair's distance changes by at most ``(v_i + v_j) dt`` per step, so its distance at a block's middle
    bounds it over the block, and only (pair, block)s that can beat the nearest so far are scanned."""
    mids = starts + (stops - starts) // 2
    half = np.maximum(mids - starts, stops - 1 - mids)
    for p0 in range(0, first.size, MIDDLE_CHUNK):
        i, j = first[p0:p0 + MIDDLE_CHUNK], second[p0:p0 + MIDDLE_CHUNK]
        closing = (speeds[i] + speeds[j]) * dt  # per pair and step
        if 2 * i.size == table.length.size * (table.length.size - 1):  # every pair: every vehicle involved
            involved, a, b = None, i, j
        else:
            involved, inverse = np.unique(np.concatenate([i, j]), return_inverse=True)
            a, b = inverse[:i.size], inverse[i.size:]
        group = max(1, MIDDLE_CHUNK // i.size)
        for lo in range(0, starts.size, group):
            part = slice(lo, lo + group)
            t_mid = mids[part] * dt
            moving = speeds if involved is None else speeds[involved]
            at_mid = positions_at(table, t_mid[:, None] * moving, involved)
            live = (t_mid[:, None] <= (ends if involved is None else ends[involved]))
            d_mid = np.abs(at_mid[:, a] - at_mid[:, b])  # (G, P)
            upper = min(best[0], float(np.min(np.where(live[:, a] & live[:, b], d_mid, np.inf))))
            block, pair = np.nonzero(d_mid - half[part, None] * closing <= _with_margin(upper))
            block += lo  # the margin keeps ties and covers round-off
            best = _scan(table, speeds, ends, dt, starts[block], stops[block], i[pair], j[pair], best)
    return best


def _all_pairs(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, steps: int) -> _Best:
    """:func:`min_separation` of a small fleet: every pair screened over blocks of ``SCREEN_BLOCK`` steps."""
    first, second = _upper_pairs(table.length.size)
    starts = np.arange(0, steps, SCREEN_BLOCK)
    return _screen_pairs(table, speeds, ends, dt, starts, np.minimum(starts + SCREEN_BLOCK, steps), first, second,
                         (math.inf, 0.0, 0, 1))


@functools.lru_cache(maxsize=64)
def _upper_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pair ``(i, j)``, ``i < j`` of ``n`` vehicles, in the order ties are broken (read-only)."""
    first, second = np.triu_indices(n, 1)
    first.flags.writeable = second.flags.writeable = False
    return first, second


class FleetMotion(NamedTuple):
    """What the large-fleet screens know of the fleet's motion: the paths, speeds (m/s), travel times ``ends``
    (s), the sample step ``dt`` (s), each vehicle's acceleration on each segment slot ``accel`` ((N, 3) m/s^2:
    speed^2 times the slot's curvature) and ``slack`` (m), what the bounds of :func:`may_come_within` give away for
    round-off."""

    table: PathTable
    speeds: np.ndarray
    ends: np.ndarray
    dt: float
    accel: np.ndarray
    slack: float


def fleet_motion(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float) -> FleetMotion:
    """The :class:`FleetMotion` of a fleet; ``slack`` is ``SEPARATION_ROUND_OFF`` times a bound of every
    coordinate of every position (m)."""
    accel = speeds[:, None] ** 2 * np.abs(table.kappa)
    scale = 1.0 + float(np.abs(table.base).max()) + float(np.abs(table.radial).max()) + float(table.length.max())
    return FleetMotion(table, speeds, ends, dt, accel, SEPARATION_ROUND_OFF * scale)


def largest_acceleration(motion: FleetMotion, rows: np.ndarray, t_lo: np.ndarray, t_hi: np.ndarray) -> np.ndarray:
    """The largest acceleration (m/s^2) of vehicles ``rows`` on the segments they travel between ``t_lo`` and
    ``t_hi`` (s): every slot the arc lengths ``[v t_lo, v t_hi]`` (widened by the slack: a join counts for both of its
    segments) touch."""
    begin = motion.table.begin[rows]
    speeds = motion.speeds[rows]
    s_lo = speeds * t_lo - motion.slack
    s_hi = speeds * t_hi + motion.slack
    first = (s_lo > begin[:, 1]).astype(np.intp)
    first += s_lo > begin[:, 2]
    last = (s_hi > begin[:, 1]).astype(np.intp)
    last += s_hi > begin[:, 2]
    accel = motion.accel[rows]  # (M, 3)
    slots = np.arange(rows.size)
    out = np.maximum(accel[slots, first], accel[slots, last])
    across = (first == 0) & (last == 2)  # the middle slot too
    out[across] = np.maximum(out[across], accel[across, 1])
    return out


def may_come_within(motion: FleetMotion, a: np.ndarray, b: np.ndarray, t_mid: np.ndarray, t_lo: np.ndarray,
                    t_hi: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, limit: float,
                    tangents: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Indices ``c`` where vehicles ``a[c]`` and ``b[c]`` may come within ``limit`` (m) at the times
    ``[t_lo[c], t_hi[c]]`` (s), from their positions ``p`` (m) and their unit tangents (:func:`motion_at`; computed
    here unless ``tangents`` gives those of ``a`` and ``b``) at ``t_mid[c]``: where no lower bound of their distance
    there exceeds ``limit``.  The bounds, each less the round-off slack:

    * ``|d| - (v_a + v_b) tau`` (``d = p_a - p_b``, ``tau`` the largest ``|t - t_mid|``): the distance changes at
      most by the sum of the speeds;
    * ``min |d + w (t - t_mid)| - (g_a + g_b) tau^2 / 2`` over the times, with ``w`` the relative velocity and
      ``g`` the largest accelerations on the segments travelled within the times (:func:`largest_acceleration`):
      each vehicle is off its straight-line motion by at most ``g tau^2 / 2`` (Taylor; the paths are G1, so the
      velocity is continuous); only where neither vehicle arrives within the times (one that has arrived stands
      still: ``w`` and ``g`` are 0 for it).

    The second is computed only where the first does not decide."""
    speeds, length = motion.speeds, motion.table.length
    d = p_a - p_b
    tau = np.maximum(t_mid - t_lo, t_hi - t_mid)
    near = np.flatnonzero(np.abs(d) - (speeds[a] + speeds[b]) * tau - motion.slack <= limit)
    a, b, d, tau = a[near], b[near], d[near], tau[near]
    t_lo, t_hi, lo, hi = t_lo[near], t_hi[near], t_lo[near] - t_mid[near], t_hi[near] - t_mid[near]
    moving_a, moving_b = speeds[a] * t_hi <= length[a], speeds[b] * t_hi <= length[b]
    smooth = (moving_a | (speeds[a] * t_lo >= length[a])) & (moving_b | (speeds[b] * t_lo >= length[b]))
    if tangents is None:
        t_mid = t_mid[near]
        tangent_a = motion_at(motion.table, t_mid * speeds[a], a)[1]
        tangent_b = motion_at(motion.table, t_mid * speeds[b], b)[1]
    else:
        tangent_a, tangent_b = tangents[0][near], tangents[1][near]
    w = np.where(moving_a, speeds[a] * tangent_a, 0.0) - np.where(moving_b, speeds[b] * tangent_b, 0.0)
    accel = (np.where(moving_a, largest_acceleration(motion, a, t_lo, t_hi), 0.0)
             + np.where(moving_b, largest_acceleration(motion, b, t_lo, t_hi), 0.0))
    w2 = w.real ** 2 + w.imag ** 2
    with np.errstate(divide="ignore", invalid="ignore"):  # w = 0: the nearest time is t_mid
        nearest = np.where(w2 > 0.0, np.clip(-(d.real * w.real + d.imag * w.imag) / w2, lo, hi), 0.0)
    second = np.abs(d + w * nearest) - 0.5 * accel * tau ** 2 - motion.slack
    return near[~(smooth & (second > limit))]


def _grid_pairs(table: PathTable, speeds: np.ndarray, ends: np.ndarray, dt: float, steps: int,
                at_start: np.ndarray) -> _Best:
    """:func:`min_separation` of a large fleet, coarse to fine.  The sample steps are cut into spans
    (:func:`span_steps`); for a group of spans at once (at most ``SPAN_GROUP_POINTS`` / N, and about
    ``SPAN_GROUP_PAIRS`` pairs within reach: memory), the positions at the spans' middles give the pairs within
    reach there (:func:`pairs_within_reach`: the bound so far plus what the two vehicles can close in half a span),
    and those whose motion can close the gap to the bound (:func:`may_come_within`) are refined (:func:`_refine`).
    The bound is the least live distance at any middle seen so far (a sample that the scan also evaluates) or the
    nearest found, first the nearest at t = 0 (``at_start``: the positions then, complex metres)."""
    n = table.length.size
    motion = fleet_motion(table, speeds, ends, dt)
    best = _nearest_at_start(at_start)  # every vehicle travels at t = 0: a distance that occurs
    bound = best[0]
    probed = probed_pairs(motion, steps, bound)
    span = SPAN_STEPS or _balanced_span(probed, n)
    widths = REFINE_BLOCKS or _halvings(span)
    span_lo = np.arange(0, steps, span)
    span_hi = np.minimum(span_lo + span, steps)
    span_mid = span_lo + (span_hi - span_lo) // 2
    span_half = np.maximum(span_mid - span_lo, span_hi - 1 - span_mid)
    most = max(1, SPAN_GROUP_POINTS // n)
    per_span = max(1.0, probed * (span / PROBE_SPAN) ** 2)  # pairs within reach per span, about
    g0 = 0
    while g0 < span_lo.size:
        group = int(min(most, max(1.0, SPAN_GROUP_PAIRS / per_span)))
        t_mid = span_mid[g0:g0 + group] * dt
        middle, heading = motion_at(table, t_mid[:, None] * speeds)  # (G, N); clamped: an arrived vehicle stays
        found = _pairs_within_reach(middle, speeds, span_half[g0:g0 + group] * dt, bound, motion.slack)
        per_span = max(1.0, found[0].size / t_mid.size)  # the next group's size follows the density
        if found[0].size:
            best, bound = _screen_spans(motion, span_lo[g0:], span_hi[g0:], middle, heading, t_mid, *found, best,
                                        bound, widths)
        g0 += group
    return best


def probed_pairs(motion: FleetMotion, steps: int, bound: float) -> float:
    """The mean count of :func:`pairs_within_reach` for spans of ``PROBE_SPAN`` steps at ``PROBE_TIMES`` times spread
    over the ``steps`` sample steps; ``bound``: the nearest so far (m)."""
    times = np.floor(np.arange(1, PROBE_TIMES + 1) / (PROBE_TIMES + 1) * steps) * motion.dt
    where = positions_at(motion.table, times[:, None] * motion.speeds)
    tau = np.full(PROBE_TIMES, (PROBE_SPAN // 2) * motion.dt)
    return _pairs_within_reach(where, motion.speeds, tau, bound, motion.slack)[0].size / PROBE_TIMES


def span_steps(motion: FleetMotion, steps: int, bound: float) -> int:
    """Sample steps per span for :func:`_grid_pairs` (:func:`probed_pairs` counts ``P``; ``bound``: the nearest so far,
    m): a span of ``S`` steps costs the positions of the fleet at its middle and the refining of the pairs within reach
    there, about ``P (S / PROBE_SPAN)^2`` (the reach grows with the span); per step, ``(SPAN_COST_PAIRS N +
    P (S / PROBE_SPAN)^2) / S`` is least at ``S = PROBE_SPAN sqrt(SPAN_COST_PAIRS N / P)``, rounded to a power of two
    in ``SPAN_STEPS_RANGE``."""
    return _balanced_span(probed_pairs(motion, steps, bound), motion.table.length.size)


def _balanced_span(probed: float, n: int) -> int:
    """:func:`span_steps` from the probed pair count ``probed`` of ``n`` vehicles."""
    ideal = PROBE_SPAN * math.sqrt(SPAN_COST_PAIRS * n / max(1.0, probed))
    lo, hi = SPAN_STEPS_RANGE
    return int(2 ** round(math.log2(min(max(ideal, lo), hi))))


def speed_classes(speeds: np.ndarray) -> list[np.ndarray]:
    """The vehicles (indices, ascending) of each non-empty speed class (``SPEED_CLASSES``), fastest first."""
    rank = np.floor(np.log2(float(speeds.max()) / speeds))
    rank = np.minimum(np.nan_to_num(rank, nan=0.0, posinf=SPEED_CLASSES), SPEED_CLASSES - 1).astype(np.intp)
    return [members for members in (np.flatnonzero(rank == c) for c in range(SPEED_CLASSES)) if members.size]


def pairs_within_reach(middle: np.ndarray, speeds: np.ndarray, tau: np.ndarray, bound: float, slack: float
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every ``(span g, i, j)`` with ``i < j`` whose positions ``middle[g]`` ((G, N) complex, metres) are within
    ``_with_margin(bound + (v_i + v_j) tau[g]) + slack`` (m; ``tau`` (G,) seconds), the distance two vehicles of
    speeds ``v_i``, ``v_j`` (m/s) can close in ``tau`` seconds, and maybe a few a hair farther
    (``PAIR_SEARCH_ROUND_OFF`` of the reach and of the spans' extent: the caller's bounds decide).  Per pair of
    speed classes (:func:`speed_classes`), the points of every span lie on a uniform grid of cells as wide as the
    reach of the two classes' fastest (each span on cells of its own), so a pair within reach lies in the same or
    neighbouring cells; those are enumerated from the cells' ranges in the points sorted by cell."""
    x0, y0 = middle.real.min(axis=1), middle.imag.min(axis=1)  # per span
    x, y = middle.real - x0[:, None], middle.imag - y0[:, None]  # m from the span's corner
    extent = max(float(x.max()), float(y.max()), 1.0)
    classes = speed_classes(speeds)
    grids = [_SortedPoints(x, y, speeds, tau, members) for members in classes]
    span_of, first_of, second_of = [], [], []
    for a, points_a in enumerate(grids):
        for points_b in grids[a:]:
            reach = _with_margin(bound + (points_a.fastest + points_b.fastest) * float(tau.max())) + slack
            cell = max(reach * (1.0 + PAIR_SEARCH_ROUND_OFF), extent / MAX_GRID_SIDE)  # cells of two points within
            side = int(extent / cell) + 3  # reach differ by one at most; cells 1 .. side - 2 hold points
            key_b = points_b.keys(cell, side)
            if points_a is points_b:  # each pair once: the later points of its cell and the next, the next column's 3
                run, cells, ends = _runs(key_b)
                follows = np.zeros(cells.size, dtype=bool)  # the next occupied cell is the one above
                np.equal(cells[1:], cells[:-1] + 1, out=follows[:-1])
                above = np.where(follows, np.append(ends[1:], 0), ends)  # the end of the run's cell and the one above
                lo = np.concatenate([np.arange(1, key_b.size + 1), np.searchsorted(key_b, cells + (side - 1))[run]])
                hi = np.concatenate([above[run], np.searchsorted(key_b, cells + (side + 2))[run]])
            else:  # every point of class a against the 3 x 3 cells of class b around it
                run, cells, _ = _runs(points_a.keys(cell, side))
                lo = np.concatenate([np.searchsorted(key_b, cells + (shift - 1))[run] for shift in (-side, 0, side)])
                hi = np.concatenate([np.searchsorted(key_b, cells + (shift + 2))[run] for shift in (-side, 0, side)])
            for span, i, j in _near_pairs(points_a, points_b, lo, hi, bound + slack + PAIR_SEARCH_ROUND_OFF * extent):
                span_of.append(span)
                first_of.append(np.minimum(i, j))
                second_of.append(np.maximum(i, j))
    if not span_of:  # no pair within reach in any span (vehicles spread apart)
        empty = np.empty(0, dtype=np.intp)
        return empty, empty.copy(), empty.copy()
    return np.concatenate(span_of), np.concatenate(first_of), np.concatenate(second_of)


def native_pairs_within_reach(middle: np.ndarray, speeds: np.ndarray, tau: np.ndarray, bound: float, slack: float
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`pairs_within_reach` by the native kernel (:mod:`ccc_planner.native`: per span, a sweep over the points
    sorted by x, in double precision, within the reach widened by ``PAIR_SEARCH_ROUND_OFF``): every pair within reach
    and maybe a few a hair farther, not necessarily the same few nor in the same order (the caller's bounds decide);
    ``None`` where the kernel is not built or a position is not finite."""
    kernels = native.kernels
    if kernels is None or not np.isfinite(middle).all():  # (its sweep orders the points: finite ones)
        return None
    spans = middle.shape[0]
    x, y = np.ascontiguousarray(middle.real), np.ascontiguousarray(middle.imag)
    found = kernels.pairs_within_reach(x, y, spans, np.ascontiguousarray(speeds, dtype=float),
                                       np.ascontiguousarray(tau, dtype=float), bound + slack,
                                       1.0 + PAIR_SEARCH_ROUND_OFF)
    span, first, second = (np.frombuffer(part, dtype=np.intp) for part in found)
    return span, first, second


def _pairs_within_reach(middle: np.ndarray, speeds: np.ndarray, tau: np.ndarray, bound: float, slack: float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`native_pairs_within_reach` where it is built, else :func:`pairs_within_reach` (the same pairs within
    reach)."""
    found = native_pairs_within_reach(middle, speeds, tau, bound, slack)
    return pairs_within_reach(middle, speeds, tau, bound, slack) if found is None else found


def _near_pairs(points_a: _SortedPoints, points_b: _SortedPoints, lo: np.ndarray, hi: np.ndarray, extra: float
                ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The (span, vehicle of a, vehicle of b) of the candidates ``(c mod |a|, p)`` for ``p`` in ``[lo[c], hi[c])``
    (points of a and b in their sorted order) within the sum of their reaches plus ``extra`` (m), widened by
    ``PAIR_SEARCH_ROUND_OFF``: in single precision (faster), widened by far more than its round-off, so a superset
    of them.  ``PAIR_SEARCH_CANDIDATES`` candidates at a time."""
    counts = np.maximum(hi - lo, 0)
    ends = np.cumsum(counts)
    cuts = np.searchsorted(ends, np.arange(PAIR_SEARCH_CANDIDATES, int(ends[-1]) if ends.size else 0,
                                           PAIR_SEARCH_CANDIDATES), side="right")
    index = np.int32 if max(int(ends[-1]) if ends.size else 0, lo.size) < 2 ** 31 else np.intp  # (faster)
    for r0, r1 in zip([0, *cuts.tolist()], [*cuts.tolist(), lo.size]):
        part = counts[r0:r1]
        total = int(part.sum())
        if not total:
            continue
        owner = np.repeat(np.arange(r0, r1, dtype=index) % points_a.x.size, part)  # sorted indices into a
        other = np.arange(total, dtype=index)  # into b
        other += np.repeat((lo[r0:r1] - (np.cumsum(part) - part)).astype(index), part)
        dx = np.take(points_a.x, owner) - np.take(points_b.x, other)
        dy = np.take(points_a.y, owner) - np.take(points_b.y, other)
        limit = np.take(points_a.reach, owner) + np.take(points_b.reach, other)
        limit += np.float32(extra)
        limit *= np.float32(1.0 + PAIR_SEARCH_ROUND_OFF)
        dx *= dx
        dy *= dy
        dx += dy
        limit *= limit
        near = np.flatnonzero(dx <= limit)
        span, i = points_a.where(np.take(owner, near))
        yield span, i, points_b.where(np.take(other, near))[1]


def _runs(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of equal values of the sorted ``key``: each element's run, each run's value and end (exclusive)."""
    new = np.ones(key.size, dtype=bool)
    np.not_equal(key[1:], key[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    run = np.cumsum(new)
    run -= 1
    return run, key[starts], np.append(starts[1:], key.size)


class _SortedPoints:
    """The points ``(x[g, m], y[g, m])`` (m, >= 0) of the vehicles ``members`` (a speed class) in every span ``g``,
    flat in (span, member) order until :meth:`keys` sorts them by grid cell: ``x``, ``y`` and ``reach`` (m: the
    speed times ``tau[g]`` (s)) in the current order; ``fastest`` is the class's top speed (m/s)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, speeds: np.ndarray, tau: np.ndarray, members: np.ndarray
                 ) -> None:
        self.members = members
        self.fastest = float(speeds[members].max())
        self._x, self._y = x[:, members], y[:, members]
        self._reach = (tau[:, None] * speeds[members]).ravel()
        self.order = np.arange(self._reach.size)
        self.x, self.y, self.reach = self._x.ravel(), self._y.ravel(), self._reach

    def keys(self, cell: float, side: int) -> np.ndarray:
        """The points' grid cells, sorted, and the points in that order: span ``g`` owns the cells
        ``[g side^2, (g + 1) side^2)``, column and row ``1 + floor(x / cell)`` (the outer ones stay empty)."""
        groups, count = self._x.shape
        small = side * side <= 1 << 16  # a span's cells fit 16 bits: sorted span by span (a radix sort)
        local = np.floor(self._x / cell).astype(np.uint16 if small else np.intp)
        local += 1
        local *= side
        local += np.floor(self._y / cell).astype(local.dtype)
        local += 1
        if small:
            order = np.argsort(local, axis=1, kind="stable")
            key = np.take_along_axis(local, order, axis=1).astype(np.intp)
            key += (np.arange(groups) * (side * side))[:, None]
            order += (np.arange(groups) * count)[:, None]
            self.order, key = order.ravel(), key.ravel()
        else:
            local += (np.arange(groups) * (side * side))[:, None]
            self.order = np.argsort(local.ravel())
            key = local.ravel()[self.order]
        self.x = np.take(self._x.ravel(), self.order).astype(np.float32)
        self.y = np.take(self._y.ravel(), self.order).astype(np.float32)
        self.reach = np.take(self._reach, self.order).astype(np.float32)
        return key

    def where(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Span and vehicle of the points ``index`` (in the current order)."""
        span, member = np.divmod(np.take(self.order, index), self.members.size)
        return span, self.members[member]


def _halvings(span: int) -> tuple[int, ...]:
    """The block widths ``span / 2, span / 4, ...`` down to ``REFINE_LAST`` steps (at least one width)."""
    widths = []
    width = span // 2
    while width >= REFINE_LAST:
        widths.append(width)
        width //= 2
    return tuple(widths) or (max(1, span),)


def _with_margin(distance: float | np.ndarray) -> float | np.ndarray:
    """``distance`` (m) widened so that the screens keep ties and cover the round-off of their bounds."""
    return distance * (1.0 + 1e-9) + 1e-300


def _screen_spans(motion: FleetMotion, span_lo: np.ndarray, span_hi: np.ndarray, middle: np.ndarray,
                  heading: np.ndarray, t_mid: np.ndarray, span: np.ndarray, i: np.ndarray, j: np.ndarray, best: _Best,
                  bound: float, widths: Sequence[int]) -> tuple[_Best, float]:
    """The nearest of ``best`` and the pairs ``(i[c], j[c])`` over the spans ``span[c]`` (indices into ``span_lo``,
    ``span_hi`` (steps), ``middle`` and ``heading`` (the positions (m) and unit tangents there, (G, N)) and ``t_mid``
    (s)): the pairs that can beat the bound (m) over their span (:func:`may_come_within`) are refined
    (:func:`_refine`, blocks of ``widths`` steps).  Returns the nearest and the bound."""
    p_i, p_j = middle[span, i], middle[span, j]
    t = t_mid[span]
    live = (t <= motion.ends[i]) & (t <= motion.ends[j])
    if live.any():
        bound = min(bound, float(np.abs(p_i - p_j)[live].min()))
    lo, hi = span_lo[span], span_hi[span]
    near = may_come_within(motion, i, j, t, lo * motion.dt, (hi - 1) * motion.dt, p_i, p_j, _with_margin(bound),
                           (heading[span, i], heading[span, j]))
    return _refine(motion, i[near], j[near], lo[near], hi[near], best, bound, widths)


def _refine(motion: FleetMotion, i: np.ndarray, j: np.ndarray, k0: np.ndarray, k1: np.ndarray, best: _Best,
            bound: float, widths: Sequence[int]) -> tuple[_Best, float]:
    """The nearest of ``best`` and pairs ``(i[c], j[c])`` over the sample steps ``[k0[c], k1[c])``, coarse to fine:
    each range is cut into blocks of ``widths[0]`` steps, the pair's motion at a block's middle bounds its
    distance over the block (:func:`may_come_within`), the blocks that can beat ``bound`` (m, a live distance that
    occurs) are refined with ``widths[1:]`` and, at the last width, scanned step by step.  Returns the nearest
    and the bound."""
    table, speeds, ends, dt = motion.table, motion.speeds, motion.ends, motion.dt
    width = widths[0]
    fan = int(-(-int(np.max(k1 - k0, initial=0)) // width))
    rows = max(1, MIDDLE_CHUNK // max(1, fan))
    for lo in range(0, i.size, rows):
        a, b = np.repeat(i[lo:lo + rows], fan), np.repeat(j[lo:lo + rows], fan)
        start = (k0[lo:lo + rows, None] + width * np.arange(fan)).ravel()
        stop = np.minimum(start + width, np.repeat(k1[lo:lo + rows], fan))
        inside = start < stop
        a, b, start, stop = a[inside], b[inside], start[inside], stop[inside]
        mid = start + (stop - start) // 2
        t_mid = mid * dt
        p_a, tangent_a = motion_at(table, t_mid * speeds[a], a)
        p_b, tangent_b = motion_at(table, t_mid * speeds[b], b)
        live = (t_mid <= ends[a]) & (t_mid <= ends[b])
        if live.any():
            bound = min(bound, float(np.abs(p_a - p_b)[live].min()))
        near = may_come_within(motion, a, b, t_mid, start * dt, (stop - 1) * dt, p_a, p_b, _with_margin(bound),
                               (tangent_a, tangent_b))
        if len(widths) > 1:
            best, bound = _refine(motion, a[near], b[near], start[near], stop[near], best, bound, widths[1:])
        else:
            best = _scan(table, speeds, ends, dt, start[near], stop[near], a[near], b[near], best, width)
        bound = min(bound, best[0])
    return best, bound


def _nearest_at_start(pos: np.ndarray) -> _Best:
    """The nearest two vehicles at t = 0 (``pos``: their positions then, complex metres): (distance m, 0.0, i, j),
    the distance computed as :func:`_scan` does."""
    from scipy.spatial import cKDTree

    points = np.column_stack([pos.real, pos.imag])
    neighbour = cKDTree(points).query(points, k=2)[1]
    own = np.arange(pos.size)
    other = np.where(neighbour[:, 0] == own, neighbour[:, 1], neighbour[:, 0])  # duplicates: either order
    i = int(np.argmin(np.abs(pos - pos[other])))
    i, j = sorted((i, int(other[i])))
    return float(np.abs(pos[i] - pos[j])), 0.0, i, j


__all__ = ["ALL_PAIRS_VEHICLES", "MAX_SEPARATION_STEPS", "SEPARATION_RESOLUTION", "FleetMotion", "PathTable",
           "fleet_motion", "largest_acceleration", "may_come_within", "min_separation", "motion_at",
           "native_pairs_within_reach", "pairs_within_reach", "path_table", "positions_at", "probed_pairs",
           "span_steps", "speed_classes"]
