"""Poses every ``step`` metres along a planned path (arc-length parameter ``s``).

:func:`sample_trajectory` turns a :class:`~ccc_planner.geometry.Trajectory`
into arrays of arc length ``s`` (metres from the start), position ``x, y``
(metres), heading ``theta`` (radians) and signed curvature (1/m):

* ``s`` holds every multiple of ``step`` below the path length, every segment
  boundary (so both changeover points) exactly once, and the exact end
  ``s = traj.length``; consecutive samples are at most ``step`` apart (up to a
  round-off of ``SAMPLE_SNAP * step``: a grid point that close to a boundary is
  merged into the boundary) and more than ``MERGE_GAP`` of the path's scale
  apart (closer samples are merged, the later kept: a boundary over a grid
  point, the end over a boundary; the gap then grows by at most that much);
* boundaries carry the planner's own join poses and the last sample is the
  goal position, so nothing drifts; inside a segment poses come from the
  closed-form chord of a constant-curvature piece (exact for straights and for
  very large radii), vectorised with numpy;
* ``theta`` is **continuous (unwrapped)**: it starts at ``start.theta`` and
  adds ``curvature * ds``, so a full loop ends 2*pi away from where it began;
  at a join and at the end it equals the planner's heading plus the multiple of
  2*pi that keeps it continuous.  :attr:`Samples.theta_wrapped` gives
  ``(-pi, pi]``;
* ``curvature`` at a join is that of the segment starting there; the end
  sample gets the last segment's.

The empty path (start = goal, length 0) gives one sample at the start.  (The time a sample is due at a
constant speed: :func:`ccc_planner.tracking.arrival_stamps_ns`.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .geometry import TWO_PI, Segment, Trajectory, positive_finite
from .tolerances import MERGE_GAP, SAMPLE_SNAP

#: At most this many samples are produced; a finer step raises InvalidInputError.
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class Samples:
    """Poses along a path, all arrays of the same length ``n >= 1``.

    Attributes:
        s: arc length from the start, metres, strictly increasing (0 first, the path length last).
        x, y: position, metres.
        theta: heading, radians, continuous (unwrapped) from the start heading.
        curvature: signed curvature, 1/m (> 0 left turn, 0 straight); at a join the
            curvature of the segment that starts there, at the end the last segment's.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    curvature: np.ndarray

    def __len__(self) -> int:
        return int(self.s.shape[0])

    @property
    def theta_wrapped(self) -> np.ndarray:
        """Heading wrapped to ``(-pi, pi]`` (radians)."""
        wrapped = np.mod(self.theta + math.pi, TWO_PI)
        wrapped = np.where(wrapped <= 0.0, wrapped + TWO_PI, wrapped)
        return wrapped - math.pi


def _nearest_turn(angle: float, reference: float) -> float:
    """``angle + 2*pi*n`` (radians) closest to ``reference``."""
    return angle + TWO_PI * round((reference - angle) / TWO_PI)


