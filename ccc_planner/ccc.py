"""The Circle-Circle-Circle family C^{r1} C^{r2} C^{r3} (paper Sections 4 and 5).

For a start A = (a, alpha), a goal B = (b, beta) and signed terminal radii
r1, r3 (metres) this module evaluates every member of the family, vectorised
over any broadcast shape of queries and hyperbola parameters k (radians):

* eq. (centres o1 and o3): ``o1 = a + r1 (-sin alpha, cos alpha)``, likewise o3;
* Theorem (locus of o2): the hyperbola with foci o1, o3, semi-axes
  ``a_bar = |r3 - r1| / 2``, ``c_bar = d(o1, o3) / 2``,
  ``b_bar = sqrt(c_bar**2 - a_bar**2)``, and eq. (o2 of k)
  ``o2 = R [a_bar sec k, b_bar tan k] + (o1 + o3) / 2``; right branch
  k in [-pi/2, pi/2), left branch k in [pi/2, 3pi/2);
* Table (analytical expressions of r2): ``r2 = r1 + sigma * s`` with
  ``s = d(o2, o1)`` and the sign sigma read from the table -- see
  :func:`r2_from_table`.  (The compact sign formula printed under the table
  is wrong when r1 = r3: it can never give LRL, so it is not used.)
* Table (classification of trajectories): :func:`classification_word`;
* eq. (changeover points): ``c1 = (r2 o1 - r1 o2) / (r2 - r1)``, likewise c2;
* Lemma (jump discontinuities): the k_a, k_b where c1 = a or c2 = b,
  :func:`jump_parameters`;
* Corollary (k = +-pi/2 is a straight line), represented exactly.

Numerics.  From the table, sigma = psi * sign(cos k) with one constant
``psi = -sign(r1 - r3)`` (``-sign(r1)`` when r1 = r3) per family.  Writing
``w1 = sigma (o2 - o1) / s`` and ``w3 = -tau (o2 - o3) / d(o2, o3)`` (tau the
sign of r3 - r2) gives closed forms that stay finite through k = +-pi/2::

    w1 = psi R [a_bar + c_bar cos k, b_bar sin k] / (c_bar + a_bar cos k)
    w3 = psi R [a_bar - c_bar cos k, b_bar sin k] / (c_bar - a_bar cos k)
    c1 = o1 - r1 w1,   c2 = o3 - r3 w3
    kappa2 = 1 / r2 = cos k / (r1 cos k + psi (c_bar + a_bar cos k))

so the middle curvature is exactly 0 at k = +-pi/2 and the middle arc length
is computed from its chord (``chord * asin(x) / x``), which loses nothing as
the radius grows without bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from . import native
from .families import HALF_PI, POLES
from .geometry import TWO_PI, Pose, Segment, Trajectory, normal_gap, turning_center
from .tolerances import (
    ANGLE_SNAP,
    BRACKET_FLOOR,
    CENTRE_DISTANCE_TOL,
    CIRCLE_LIMIT_TOL,
    COS_K_ZERO,
    CURVATURE_LIMIT_SLACK,
    CURVATURE_SLACK,
    LOOP_MARGIN,
    ROOT_TOL_FRACTION,
    TOUCH_TOL,
    TWO_ULPS,
)


def wrap_k(k: np.ndarray | float) -> np.ndarray:
    """Map hyperbola parameters (radians) into [-pi/2, 3pi/2)."""
    return np.mod(np.asarray(k, dtype=float) + HALF_PI, TWO_PI) - HALF_PI


def r2_from_table(r1: float, r3: float, k: float, s: float) -> float:
    """Signed middle radius r2 (metres) from the paper's Table of r2 expressions.

    ``s = d(o2, o1)``.  Rows are the signs of (r1, r3); columns the branch of
    k and whether |r1| >= |r3|.
    """
    right = math.cos(k) > 0.0 or (math.cos(k) == 0.0 and k < 0.0)
    r1_ge_r3 = abs(r1) >= abs(r3)
    if r1 > 0 and r3 > 0:
        minus = r1_ge_r3 if right else not r1_ge_r3
    elif r1 < 0 and r3 < 0:
        minus = (not r1_ge_r3) if right else r1_ge_r3
    elif r1 > 0 > r3:
        minus = right
    else:
        minus = not right
    return r1 - s if minus else r1 + s


def classification_word(r1: float, r3: float, k: float) -> str:
    """The CCC type (e.g. ``"LRL"``) from the paper's classification Table."""
    right = math.cos(k) > 0.0 or (math.cos(k) == 0.0 and k < 0.0)
    r1_ge_r3 = abs(r1) >= abs(r3)
    if r1 > 0 and r3 > 0:
        return "LRL" if right == r1_ge_r3 else "LLL"
    if r1 < 0 and r3 < 0:
        return "RLR" if right == r1_ge_r3 else "RRR"
    if r1 > 0 > r3:
        return "LRR" if right else "LLR"
    return "RLL" if right else "RRL"


