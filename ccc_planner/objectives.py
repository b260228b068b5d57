"""The ranking keys of the objectives (paper Section 6: fewest changeovers, then peak curvature, then jump).

``paper``: fewest changeover points (joins where the curvature changes, beyond ``CHANGEOVER_TOL``), then the
lowest peak |curvature|, then the smallest curvature jump.  ``smoothest``: the largest smallest radius, then
the smallest jump, then the paper key.  :func:`paper_terms` is the one definition on floats, used for built
paths (:func:`paper_key`, :func:`smooth_key`) and by the float search (:func:`ccc_planner.fast.objectives.member_keys`);
:func:`member_keys` is its vectorised twin (the same operations on arrays of members).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .ccc import FamilyGeometry, FamilyMember
from .geometry import Trajectory
from .tolerances import CHANGEOVER_TOL, KEY_DECIMALS

__all__ = ["is_changeover", "member_keys", "paper_key", "paper_terms", "round_key", "smooth_key"]

_KEY_SCALE = 10.0**KEY_DECIMALS


def is_changeover(kappa_a: float, kappa_b: float) -> bool:
    """Whether curvature ``kappa_a`` -> ``kappa_b`` (1/m) is a changeover (they differ beyond ``CHANGEOVER_TOL``
    relative to the larger)."""
    return abs(kappa_a - kappa_b) > CHANGEOVER_TOL * max(abs(kappa_a), abs(kappa_b))


def round_key(x: float) -> float:
    """``x`` to ``KEY_DECIMALS`` decimals as ``numpy.round`` does it (scale, round half to even, unscale)."""
    return round(x * _KEY_SCALE) / _KEY_SCALE if math.isfinite(x) else x


def paper_terms(kappas: Sequence[float]) -> tuple[int, float, float]:
    """Paper objective of the curvatures (1/m) of a path's pieces in order (empty pieces left out):
    changeovers, peak |curvature| and largest jump (1/m), both rounded by :func:`round_key`."""
    changeovers, jump, peak = 0, 0.0, 0.0
    for a, b in zip(kappas, kappas[1:]):
        if is_changeover(a, b):
            changeovers += 1
            jump = max(jump, abs(a - b))
    for kappa in kappas:
        peak = max(peak, abs(kappa))
    return changeovers, round_key(peak), round_key(jump)


def paper_key(p: Trajectory) -> tuple[int, float, float]:
    """Paper objective of a built path: :func:`paper_terms` of its segments' curvatures."""
    return paper_terms([s.curvature for s in p.segments])


def smooth_key(p: Trajectory) -> tuple:
    """Smoothest objective of a built path: minus its smallest |radius| (m, rounded), its curvature jump, then
    :func:`paper_key`."""
    paper = paper_key(p)
    return (-round_key(p.min_abs_radius), paper[2]) + paper


def member_keys(g: FamilyGeometry, m: FamilyMember) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paper objective of members, vectorised: changeovers, peak |curvature| (1/m), largest jump (1/m)."""
    present = [m.len1 > 0.0, m.len2 > 0.0, m.len3 > 0.0]
    kappa2 = np.where(m.phi2 == 0.0, 0.0, m.kappa2)
    kappas = [1.0 / g.r1, kappa2, 1.0 / g.r3]
    zero = np.zeros(np.shape(m.length))
    changeovers, jump, peak = zero.copy(), zero.copy(), zero.copy()
    joins = (
        (0, 1, present[0] & present[1]),
        (1, 2, present[1] & present[2]),
        (0, 2, present[0] & present[2] & ~present[1]),  # empty middle: first and last arcs meet
    )
    for i, j, adjacent in joins:
        step = np.abs(kappas[i] - kappas[j])
        differ = adjacent & (step > CHANGEOVER_TOL * np.maximum(np.abs(kappas[i]), np.abs(kappas[j])))
        changeovers += differ
        jump = np.maximum(jump, np.where(differ, step, 0.0))
    for i in range(3):
        peak = np.maximum(peak, np.where(present[i], np.abs(kappas[i]), 0.0))
    return changeovers, np.round(peak, KEY_DECIMALS), np.round(jump, KEY_DECIMALS)
