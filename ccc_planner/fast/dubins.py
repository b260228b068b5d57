"""Dubins candidates of one pair on Python floats: the float twin of :mod:`ccc_planner.dubins` (Dubins 1957;
paper Section 2).

The geometric construction on the circle centres, word by word, with the same degenerate cases as the
vectorised module (see its docstring): :func:`candidate_pieces` is the twin of
:func:`ccc_planner.dubins.candidate_pieces`, :func:`dubins_scale` of :func:`ccc_planner.dubins.dubins_scale`.
"""

from __future__ import annotations

import math

from ..families import TURN_SIGN, WORDS
from ..geometry import Pose, heading_on_circle, normal_gap, turning_center, unsigned_angle
from ..tolerances import EXIST_SLACK, LENGTH_SNAP

__all__ = ["candidate_pieces", "dubins_scale"]


def _local_poses(start: Pose, goal: Pose) -> tuple[Pose, Pose]:
    """Both poses with the start position moved to the origin (headings unchanged)."""
    return Pose(0.0, 0.0, start.theta), Pose(goal.x - start.x, goal.y - start.y, goal.theta)


def _centre_vector(a: Pose, b: Pose, r1: float, r3: float
                   ) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float], float]:
    """Centres c1 (at ``a``, radius ``r1``) and c3 = c1 + v (at ``b``, ``r3``), v and |v| (metres).

    ``v = (b - a) + r1 (n(beta) - n(alpha)) + (r3 - r1) n(beta)`` with the
    difference of the unit normals by half angles, so ``v`` keeps its full
    relative precision when the two circles (nearly) coincide.
    """
    c1 = turning_center(a, r1)
    gap_x, gap_y, _ = normal_gap(a.theta, b.theta)
    vx = (b.x - a.x) - r1 * gap_x - (r3 - r1) * math.sin(b.theta)
    vy = (b.y - a.y) - r1 * gap_y + (r3 - r1) * math.cos(b.theta)
    return c1, (c1[0] + vx, c1[1] + vy), (vx, vy), math.hypot(vx, vy)


def _inner_tangent_squared(a: Pose, b: Pose, r1: float) -> float:
    """|c3 - c1|^2 - 4 r^2 (m^2) for r3 = -r1 (LSR / RSL), without cancellation.

    With w = b - a and s = n(alpha) + n(beta): |w - r1 s|^2 - 4 r^2 =
    |w|^2 - 2 r1 w.s - 4 r^2 sin^2(h), h = (beta - alpha) / 2.
    """
    sin_h = normal_gap(a.theta, b.theta)[2]
    wx, wy = b.x - a.x, b.y - a.y
    sx = -(math.sin(a.theta) + math.sin(b.theta))
    sy = math.cos(a.theta) + math.cos(b.theta)
    return wx * wx + wy * wy - 2.0 * r1 * (wx * sx + wy * sy) - 4.0 * r1 * r1 * sin_h * sin_h


def _csc_lengths(word: str, a: Pose, b: Pose, r: float, scale: float) -> tuple[float, float, float] | None:
    """Piece lengths (metres) of the CSC word, or ``None`` if it does not exist.

    The straight leaves circle 1 with heading ``phi``; with ``n(phi)`` the left
    normal, ``c3 - c1 = d u(phi) + (s3 - s1) r n(phi)``.
    """
    s1, s3 = TURN_SIGN[word[0]], TURN_SIGN[word[2]]
    _, _, (vx, vy), dist = _centre_vector(a, b, s1 * r, s3 * r)
    if s1 == s3:
        if dist <= LENGTH_SNAP * scale:
            straight, phi = 0.0, a.theta
        else:
            straight, phi = dist, math.atan2(vy, vx)
    else:
        if dist < 2.0 * r * (1.0 - EXIST_SLACK):
            return None
        straight = math.sqrt(max(_inner_tangent_squared(a, b, s1 * r), 0.0))
        phi = math.atan2(vy, vx) - math.atan2(2.0 * s3 * r, straight)
        if straight <= LENGTH_SNAP * scale:
            straight = 0.0
    eta = unsigned_angle(s1 * (phi - a.theta))
    zeta = unsigned_angle(s3 * (b.theta - phi))
    return eta * r, straight, zeta * r


def _ccc_lengths(word: str, a: Pose, b: Pose, r: float, scale: float) -> list[tuple[float, float, float]]:
    """Piece lengths (metres) of both CCC solutions, shorter first; ``[]`` if the word does not exist.

    The middle centre is at distance ``2 r`` from both terminal centres (circle
    intersection); coincident terminal circles leave it undetermined and the
    word is reported as not existing.
    """
    s = TURN_SIGN[word[0]]
    c1, c3, (vx, vy), dist = _centre_vector(a, b, s * r, s * r)
    if dist <= LENGTH_SNAP * scale or dist > 4.0 * r * (1.0 + EXIST_SLACK):
        return []
    vx, vy = vx / dist, vy / dist
    height = math.sqrt(max(4.0 * r * r - 0.25 * dist * dist, 0.0))
    mx, my = 0.5 * (c1[0] + c3[0]), 0.5 * (c1[1] + c3[1])
    solutions = []
    for side in (1.0, -1.0):
        c2 = (mx - side * height * vy, my + side * height * vx)
        t1 = (0.5 * (c1[0] + c2[0]), 0.5 * (c1[1] + c2[1]))
        t3 = (0.5 * (c3[0] + c2[0]), 0.5 * (c3[1] + c2[1]))
        th1 = heading_on_circle(c1, s * r, t1)
        th3 = heading_on_circle(c3, s * r, t3)
        eta = unsigned_angle(s * (th1 - a.theta))
        mu = unsigned_angle(-s * (th3 - th1))
        zeta = unsigned_angle(s * (b.theta - th3))
        solutions.append((eta * r, mu * r, zeta * r))
    solutions.sort(key=math.fsum)  # stable: side +1 first on a tie
    return solutions


def dubins_scale(start: Pose, goal: Pose, r_min: float) -> float:
    """The Dubins scale ``max(r_min, |b - a|)`` (metres) of one pair."""
    return max(r_min, math.hypot(goal.x - start.x, goal.y - start.y))


def candidate_pieces(start: Pose, goal: Pose, r_min: float) -> list[tuple[int, tuple[float, float, float]]]:
    """The piece lengths (metres) of every candidate that exists, with its index into ``CANDIDATE_NAMES``, in
    that order: :func:`ccc_planner.dubins.dubins_candidates` of validated input without building the paths."""
    a, b = _local_poses(start, goal)
    scale = dubins_scale(start, goal, r_min)
    out = []
    for index, word in enumerate(WORDS[:4]):
        lengths = _csc_lengths(word, a, b, r_min, scale)
        if lengths is not None:
            out.append((index, lengths))
    for index, word in ((4, "LRL"), (6, "RLR")):
        out += [(index + i, lengths) for i, lengths in enumerate(_ccc_lengths(word, a, b, r_min, scale))]
    return out
