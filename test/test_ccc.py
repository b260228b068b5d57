"""The CCC family against the paper's own equations and tables (independent re-derivations)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner.ccc import (
    classification_word,
    curvature_limit_parameters,
    evaluate,
    family_geometry,
    jump_parameters,
    member_trajectory,
    r2_from_table,
)

EXAMPLE1_A = (-3.0, 1.0, math.pi / 4)
ORIGIN = (0.0, 0.0, 0.0)


def o2_from_paper(start, goal, r1, r3, k):
    """o2 = R [a sec k, b tan k] + (o1 + o3)/2, straight from the paper (eq. o2 of k)."""
    o1 = np.array([start[0] - r1 * math.sin(start[2]), start[1] + r1 * math.cos(start[2])])
    o3 = np.array([goal[0] - r3 * math.sin(goal[2]), goal[1] + r3 * math.cos(goal[2])])
    d = np.linalg.norm(o3 - o1)
    n = (o3 - o1) / d
    a, c = abs(r3 - r1) / 2, d / 2
    b = math.sqrt(c * c - a * a)
    rot = np.array([[n[0], -n[1]], [n[1], n[0]]])
    return o1, o3, rot @ np.array([a / math.cos(k), b * math.tan(k)]) + (o1 + o3) / 2


poses = st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-math.pi, math.pi))
radii = st.floats(0.3, 5.0).flatmap(lambda m: st.sampled_from([m, -m]))
ks = st.floats(-1.5, 4.6).filter(lambda k: abs(math.cos(k)) > 1e-3)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(poses, poses, radii, radii, ks, st.booleans())
def test_middle_radius_matches_the_paper_table_and_tangency(start, goal, r1, r3, k, equal_radii):
    """kappa2 = 1/r2 equals the Table of r2 expressions; C2 is tangent to C1 and C3."""
    if equal_radii:
        r3 = r1
    g = family_geometry(np.array(start), np.array(goal), r1, r3)
    if not bool(g.exists) or float(g.b_bar) < 1e-3:
        return
    o1, o3, o2 = o2_from_paper(start, goal, r1, r3, k)
    s = float(np.linalg.norm(o2 - o1))
    r2 = r2_from_table(r1, r3, k, s)
    m = evaluate(g, k)
    assert 1.0 / float(m.kappa2) == pytest.approx(r2, rel=1e-8, abs=1e-8)
    assert np.linalg.norm(o2 - o1) == pytest.approx(abs(r2 - r1), rel=1e-8, abs=1e-8)
    assert np.linalg.norm(o2 - o3) == pytest.approx(abs(r2 - r3), rel=1e-8, abs=1e-8)
    # the changeover points of the paper's eq.: c1 = (r2 o1 - r1 o2)/(r2 - r1), c2 likewise
    c1 = (r2 * o1 - r1 * o2) / (r2 - r1)
    c2 = (r2 * o3 - r3 * o2) / (r2 - r3)
    assert math.dist(c1, (float(m.c1x), float(m.c1y))) < 1e-7 * max(1.0, abs(r2))
    assert math.dist(c2, (float(m.c2x), float(m.c2y))) < 1e-7 * max(1.0, abs(r2))


def test_the_compact_sign_formula_under_the_table_cannot_give_lrl_when_r1_equals_r3():
    """The printed compact form uses sign(|r1|-|r3|) = sign(0) = +1: never LRL for r1 = r3 > 0.

    The table (which we implement) gives r2 = r1 - s on the right branch: LRL when s > r1.
    """
    r1 = r3 = 1.0
    s = 3.0
    for k in (-1.0, 0.0, 1.0):
        product = r1 * (abs(r1) - abs(r3)) * (k - math.pi / 2)
        compact_same_sign = (1.0 if product >= 0 else -1.0) * s + r1  # the paper's sign(0) = +1
        assert compact_same_sign > 0  # LLL, never LRL
        assert r2_from_table(r1, r3, k, s) < 0  # the table gives LRL
        assert classification_word(r1, r3, k) == "LRL"


@pytest.mark.parametrize("signs", [(1, 1), (1, -1), (-1, 1), (-1, -1)])
def test_classification_table_matches_the_signs_of_valid_members(signs):
    """Members with r1, r3 = +-r_min and |r2| >= r_min have the Table's type."""
    start, goal = EXAMPLE1_A, ORIGIN
    g = family_geometry(np.array(start), np.array(goal), signs[0], signs[1])
    k = np.linspace(-1.55, 4.68, 400)
    m = evaluate(g, k)
    checked = 0
    for ki, kappa in zip(k, m.kappa2):
        if kappa == 0 or abs(kappa) > 1 or abs(math.cos(ki)) < 1e-6:
            continue
        letters = "".join("L" if r > 0 else "R" for r in (signs[0], 1 / kappa, signs[1]))
        assert classification_word(signs[0], signs[1], ki) == letters
        checked += 1
    assert checked > 50