def _segment_poses(seg: Segment, theta0: float, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses ``ds`` metres into ``seg`` (from its stored start, heading ``theta0`` unwrapped).

    Uses p(ds) = p0 + ds * sinc(kappa ds / 2) * (cos, sin)(theta0 + kappa ds / 2).
    """
    kappa = seg.curvature
    half = 0.5 * kappa * ds
    # np.sinc(x) = sin(pi x) / (pi x), exact at 0
    chord = ds * np.sinc(half / math.pi)
    mid = theta0 + half
    x = seg.start.x + chord * np.cos(mid)
    y = seg.start.y + chord * np.sin(mid)
    return x, y, theta0 + kappa * ds


def _round_up(value: float) -> float:
    """``value`` (> 0) rounded up to three significant digits."""
    unit = 10.0 ** (math.floor(math.log10(value)) - 2)
    return math.ceil(value / unit * (1 - 1e-12)) * unit


def _validated_step(traj: Trajectory, step: object) -> float:
    value = positive_finite(step, "step")
    count = math.floor(traj.length / value) + len(traj.segments) + 1
    if count > MAX_SAMPLES:
        raise InvalidInputError(
            "step", step,
            f"gives about {count} samples of a {traj.length:.6g} m path, more than {MAX_SAMPLES}; "
            f"use a step of at least {_round_up(traj.length / (MAX_SAMPLES - len(traj.segments) - 2)):.3g} m",
        )
    return value


def _local_grid(lo: float, hi: float, step: float) -> np.ndarray:
    """Distances (metres, from ``lo``) of the global grid points ``n * step`` in ``[lo, hi)``.

    Includes 0 (the boundary ``lo``); grid points within ``SAMPLE_SNAP * step`` of ``lo``
    or ``hi`` are dropped (merged into the boundary).
    """
    first = math.ceil(lo / step)
    last_index = math.floor(hi / step)
    grid = step * np.arange(first, last_index + 1, dtype=float)
    keep = (grid > lo + SAMPLE_SNAP * step) & (grid < hi - SAMPLE_SNAP * step)
    return np.concatenate(([0.0], grid[keep] - lo))


def sample_trajectory(traj: Trajectory, step: float) -> Samples:
    """Sample ``traj`` every ``step`` metres (see the module docstring for the rules).

    Args:
        traj: a planned path.
        step: sample spacing in metres, finite and > 0.

    Raises:
        InvalidInputError: ``step`` not finite / not > 0, or so small that more
            than ``MAX_SAMPLES`` samples would be needed.
    """
    step = _validated_step(traj, step)
    start = traj.start
    parts_s, parts_x, parts_y, parts_th, parts_k = [], [], [], [], []
    offset = 0.0
    theta = float(start.theta)
    for seg in traj.segments:
        theta = _nearest_turn(float(seg.start.theta), theta)
        ds = _local_grid(offset, offset + seg.length, step)
        x, y, th = _segment_poses(seg, theta, ds)
        x[0], y[0] = seg.start.x, seg.start.y
        parts_s.append(offset + ds)
        parts_x.append(x)
        parts_y.append(y)
        parts_th.append(th)
        parts_k.append(np.full(ds.shape, seg.curvature))
        theta += seg.curvature * seg.length
        offset += seg.length
    end_theta = _nearest_turn(float(traj.goal.theta), theta)
    end_kappa = traj.segments[-1].curvature if traj.segments else 0.0
    parts_s.append(np.array([traj.length if traj.segments else 0.0]))
    parts_x.append(np.array([float(traj.goal.x)]))
    parts_y.append(np.array([float(traj.goal.y)]))
    parts_th.append(np.array([end_theta]))
    parts_k.append(np.array([end_kappa]))
    if not traj.segments:
        parts_x[-1][0], parts_y[-1][0], parts_th[-1][0] = start.x, start.y, start.theta
    arrays = [np.concatenate(p) for p in (parts_s, parts_x, parts_y, parts_th, parts_k)]
    keep = _merged(arrays[0], min(MERGE_GAP * _path_scale(traj), 0.5 * step))
    return Samples(*(a[keep] for a in arrays))


def _path_scale(traj: Trajectory) -> float:
    """max(1, |AB|, length, r_min) of the path (metres), the scale its tolerances are relative to."""
    return max(1.0, math.dist(traj.start[:2], traj.goal[:2]), traj.length, traj.r_min)


def _merged(s: np.ndarray, gap: float) -> np.ndarray:
    """Which of the samples at arc lengths ``s`` (metres, non-decreasing) to keep so that consecutive kept ones
    are more than ``gap`` apart: of a closer pair the later (a join over a grid point, the end over a join), but
    never the first sample (the start), nor the last (the end) of a path of more than one sample."""
    keep = np.ones(s.shape, dtype=bool)
    while True:
        idx = np.flatnonzero(keep)
        close = np.flatnonzero(np.diff(s[idx]) <= gap)
        if close.size == 0:
            return keep
        if idx.size == 2:  # the start and the end of a path shorter than the gap: both stay
            return keep if s[idx[1]] > s[idx[0]] else np.eye(1, s.size, s.size - 1, dtype=bool)[0]
        earlier, later = idx[close], idx[close + 1]
        keep[np.where(earlier == 0, later, earlier)] = False
        keep[-1] = True


__all__ = ["MAX_SAMPLES", "Samples", "sample_trajectory"]