@dataclass(frozen=True)
class FamilyGeometry:
    """Fixed quantities of one family (or a batch of families), all arrays.

    Lengths in metres, angles in radians.  ``exists`` is False where the
    hyperbola does not exist (d(o1, o3) < |r3 - r1|, or o1 = o3).  ``abs_r1`` ..
    ``psi_b_bar`` are products every evaluation needs (``psi * b_bar``); ``touch`` is the chord
    (metres) below which c1 = c2 (the Circle-Circle limit).
    """

    ax: np.ndarray
    ay: np.ndarray
    alpha: np.ndarray
    bx: np.ndarray
    by: np.ndarray
    beta: np.ndarray
    r1: np.ndarray
    r3: np.ndarray
    o1x: np.ndarray
    o1y: np.ndarray
    o3x: np.ndarray
    o3y: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    a_bar: np.ndarray
    b_bar: np.ndarray
    c_bar: np.ndarray
    psi: np.ndarray
    cos_alpha: np.ndarray
    sin_alpha: np.ndarray
    cos_beta: np.ndarray
    sin_beta: np.ndarray
    abs_r1: np.ndarray
    abs_r3: np.ndarray
    sign_r1: np.ndarray
    sign_r3: np.ndarray
    psi_b_bar: np.ndarray
    touch: np.ndarray
    exists: np.ndarray

    @cached_property
    def _stacked(self) -> np.ndarray:
        """Every field but ``exists`` as one array (22, ...): selecting families is then one indexing
        operation instead of 22 (a solve selects families about five times)."""
        return np.stack([getattr(self, f) for f in _FLOAT_FIELDS])

    @classmethod
    def _of_stacked(cls, stacked: np.ndarray, exists: np.ndarray) -> FamilyGeometry:
        g = cls(*stacked, exists)
        g.__dict__["_stacked"] = stacked  # the fields are its rows
        return g

    def take(self, index) -> FamilyGeometry:
        """The families at ``index`` (any numpy index of the fields; a tuple indexes several axes)."""
        key = index if isinstance(index, tuple) else (index,)
        return FamilyGeometry._of_stacked(self._stacked[(slice(None), *key)], self.exists[key])

    @staticmethod
    def concatenate(parts: list[FamilyGeometry]) -> FamilyGeometry:
        """The families of 1-D ``parts``, one after the other."""
        return FamilyGeometry._of_stacked(np.concatenate([p._stacked for p in parts], axis=1),
                                          np.concatenate([p.exists for p in parts]))

    def expanded(self) -> FamilyGeometry:
        """Every field with a trailing axis, so parameters k of shape (F, P) broadcast against it."""
        return FamilyGeometry._of_stacked(self._stacked[:, :, None], self.exists[:, None])

    def native_columns(self) -> tuple[np.ndarray, np.ndarray]:
        """The fields as the native kernels read them: every float field stacked (rows of :data:`NATIVE_FIELDS`),
        C-contiguous, and ``exists``, C-contiguous."""
        return np.ascontiguousarray(self._stacked), np.ascontiguousarray(self.exists)


_FLOAT_FIELDS = tuple(f for f in FamilyGeometry.__dataclass_fields__ if f != "exists")
#: The rows of :meth:`FamilyGeometry.native_columns` the native kernels read, in their order (``kernels.c``).
NATIVE_FIELDS = tuple(_FLOAT_FIELDS.index(name) for name in (
    "r1", "r3", "nx", "ny", "a_bar", "c_bar", "psi", "cos_alpha", "sin_alpha", "cos_beta", "sin_beta", "abs_r1",
    "abs_r3", "sign_r1", "sign_r3", "psi_b_bar", "touch"))
#: The constants the native kernels use, in their order (``kernels.c``: ``Constants``): the very floats of the
#: numpy twins (radians, and the tolerances of :mod:`ccc_planner.tolerances`).
NATIVE_CONSTANTS = (TWO_PI, math.pi / 3, ANGLE_SNAP, COS_K_ZERO, ROOT_TOL_FRACTION, TWO_ULPS, BRACKET_FLOOR,
                    CURVATURE_LIMIT_SLACK, LOOP_MARGIN, *POLES)


