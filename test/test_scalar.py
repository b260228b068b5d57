"""The float search of one query (``ccc_planner.scalar``) against the vectorised one (``ccc``, ``solver``),
step by step: family geometry, members, cut points, intervals and the chosen member."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import reachable_cases
from hypothesis import given, settings
from hypothesis import strategies as st

from ccc_planner import scalar, solver
from ccc_planner.ccc import evaluate, family_geometry
from ccc_planner.geometry import Pose
from ccc_planner.solver import LENGTH_TOL, problem_scale

COORD = st.floats(-20.0, 20.0)
HEADING = st.floats(-7.0, 7.0)
RADIUS = st.floats(0.2, 5.0)
SIGNS = st.sampled_from(scalar.SIGN_PAIRS)


def _vector_family(a: Pose, b: Pose, r1: float, r3: float):
    return family_geometry(np.array([a]), np.array([b]), np.array([r1]), np.array([r3]))


def _both(ax, ay, at, bx, by, bt, r, signs):
    """Start, goal, and the family (signs * r) as floats and vectorised."""
    a, b = Pose(ax, ay, at), Pose(bx, by, bt)
    return a, b, scalar.family(a, b, signs[0] * r, signs[1] * r), _vector_family(a, b, signs[0] * r, signs[1] * r)


def _close(x: float, y: float, tol: float) -> bool:
    return (math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= tol * max(1.0, abs(x), abs(y))


@settings(derandomize=True, deadline=None, max_examples=300, database=None)
@given(ax=COORD, ay=COORD, at=HEADING, bx=COORD, by=COORD, bt=HEADING, r=RADIUS, signs=SIGNS)
def test_family_is_the_vectorised_family(ax, ay, at, bx, by, bt, r, signs):
    _, _, f, g = _both(ax, ay, at, bx, by, bt, r, signs)
    assert f.exists == bool(g.exists[0])
    for name in scalar.Family._fields[:scalar.Family._fields.index("exists")]:
        assert _close(getattr(f, name), float(getattr(g, name)[0]), 1e-12), name


@settings(derandomize=True, deadline=None, max_examples=300, database=None)
@given(ax=COORD, ay=COORD, at=HEADING, bx=COORD, by=COORD, bt=HEADING, r=RADIUS, signs=SIGNS,
       pole=st.sampled_from(scalar.POLES), offset=st.floats(-1.5, 1.5), loop1=st.booleans(), loop3=st.booleans())
def test_members_are_the_vectorised_members(ax, ay, at, bx, by, bt, r, signs, pole, offset, loop1, loop3):
    """Every field of a member at k = pole + offset, to round-off (or both non-finite)."""
    _, _, f, g = _both(ax, ay, at, bx, by, bt, r, signs)
    m = scalar.evaluate(f, 0, pole, offset, loop1, loop3)
    v = evaluate(g, np.array([pole]), np.array([loop1]), np.array([loop3]), np.array([offset]))
    if not math.isfinite(m.length):
        assert not np.isfinite(v.length[0])
        return
    scale = max(1.0, m.length)
    for name in ("k", "c1x", "c1y", "c2x", "c2y", "len1", "len2", "len3", "length"):
        assert abs(getattr(m, name) - float(getattr(v, name)[0])) <= 1e-9 * scale, name
    for name in ("theta1", "theta2", "phi1", "phi2", "phi3"):  # angles: 2 pi apart is the same heading
        gap = abs(math.remainder(getattr(m, name) - float(getattr(v, name)[0]), 2 * math.pi))
        assert gap <= 1e-9 or abs(getattr(m, name) - float(getattr(v, name)[0])) in (0.0, 2 * math.pi), name


@settings(derandomize=True, deadline=None, max_examples=300, database=None)
@given(ax=COORD, ay=COORD, at=HEADING, bx=COORD, by=COORD, bt=HEADING, r=RADIUS, signs=SIGNS)
def test_cut_points_are_the_vectorised_cut_points(ax, ay, at, bx, by, bt, r, signs):
    _, _, f, g = _both(ax, ay, at, bx, by, bt, r, signs)
    ours = scalar._cut_points(f, r, solver._fixed_cut_list(solver.GRID_POINTS))
    theirs = solver._cut_points(g, np.array([r]), solver.GRID_POINTS)[0].tolist()
    assert len(ours) == len(theirs)
    assert all(abs(x - y) <= 1e-9 for x, y in zip(ours, theirs))


@pytest.mark.parametrize("seed", [3, 4])
def test_best_member_is_the_vectorised_choice(seed: int):
    """The member ``plan`` builds its path from is the one the vectorised search picks (same family, same k to
    1e-7 rad) on 200 random reachable queries per seed, lengths at and between the set's boundaries."""
    fixed = solver._fixed_cut_list(solver.GRID_POINTS)
    fractions = solver._interior_fraction_list(solver.SUBDIVISIONS)
    for case in reachable_cases(200, seed=seed):
        a, b = Pose(*map(float, case.start)), Pose(*map(float, case.goal))
        length, r = float(case.length), float(case.r_min)
        ftol = LENGTH_TOL * problem_scale(a, b, length, r)
        ours = scalar.best_member(a, b, length, r, ftol, fixed, fractions)
        scale = np.array([problem_scale(a, b, length, r)])
        theirs = solver._best_family_members(np.array([a]), np.array([b]), np.array([length]), np.array([r]),
                                             scale, solver.GRID_POINTS, np.array([False]))
        if ours is None:
            assert 0 not in theirs, case.call_repr()
            continue
        choice = theirs[0]
        assert ours[1].family == choice.family, case.call_repr()
        assert abs(ours[1].k - (choice.pole + choice.offset)) <= 1e-7, case.call_repr()