def test_jump_parameters_put_the_changeover_points_on_a_and_b():
    """Lemma (jump discontinuities): c1(k_a) = a and c2(k_b) = b; l jumps by 2 pi |r| there."""
    for r1, r3 in [(1, 1), (1, -1), (-1, 1), (-1, -1), (2.5, -1.5)]:
        g = family_geometry(np.array(EXAMPLE1_A), np.array(ORIGIN), r1, r3)
        k_a, k_b = (float(v) for v in jump_parameters(g))
        ma, mb = evaluate(g, k_a), evaluate(g, k_b)
        assert math.dist((float(ma.c1x), float(ma.c1y)), EXAMPLE1_A[:2]) < 1e-12
        assert math.dist((float(mb.c2x), float(mb.c2y)), ORIGIN[:2]) < 1e-12
        left, right = evaluate(g, k_a - 1e-7), evaluate(g, k_a + 1e-7)
        if np.isfinite(left.length) and np.isfinite(right.length):
            assert abs(float(left.len1 - right.len1)) == pytest.approx(2 * math.pi * abs(r1), abs=1e-5)


def test_curvature_limit_parameters_have_middle_radius_r_min():
    g = family_geometry(np.array(EXAMPLE1_A), np.array(ORIGIN), 1.0, 1.0)
    ks = curvature_limit_parameters(g, np.array(1.0))
    found = [float(k) for k in ks if np.isfinite(k)]
    assert found
    for k in found:
        assert abs(float(evaluate(g, k).kappa2)) == pytest.approx(1.0, rel=1e-12)


def test_straight_limit_is_exact_and_continuous():
    """Corollary (k = +-pi/2 is a straight): kappa2 is exactly 0 there, lengths continuous, no precision loss."""
    start, goal = (-30.0, 10.0, 0.714), ORIGIN  # Example 2: RSL shortest
    g = family_geometry(np.array(start), np.array(goal), -1.0, 1.0)
    at = evaluate(g, math.pi / 2)
    assert float(at.kappa2) == 0.0 and float(at.phi2) == 0.0
    for eps in (1e-4, 1e-7, 1e-10, 1e-13):
        for k in (math.pi / 2 - eps, math.pi / 2 + eps):
            m = evaluate(g, k)
            if np.isfinite(m.length):
                assert float(m.length) == pytest.approx(float(at.length), abs=1e-9 + 100 * eps * 31.8)
                traj = member_trajectory(g, m, 1.0, float(m.length))
                assert_valid_path(traj, start, goal, float(m.length), 1.0)


def test_example1_table_reproduced_at_the_printed_k():
    """Paper Table (Example 1): the printed (r1, r3, k) give the printed lengths and r2 (to the print's rounding)."""
    rows = [(3.60, -1, 1, 2.634, -1.37), (4.05, 1, 1, -0.379, -1.031), (7.00, 1, 1, 0.360, -1.015),
            (11.15, 1, 1, 0.748, -1.57), (12.45, -1, 1, -0.634, 1.49), (14.90, -1, 1, -0.876, 1.87)]
    for length, r1, r3, k, r2 in rows:
        g = family_geometry(np.array(EXAMPLE1_A), np.array(ORIGIN), r1, r3)
        m = evaluate(g, k)
        assert float(m.length) == pytest.approx(length, abs=0.01)
        assert 1.0 / float(m.kappa2) == pytest.approx(r2, abs=0.01)
        traj = member_trajectory(g, m, 1.0, float(m.length))
        assert_valid_path(traj, EXAMPLE1_A, ORIGIN, float(m.length), 1.0)