def family_geometry(start: np.ndarray, goal: np.ndarray, r1: np.ndarray, r3: np.ndarray) -> FamilyGeometry:
    """Centres o1, o3 (eq. centres) and hyperbola axes (Theorem locus of o2).

    ``start``, ``goal``: arrays (..., 3) of (x, y, heading); ``r1``, ``r3``:
    signed radii broadcastable to the leading shape.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    ax, ay, alpha = start[..., 0], start[..., 1], start[..., 2]
    bx, by, beta = goal[..., 0], goal[..., 1], goal[..., 2]
    r1, r3 = np.asarray(r1, dtype=float), np.asarray(r3, dtype=float)
    if not (r1.shape == r3.shape == ax.shape == bx.shape):  # the common case needs no broadcasting
        ax, ay, alpha, bx, by, beta, r1, r3 = np.broadcast_arrays(ax, ay, alpha, bx, by, beta, r1, r3)
    cos_alpha, sin_alpha, cos_beta, sin_beta = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    o1x = ax - r1 * sin_alpha
    o1y = ay + r1 * cos_alpha
    o3x = bx - r3 * sin_beta
    o3y = by + r3 * cos_beta
    # o3 - o1 = (B - A) + r1 (n(beta) - n(alpha)) + (r3 - r1) n(beta), the normals' difference by
    # half angles: full relative precision when the terminal circles nearly coincide (A ~ B)
    gap_x, gap_y, _ = normal_gap(alpha, beta)
    dx = (bx - ax) - r1 * gap_x - (r3 - r1) * sin_beta
    dy = (by - ay) - r1 * gap_y + (r3 - r1) * cos_beta
    dist = np.hypot(dx, dy)
    a_bar = 0.5 * np.abs(r3 - r1)
    c_bar = 0.5 * dist
    scale = np.maximum(np.abs(r1), np.abs(r3))
    # d(o1,o3) = |r3 - r1| within round-off is the Circle-Circle limit: b_bar = 0.
    cc_limit = np.abs(c_bar - a_bar) <= CIRCLE_LIMIT_TOL * np.maximum(scale, c_bar)
    exists = (dist > CENTRE_DISTANCE_TOL * np.maximum(scale, 1.0)) & ((c_bar > a_bar) | cc_limit)
    c_bar = np.where(cc_limit, np.maximum(c_bar, a_bar), c_bar)
    b_bar = np.where(cc_limit, 0.0, np.sqrt(np.maximum(c_bar * c_bar - a_bar * a_bar, 0.0)))
    safe = np.where(dist > 0, dist, 1.0)
    nx, ny = np.where(dist > 0, dx / safe, 1.0), np.where(dist > 0, dy / safe, 0.0)
    psi = np.where(r1 != r3, -np.sign(r1 - r3), -np.sign(r1))
    abs_r1, abs_r3 = np.abs(r1), np.abs(r3)
    touch = TOUCH_TOL * (1.0 + abs_r1 + abs_r3 + c_bar)
    return FamilyGeometry(ax, ay, alpha, bx, by, beta, r1, r3, o1x, o1y, o3x, o3y, nx, ny,
                          a_bar, b_bar, c_bar, psi, cos_alpha, sin_alpha, cos_beta, sin_beta,
                          abs_r1, abs_r3, np.sign(r1), np.sign(r3), psi * b_bar, touch, exists)


def _unsigned_from_half_turn(angle: np.ndarray) -> np.ndarray:
    """Reduce radians in [-2pi, 2pi] to [0, 2pi), snapping round-off near 0 or 2pi to 0 (one addition: no
    costly ``mod``; the inputs are half-turn angles from ``arctan2`` or twice one)."""
    a = angle + TWO_PI * (angle < 0.0)
    return np.where((a < ANGLE_SNAP) | (a > TWO_PI - ANGLE_SNAP), 0.0, a)


def _terminal_arc_angles(g: FamilyGeometry, w1x, w1y, w3x, w3y) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned angles (radians) of the first and last arcs from the unit normals w1 (at c1) and w3 (at c2).

    theta1 - alpha is the angle of w1 turned by -alpha (and theta2 - beta that of w3 turned by -beta), in
    [-pi, pi]: no reduction of an arbitrary heading (alpha = 2 pi n) is needed.
    """
    rel1 = np.arctan2(-(w1x * g.cos_alpha + w1y * g.sin_alpha), w1y * g.cos_alpha - w1x * g.sin_alpha)
    rel3 = np.arctan2(-(w3x * g.cos_beta + w3y * g.sin_beta), w3y * g.cos_beta - w3x * g.sin_beta)
    return _unsigned_from_half_turn(g.sign_r1 * rel1), _unsigned_from_half_turn(-g.sign_r3 * rel3)


def _asin_over_x(x: np.ndarray, asin_x: np.ndarray | None = None) -> np.ndarray:
    """asin(x) / x, accurate as x -> 0 (x in [0, 1]); ``asin_x``: ``arcsin(x)`` of an ``x`` already in [0, 1].

    Below x = 1e-4 the series 1 + x^2 / 6 (the next term, 3 x^4 / 40 < 1e-17, is below half an ulp of
    the sum, so adding it would not change a bit).
    """
    if asin_x is None:
        x = np.minimum(np.maximum(x, 0.0), 1.0)  # np.clip, without its overhead on small arrays
        asin_x = np.arcsin(x)
    small = x < 1e-4
    return np.where(small, 1.0 + x * x / 6.0, asin_x / np.where(small, 1.0, x))


@dataclass(frozen=True)
class FamilyMember:
    """Every quantity of the members at parameters k (arrays; metres, radians).

    ``phi1``, ``phi2``, ``phi3`` are unsigned arc angles (``phi2`` is 0 on a
    straight); ``len1..3`` arc lengths; ``kappa2`` the middle curvature
    (1/m, 0 on a straight); ``theta1``/``theta2`` the headings at c1/c2.
    ``length`` is ``inf`` where the straight limit runs backwards.
    """

    k: np.ndarray
    c1x: np.ndarray
    c1y: np.ndarray
    c2x: np.ndarray
    c2y: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    kappa2: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    phi3: np.ndarray
    len1: np.ndarray
    len2: np.ndarray
    len3: np.ndarray
    length: np.ndarray


def loop_flags(g: FamilyGeometry, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether the first/last arc angles exceed pi at ``k`` (radians): the part of :func:`evaluate` that
    tells a near-full loop from an empty arc, for interval midpoints."""
    with np.errstate(divide="ignore", invalid="ignore"):
        _, _, _, _, w1x, w1y, w3x, w3y, _ = _normals(g, np.cos(k), np.sin(k))
        phi1, phi3 = _terminal_arc_angles(g, w1x, w1y, w3x, w3y)
    return phi1 > math.pi, phi3 > math.pi


def middle_curvature(g: FamilyGeometry, k: np.ndarray) -> np.ndarray:
    """|kappa2| (1/m) at ``k`` (``inf`` where the family does not exist): the cheapest part of
    :func:`evaluate`, to tell where |r2| >= r_min."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ck = np.cos(k)
        return np.where(g.exists, np.abs(_middle_kappa(g, ck, g.c_bar + g.a_bar * ck)), np.inf)


def _middle_kappa(g: FamilyGeometry, ck: np.ndarray, den1: np.ndarray) -> np.ndarray:
    """Signed kappa2 = 1 / r2 (1/m) = cos k / (r1 cos k + psi (c_bar + a_bar cos k)); ``den1`` the bracket."""
    return ck / (g.r1 * ck + g.psi * den1)


def _normals(g: FamilyGeometry, ck: np.ndarray, sk: np.ndarray) -> tuple:
    """n1, n3 (the normals at c1, c2 in the frame of o3 - o1), w1, w3 (the same in the plane) and
    den1 = c_bar + a_bar cos k, from cos k and sin k (see the module docstring)."""
    ab, cb, psi = g.a_bar, g.c_bar, g.psi
    abk, cbk = ab * ck, cb * ck
    den1 = cb + abk
    den3 = cb - abk
    pbs = g.psi_b_bar * sk
    n1x, n1y = psi * (ab + cbk) / den1, pbs / den1
    n3x, n3y = psi * (ab - cbk) / den3, pbs / den3
    w1x, w1y = g.nx * n1x - g.ny * n1y, g.ny * n1x + g.nx * n1y
    w3x, w3y = g.nx * n3x - g.ny * n3y, g.ny * n3x + g.nx * n3y
    return n1x, n1y, n3x, n3y, w1x, w1y, w3x, w3y, den1


#: :data:`ccc_planner.families.POLES` as an array (3pi/2 is -pi/2 once round).
POLE_ARRAY = np.array(POLES)


def nearest_pole(k: np.ndarray) -> np.ndarray:
    """The straight-line limit (radians) nearest to each k."""
    k = np.asarray(k, dtype=float)
    return POLE_ARRAY[np.argmin(np.abs(k[..., None] - POLE_ARRAY), axis=-1)]


def evaluate(g: FamilyGeometry, k: np.ndarray, loop1: np.ndarray | bool = False,
             loop3: np.ndarray | bool = False, offset: np.ndarray | None = None) -> FamilyMember:
    """Evaluate family members at hyperbola parameters ``k`` (radians).

    ``loop1``/``loop3``: where the first/last arc angle comes out 0, take it
    as a deliberate full loop (2 pi) instead -- the one-sided limit at a jump
    discontinuity k_a / k_b (Lemma on jump discontinuities).

    With ``offset``, ``k`` must be a straight-line limit (+-pi/2, 3pi/2) and the
    parameter is ``k + offset``: ``cos = -sin(k) sin(offset)`` keeps full
    relative precision however close to the straight the member is (a float
    k near pi/2 resolves cos k only to ~2e-16, far too coarse when d(o1, o3)
    is tiny or the desired length huge).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _evaluate(g, k, loop1, loop3, offset)


def _cos_sin(k: np.ndarray, offset: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if offset is None:
        k = np.asarray(k, dtype=float)
        ck, sk = np.cos(k), np.sin(k)
        ck = np.where(np.abs(ck) < COS_K_ZERO, 0.0, ck)  # a float k within ~10 ulps of +-pi/2 is the pole
        return ck, np.where(ck == 0.0, np.sign(sk), sk), k
    offset = np.asarray(offset, dtype=float)
    sign = np.where(np.sin(k) > 0.0, 1.0, -1.0)
    return -sign * np.sin(offset), sign * np.cos(offset), k + offset


def _evaluate(g: FamilyGeometry, k, loop1, loop3, offset) -> FamilyMember:
    return _completed(g, _parameters(k, offset), _arcs_at(g, k, loop1, loop3, offset))


def _parameters(k, offset) -> np.ndarray:
    """The parameters (radians) ``k``, or ``k + offset`` with an offset (as :func:`_cos_sin` returns them)."""
    return np.asarray(k, dtype=float) if offset is None else k + np.asarray(offset, dtype=float)


def _completed(g: FamilyGeometry, k: np.ndarray, arcs: MemberArcs) -> FamilyMember:
    """The member of its arcs: changeover points and headings there (the rest of :func:`evaluate`)."""
    w1x, w1y, w3x, w3y, kappa2, phi1, phi2, phi3, len1, len2, len3, length = arcs
    c1x, c1y = g.o1x - g.r1 * w1x, g.o1y - g.r1 * w1y
    c2x, c2y = g.o3x - g.r3 * w3x, g.o3y - g.r3 * w3y
    theta1 = np.arctan2(-w1x, w1y)
    theta2 = np.arctan2(-w3x, w3y)
    return FamilyMember(k, c1x, c1y, c2x, c2y, theta1, theta2, kappa2, phi1, phi2, phi3, len1, len2, len3, length)


def member_arcs(g: FamilyGeometry, k: np.ndarray, loop1: np.ndarray | bool = False, loop3: np.ndarray | bool = False,
                offset: np.ndarray | None = None) -> tuple[np.ndarray, MemberArcs]:
    """The parameters (``k + offset`` with an offset; radians) and the arcs of the members at ``k``: the part of
    :func:`evaluate` (same arguments) a root-finder iterates on; :func:`completed_member` of them is ``evaluate``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _parameters(k, offset), _arcs_at(g, k, loop1, loop3, offset)


def completed_member(g: FamilyGeometry, k: np.ndarray, arcs: MemberArcs) -> FamilyMember:
    """The :class:`FamilyMember` of :func:`member_arcs` ``(k, arcs)``: the very values of :func:`evaluate`."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _completed(g, k, arcs)


def member_lengths(g: FamilyGeometry, k: np.ndarray, loop1: np.ndarray | bool = False,
                   loop3: np.ndarray | bool = False, offset: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Length (metres) and first/last arc angles (radians) of the members at ``k``: the very values of
    :func:`evaluate` (same arguments), without the changeover points and headings a search does not need."""
    with np.errstate(divide="ignore", invalid="ignore"):
        arcs = _arcs_at(g, k, loop1, loop3, offset)
    return arcs.length, arcs.phi1, arcs.phi3


class MemberArcs(NamedTuple):
    """The arcs of members (arrays): unit normals w1, w3 at c1, c2, middle curvature (1/m), arc angles (radians),
    arc lengths and total length (metres)."""

    w1x: np.ndarray
    w1y: np.ndarray
    w3x: np.ndarray
    w3y: np.ndarray
    kappa2: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    phi3: np.ndarray
    len1: np.ndarray
    len2: np.ndarray
    len3: np.ndarray
    length: np.ndarray


def arcs_at(g: FamilyGeometry, k: np.ndarray, loop1: np.ndarray | bool = False, loop3: np.ndarray | bool = False,
            offset: np.ndarray | None = None) -> MemberArcs:
    """The arcs of the members at ``k`` (radians; ``k + offset`` from the straight limits ``k`` with an offset),
    in numpy: the twin of the native ``kernels.arcs`` (:func:`native_arcs_at`).  Call under ``np.errstate``."""
    ck, sk, _ = _cos_sin(k, offset)
    return _arcs(g, ck, sk, loop1, loop3)


def native_arcs_at(g: FamilyGeometry, k: np.ndarray, loop1: np.ndarray | bool = False,
                   loop3: np.ndarray | bool = False, offset: np.ndarray | None = None) -> MemberArcs | None:
    """:func:`arcs_at` by the native kernel (:mod:`ccc_planner.native`), bit for bit; ``None`` where it is not
    built, where the shapes are not those of the search (one family per lane, or (F, 1) families against
    (F, P) parameters) or where there is no parameter."""
    kernels = native.kernels
    if kernels is None:
        return None
    k = np.asarray(k, dtype=float)
    shape = k.shape if offset is None else np.broadcast_shapes(k.shape, np.shape(offset))
    families = g.exists.shape
    if 0 in shape:
        return None
    if families == shape:
        rep = 1
    elif len(families) == len(shape) > 0 and families[:-1] == shape[:-1] and families[-1] == 1:
        rep = shape[-1]
    else:
        return None
    lanes = [k] if offset is None else [k, np.asarray(offset, dtype=float)]
    lanes = [np.ascontiguousarray(a if a.shape == shape else np.broadcast_to(a, shape)) for a in lanes]
    flags = [None if flag is False else np.ascontiguousarray(np.broadcast_to(np.asarray(flag, dtype=bool), shape))
             for flag in (loop1, loop3)]
    stacked, exists = g.native_columns()
    out = np.empty((len(MemberArcs._fields), *shape))
    kernels.arcs(stacked, NATIVE_FIELDS, exists, exists.size, rep, lanes[0], lanes[1] if offset is not None else None,
                 *flags, out, NATIVE_CONSTANTS)
    return MemberArcs(*out)


def _arcs_at(g: FamilyGeometry, k, loop1, loop3, offset) -> MemberArcs:
    """:func:`native_arcs_at` where it applies, else :func:`arcs_at` (the same values)."""
    arcs = native_arcs_at(g, k, loop1, loop3, offset)
    return arcs_at(g, k, loop1, loop3, offset) if arcs is None else arcs


def _arcs(g: FamilyGeometry, ck, sk, loop1, loop3) -> MemberArcs:
    """The arcs of the members at cos k, sin k (``inf`` length where the family does not exist or the straight
    runs backwards)."""
    n1x, n1y, n3x, n3y, w1x, w1y, w3x, w3y, den1 = _normals(g, ck, sk)
    kappa2 = _middle_kappa(g, ck, den1)
    phi1, phi3 = _terminal_arc_angles(g, w1x, w1y, w3x, w3y)
    if loop1 is not False:
        phi1 = np.where(np.asarray(loop1) & (phi1 == 0.0), TWO_PI, phi1)
    if loop3 is not False:
        phi3 = np.where(np.asarray(loop3) & (phi3 == 0.0), TWO_PI, phi3)
    # chord c2 - c1 = (o3 - o1) - r3 w3 + r1 w1, in the frame of n where o3 - o1 = (2 c_bar, 0): no
    # cancellation of absolute coordinates, so a chord of 1e-8 m keeps its direction (A ~ B)
    chl_x = 2.0 * g.c_bar + (g.r1 * n1x - g.r3 * n3x)
    chl_y = g.r1 * n1y - g.r3 * n3y
    chx, chy = g.nx * chl_x - g.ny * chl_y, g.ny * chl_x + g.nx * chl_y
    phi2, len2 = _middle_arc(chx, chy, w1y, -w1x, kappa2, g.touch)
    len1 = g.abs_r1 * phi1
    len3 = g.abs_r3 * phi3
    length = len1 + len2 + len3
    length = np.where(g.exists & np.isfinite(length), length, np.inf)
    return MemberArcs(w1x, w1y, w3x, w3y, kappa2, phi1, phi2, phi3, len1, len2, len3, length)


def _middle_arc(chx, chy, tx, ty, kappa2, touch):
    """Unsigned angle and length (metres) of the middle arc from c1 to c2.

    ``chx``, ``chy``: the chord c2 - c1 (metres); ``tx``, ``ty``: the unit
    tangent at c1 (the normal w1 turned by -pi/2).  The chord makes the half
    turn angle with the heading at c1.  Short arcs use ``chord * asin(x) / x``
    (exact as kappa -> 0); long ones angle/|kappa|.
    A straight (kappa = 0) running backwards has infinite length.  A chord
    shorter than ``touch`` (metres) means c1 = c2 (the Circle-Circle limit):
    no middle arc.
    """
    chord = np.hypot(chx, chy)
    dot = tx * chx + ty * chy
    cross = tx * chy - ty * chx
    sgn = np.where(kappa2 >= 0.0, 1.0, -1.0)
    half = np.arctan2(sgn * cross, dot)
    phi2 = _unsigned_from_half_turn(2.0 * half)
    abs_kappa = np.abs(kappa2)
    x = 0.5 * chord * abs_kappa
    forward = dot >= 0.0
    short = (phi2 < math.pi / 3) & forward
    curved = abs_kappa > 0.0
    with np.errstate(over="ignore"):  # |kappa2| ~ 1e-310: a practically straight arc of infinite length
        long_len = np.where(curved, phi2 / np.where(curved, abs_kappa, 1.0), np.inf)
    x = np.minimum(x, 1.0)  # x >= 0 (or nan)
    asin_x = np.arcsin(x)  # once for both the length (asin(x) / x) and the angle
    len2 = np.where(short, chord * _asin_over_x(x, asin_x), long_len)
    straight = kappa2 == 0.0
    len2 = np.where(straight, np.where(forward, chord, np.inf), len2)
    phi2 = np.where(short, 2.0 * asin_x, phi2)  # as precise as len2 near straight
    touching = chord <= touch
    # below the snap: a straight (to 1e-10 of its length); a straight or touching circles: no angle
    phi2 = np.where((phi2 < ANGLE_SNAP) | straight | touching, 0.0, phi2)
    return phi2, np.where(touching, 0.0, len2)


def _angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| modulo 2 pi, in [0, pi] (radians)."""
    return np.abs(np.remainder(a - b + math.pi, TWO_PI) - math.pi)


def consistency_error(g: FamilyGeometry, m: FamilyMember) -> tuple[np.ndarray, np.ndarray]:
    """How far the arcs fail to meet the joins they claim: (metres, radians).

    Re-integrates each piece from the start pose -- arc 1 about o1, the middle
    piece by its chord ``len2 * sinc(kappa2 len2 / 2)``, arc 3 about o3 -- and
    returns the worst misses of c1, c2, b (metres) and of the headings
    (radians).  Members whose middle circle (nearly) coincides with a terminal
    circle are ill-conditioned and show up here.
    """
    s1, s3 = np.sign(g.r1), np.sign(g.r3)
    th1 = g.alpha + s1 * m.phi1
    kappa2 = np.where(m.phi2 == 0.0, 0.0, m.kappa2)
    half = 0.5 * kappa2 * np.where(np.isfinite(m.len2), m.len2, 0.0)
    chord = m.len2 * np.sinc(half / math.pi)
    th3 = m.theta2 + s3 * m.phi3
    position = np.maximum.reduce([
        np.hypot(g.o1x + g.r1 * np.sin(th1) - m.c1x, g.o1y - g.r1 * np.cos(th1) - m.c1y),
        np.hypot(m.c1x + chord * np.cos(m.theta1 + half) - m.c2x, m.c1y + chord * np.sin(m.theta1 + half) - m.c2y),
        np.hypot(g.o3x + g.r3 * np.sin(th3) - g.bx, g.o3y - g.r3 * np.cos(th3) - g.by),
    ])
    heading = np.maximum.reduce([_angle_gap(th1, m.theta1), _angle_gap(m.theta1 + 2.0 * half, m.theta2),
                                 _angle_gap(th3, g.beta)])
    return position, heading


def jump_parameters(g: FamilyGeometry) -> tuple[np.ndarray, np.ndarray]:
    """k_a and k_b (radians) of the Lemma on jump discontinuities: c1 = a, c2 = b.

    Closed form from w1 = n(alpha), w3 = n(beta), n(t) = (-sin t, cos t).
    ``nan`` where b_bar = 0 (no unique solution).
    """
    ab, bb, cb = g.a_bar, g.b_bar, g.c_bar
    safe_b = np.where(bb > 0.0, bb, 1.0)

    def solve(sin_theta, cos_theta, sign_a):
        ux, uy = -sin_theta, cos_theta
        vx = g.psi * (g.nx * ux + g.ny * uy)
        vy = g.psi * (-g.ny * ux + g.nx * uy)
        with np.errstate(divide="ignore", invalid="ignore"):  # b_bar = 0 rows: masked to nan below
            ck = sign_a * (vx * cb - ab) / (cb - ab * vx)
        sk = vy * (cb + sign_a * ab * ck) / safe_b
        return np.where(bb > 0.0, wrap_k(np.arctan2(sk, ck)), np.nan)

    return solve(g.sin_alpha, g.cos_alpha, 1.0), solve(g.sin_beta, g.cos_beta, -1.0)


def curvature_limit_parameters(g: FamilyGeometry, r_min: np.ndarray) -> np.ndarray:
    """The k (radians) where |r2| = r_min, shape (..., 4) in no particular order, ``nan`` where absent.

    |kappa2| = 1/r_min is linear in cos k:  r_min |cos k| = |(r1 + psi a_bar) cos k + psi c_bar|,
    solved for both signs of the absolute value at once (last axis) and both signs of sin k.
    """
    sign = np.array([1.0, -1.0])
    m = (g.r1 + g.psi * g.a_bar)[..., None]
    denom = np.asarray(r_min, dtype=float)[..., None] - sign * m
    safe = np.where(denom != 0.0, denom, 1.0)
    ck = np.where(denom != 0.0, sign * g.psi[..., None] * g.c_bar[..., None] / safe, np.nan)
    ok = np.abs(ck) <= 1.0
    base = np.arccos(np.minimum(np.maximum(ck, -1.0), 1.0))  # np.clip without its call overhead
    return np.where(np.concatenate([ok, ok], axis=-1), wrap_k(np.concatenate([base, -base], axis=-1)), np.nan)


def member_trajectory(g: FamilyGeometry, m: FamilyMember, r_min: float, desired_length: float) -> Trajectory:
    """Build the path of one (scalar) family member as a :class:`Trajectory`."""
    return member_trajectories(g, m, None, [r_min], [desired_length])[0]  # None: a 0-d field as one row


#: The fields of a family and of a member that its path is built from, in :func:`member_path`'s order.
_PATH_GEOMETRY = ("ax", "ay", "alpha", "bx", "by", "beta", "r1", "r3", "o1x", "o1y", "o3x", "o3y")
_PATH_MEMBER = ("k", "c1x", "c1y", "c2x", "c2y", "theta1", "theta2", "kappa2", "phi1", "phi2", "phi3",
                "len1", "len2", "len3")


def member_trajectories(g: FamilyGeometry, m: FamilyMember, index, r_mins, desired_lengths) -> list[Trajectory]:
    """:func:`member_trajectory` of the members at ``index`` of a vectorised evaluation (``r_mins``,
    ``desired_lengths``: metres, one per member).  The fields are read out as Python floats once for all
    of them: the same values as indexing one member at a time, without a numpy scalar per field."""
    columns = [np.asarray(getattr(g, f))[index].tolist() for f in _PATH_GEOMETRY]
    columns += [np.asarray(getattr(m, f))[index].tolist() for f in _PATH_MEMBER]
    return [member_path(row, float(r_min), float(desired))
            for row, r_min, desired in zip(zip(*columns), r_mins, desired_lengths)]


def member_path(row: tuple, r_min: float, desired_length: float) -> Trajectory:
    """The path of one member from its ``_PATH_GEOMETRY`` + ``_PATH_MEMBER`` fields (floats).

    :func:`assemble` inlined, with each piece's letter and curvature known: a batch builds one path per
    query, and this was a fifth of its time."""
    (ax, ay, alpha, bx, by, beta, r1, r3, o1x, o1y, o3x, o3y,
     k, c1x, c1y, c2x, c2y, theta1, theta2, kappa2, phi1, phi2, phi3, len1, len2, len3) = row
    start, goal = fast_tuple(Pose, (ax, ay, alpha)), fast_tuple(Pose, (bx, by, beta))
    # an arc whose turn angle is below the snap (1e-10 rad) is a straight to within 1e-10 of its length
    r2 = math.inf if kappa2 == 0.0 or phi2 == 0.0 else 1.0 / kappa2
    if r_min * (1 - CURVATURE_SLACK) < abs(r2) < r_min:
        r2 = math.copysign(r_min, r2)  # on the curvature limit |r2| = r_min by construction
    p1 = fast_tuple(Pose, (c1x, c1y, theta1))
    p2 = fast_tuple(Pose, (c2x, c2y, theta2))
    pieces: list[Segment] = []
    lengths: list[float] = []
    changeovers: list[tuple[float, float]] = []  # starts of pieces whose curvature differs from the one before
    word = ""
    curvature = None
    if len1 > 0.0:
        pieces.append(fast_tuple(Segment, (r1, (o1x, o1y), start, p1, phi1, len1)))
        lengths.append(len1)
        word = "L" if r1 > 0 else "R"
        curvature = 1.0 / r1
    if len2 > 0.0:
        if math.isinf(r2):
            pieces.append(fast_tuple(Segment, (None, None, p1, fast_tuple(Pose, (c2x, c2y, theta1)), 0.0, len2)))
            word += "S"
            middle = 0.0
        else:
            pieces.append(fast_tuple(Segment, (r2, turning_center(p1, r2), p1, p2, phi2, len2)))
            word += "L" if r2 > 0 else "R"
            middle = 1.0 / r2
        lengths.append(len2)
        if curvature is not None and middle != curvature:
            changeovers.append((c1x, c1y))
        curvature = middle
    if len3 > 0.0:
        pieces.append(fast_tuple(Segment, (r3, (o3x, o3y), p2, goal, phi3, len3)))
        lengths.append(len3)
        word += "L" if r3 > 0 else "R"
        last = 1.0 / r3
        if curvature is not None and last != curvature:
            changeovers.append((c2x, c2y))
    return fast_tuple(Trajectory, (word, tuple(pieces), start, goal, math.fsum(lengths), desired_length, r_min,
                                   r1, r2, r3, k, tuple(changeovers)))


#: ``tuple.__new__``: a named tuple from a tuple, without the Python frame of its ``__new__``.
fast_tuple = tuple.__new__


def assemble(pieces: list[Segment], start: Pose, goal: Pose, desired_length: float, r_min: float,
             r1: float, r2: float, r3: float, k: float) -> Trajectory:
    """A :class:`Trajectory` from non-empty segments: word, length, changeover points."""
    letters, changeovers, lengths = [], [], []
    previous = None
    for seg in pieces:  # one pass: this runs once per planned path, thousands of times in a batch
        curvature = seg.curvature
        letters.append(seg.letter)
        if previous is not None and curvature != previous:
            changeovers.append((seg.start.x, seg.start.y))
        previous = curvature
        lengths.append(seg.length)
    word, changeovers, total = "".join(letters), tuple(changeovers), math.fsum(lengths)
    return Trajectory(word, tuple(pieces), start, goal, total, desired_length, r_min, r1, r2, r3, k, changeovers)
