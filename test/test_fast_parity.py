"""The float fast path (``ccc_planner.fast``) against its vectorised twins: one parity test per pair of functions
of the same name, on the same random inputs (hypothesis, derandomised), agreeing to round-off.

The floats follow the vectorised operations one for one; they differ only where libm and numpy round the last
bit of arctan2, arcsin, hypot or sin differently.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import reachable_cases
from hypothesis import given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner import ccc, dubins, objectives, reachability, search
from ccc_planner.choice import choose_path, choose_paths
from ccc_planner.families import CANDIDATE_NAMES, POLES, SIGN_PAIRS
from ccc_planner.fast import ccc as fast_ccc
from ccc_planner.fast import dubins as fast_dubins
from ccc_planner.fast import objectives as fast_objectives
from ccc_planner.fast import reachability as fast_reachability
from ccc_planner.fast import search as fast_search
from ccc_planner.geometry import Pose
from ccc_planner.tolerances import LENGTH_TOL, problem_scale

COORD = st.floats(-20.0, 20.0)
HEADING = st.floats(-7.0, 7.0)
RADIUS = st.floats(0.2, 5.0)
SIGNS = st.sampled_from(SIGN_PAIRS)
PAIR = dict(ax=COORD, ay=COORD, at=HEADING, bx=COORD, by=COORD, bt=HEADING, r=RADIUS)
SETTINGS = settings(derandomize=True, deadline=None, max_examples=200, database=None)
#: The members compared: both families of the pair evaluated at the same k.
MEMBER = dict(pole=st.sampled_from(POLES), offset=st.floats(-1.5, 1.5), loop1=st.booleans(), loop3=st.booleans())


def _families(ax, ay, at, bx, by, bt, r, signs):
    """Start, goal and the family (signs * r) as floats and vectorised (one row)."""
    a, b = Pose(ax, ay, at), Pose(bx, by, bt)
    r1, r3 = signs[0] * r, signs[1] * r
    return a, b, fast_ccc.family_geometry(a, b, r1, r3), ccc.family_geometry(
        np.array([a]), np.array([b]), np.array([r1]), np.array([r3]))


def _members(f, g, pole, offset, loop1, loop3):
    """The member at k = pole + offset of both families, as floats and vectorised."""
    m = fast_ccc.evaluate(f, 0, pole, offset, loop1, loop3)
    v = ccc.evaluate(g, np.array([pole]), np.array([loop1]), np.array([loop3]), np.array([offset]))
    return m, v


def _close(x: float, y: float, tol: float) -> bool:
    """Equal to ``tol`` relative (to at least 1), or both nan."""
    return (math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= tol * max(1.0, abs(x), abs(y))


@SETTINGS
@given(**PAIR, signs=SIGNS)
def test_family_geometry(ax, ay, at, bx, by, bt, r, signs):
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    assert f.exists == bool(g.exists[0])
    for name in fast_ccc.FamilyGeometry._fields[:fast_ccc.FamilyGeometry._fields.index("exists")]:
        assert _close(getattr(f, name), float(getattr(g, name)[0]), 1e-12), name


@SETTINGS
@given(**PAIR, signs=SIGNS, **MEMBER)
def test_evaluate(ax, ay, at, bx, by, bt, r, signs, pole, offset, loop1, loop3):
    """Every field of a member at k = pole + offset, to round-off (or both non-finite)."""
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    m, v = _members(f, g, pole, offset, loop1, loop3)
    if not math.isfinite(m.length):
        assert not np.isfinite(v.length[0])
        return
    scale = max(1.0, m.length)
    for name in ("k", "c1x", "c1y", "c2x", "c2y", "kappa2", "len1", "len2", "len3", "length"):
        assert abs(getattr(m, name) - float(getattr(v, name)[0])) <= 1e-9 * scale, name
    for name in ("theta1", "theta2", "phi1", "phi2", "phi3"):  # angles: 2 pi apart is the same heading
        gap = abs(math.remainder(getattr(m, name) - float(getattr(v, name)[0]), 2 * math.pi))
        assert gap <= 1e-9 or abs(getattr(m, name) - float(getattr(v, name)[0])) in (0.0, 2 * math.pi), name


@SETTINGS
@given(**PAIR, signs=SIGNS, **MEMBER)
def test_consistency_error(ax, ay, at, bx, by, bt, r, signs, pole, offset, loop1, loop3):
    """How far a member's arcs miss its joins (metres, radians): the same to round-off of the geometry."""
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    m, v = _members(f, g, pole, offset, loop1, loop3)
    if not math.isfinite(m.length):
        return
    ours = fast_ccc.consistency_error(f, m)
    theirs = [float(x[0]) for x in ccc.consistency_error(g, v)]
    assert all(abs(x - y) <= 1e-8 * max(1.0, m.length) for x, y in zip(ours, theirs)), (ours, theirs)


@SETTINGS
@given(**PAIR, signs=SIGNS, k=st.floats(-0.5 * math.pi, 1.5 * math.pi))
def test_loop_flags(ax, ay, at, bx, by, bt, r, signs, k):
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    ours = fast_ccc.loop_flags(f, k)
    at = fast_ccc.arcs(f, math.cos(k), math.sin(k), False, False)
    if any(abs(phi - math.pi) < 1e-9 for phi in (at[fast_ccc.ARC_PHI1], at[fast_ccc.ARC_PHI3])):
        return  # an arc of half a turn: the flag is round-off
    assert ours == tuple(bool(x[0]) for x in ccc.loop_flags(g, np.array([k])))


@SETTINGS
@given(**PAIR, signs=SIGNS)
def test_jump_parameters(ax, ay, at, bx, by, bt, r, signs):
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    for ours, theirs in zip(fast_ccc.jump_parameters(f), ccc.jump_parameters(g)):
        theirs = float(theirs[0])
        assert (math.isnan(ours) and math.isnan(theirs)) or abs(math.remainder(ours - theirs, 2 * math.pi)) <= 1e-9


@SETTINGS
@given(**PAIR, signs=SIGNS, r_min=RADIUS)
def test_curvature_limit_parameters(ax, ay, at, bx, by, bt, r, signs, r_min):
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    ours = fast_ccc.curvature_limit_parameters(f, r_min)
    theirs = ccc.curvature_limit_parameters(g, np.array([r_min]))[0].tolist()
    assert len(ours) == len(theirs)
    assert all(_close(x, y, 1e-9) for x, y in zip(ours, theirs)), (ours, theirs)


@SETTINGS
@given(**PAIR, signs=SIGNS)
def test_cut_points(ax, ay, at, bx, by, bt, r, signs):
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    ours = fast_search.cut_points(f, r, search.fixed_cut_list(search.GRID_POINTS))
    theirs = search.cut_points(g, np.array([r]), search.GRID_POINTS)[0].tolist()
    assert len(ours) == len(theirs)
    assert all(abs(x - y) <= 1e-9 for x, y in zip(ours, theirs))


@SETTINGS
@given(**PAIR, signs=SIGNS, **MEMBER)
def test_member_keys(ax, ay, at, bx, by, bt, r, signs, pole, offset, loop1, loop3):
    """The paper objective of a member (changeovers, peak curvature, jump): both keys are
    :func:`ccc_planner.objectives.paper_terms`'s rule, on floats and on arrays."""
    _, _, f, g = _families(ax, ay, at, bx, by, bt, r, signs)
    m, v = _members(f, g, pole, offset, loop1, loop3)
    if not math.isfinite(m.length):
        return
    # the same member (the float one, as a one-row array): the keys then agree exactly
    v = ccc.FamilyMember(*(np.array([getattr(m, name)]) for name in ccc.FamilyMember.__dataclass_fields__))
    ours = fast_objectives.member_keys(f, m)
    theirs = tuple(float(x[0]) for x in objectives.member_keys(g, v))
    assert ours == theirs


@pytest.mark.parametrize("seed", [3, 4])
def test_solve_families(seed: int):
    """The members of length L of the four +-r_min families: the same members (family, k to 1e-7 rad) in the
    same order, on 100 random reachable queries per seed (lengths at and between the set's boundaries)."""
    fixed = search.fixed_cut_list(search.GRID_POINTS)
    fractions = search.interior_fraction_list(search.SUBDIVISIONS)
    for case in reachable_cases(100, seed=seed):
        a, b = Pose(*map(float, case.start)), Pose(*map(float, case.goal))
        length, r = float(case.length), float(case.r_min)
        ftol = LENGTH_TOL * problem_scale(a, b, length, r)
        found = fast_search.solve_families([fast_ccc.family_geometry(a, b, s1 * r, s3 * r) for s1, s3 in SIGN_PAIRS],
                                           length, r, ftol, fixed, fractions)
        ours = [(m.family, m.k) for f, m in found if fast_search.is_well_formed(f, m, ftol)]
        g = ccc.family_geometry(np.array([a] * 4), np.array([b] * 4), np.array([s1 * r for s1, _ in SIGN_PAIRS]),
                                np.array([s3 * r for _, s3 in SIGN_PAIRS]))
        solutions, members = search.solve_families(g, length, r, ftol)
        theirs = list(zip(solutions.family.tolist(), members.k.tolist()))
        assert [fam for fam, _ in ours] == [fam for fam, _ in theirs], case.call_repr()
        assert all(abs(x - y) <= 1e-7 for (_, x), (_, y) in zip(ours, theirs)), case.call_repr()


@pytest.mark.parametrize("seed", [3, 4])
def test_choose_path(seed: int):
    """The path of one query (the float search) and of the same queries at once (vectorised): the same
    word, terminal radii and k (1e-7 rad), lengths to 1e-9, every path valid; 150 random reachable queries."""
    cases = reachable_cases(150, seed=seed)
    starts = np.array([c.start for c in cases], dtype=float)
    goals = np.array([c.goal for c in cases], dtype=float)
    lengths = np.array([c.length for c in cases], dtype=float)
    radii = np.array([c.r_min for c in cases], dtype=float)
    batch = choose_paths(starts, goals, lengths, radii)
    for case, theirs, a, b, length, r in zip(cases, batch, starts.tolist(), goals.tolist(), lengths.tolist(),
                                             radii.tolist()):
        a, b = Pose(*a), Pose(*b)
        ours = choose_path(a, b, length, r, dubins.dubins_candidates(a, b, r))
        assert ours is not None and theirs is not None, case.call_repr()
        assert_valid_path(ours, a, b, length, r)
        assert_valid_path(theirs, a, b, length, r)
        assert (ours.word, ours.r1, ours.r3) == (theirs.word, theirs.r1, theirs.r3), case.call_repr()
        assert _close(ours.k, theirs.k, 1e-7), case.call_repr()


@SETTINGS
@given(**PAIR)
def test_candidate_pieces(ax, ay, at, bx, by, bt, r):
    """The Dubins candidates' piece lengths (metres): the same words exist, pieces to 1e-11 of the scale."""
    a, b = Pose(ax, ay, at), Pose(bx, by, bt)
    ours = dict(fast_dubins.candidate_pieces(a, b, r))
    theirs = dubins.candidate_pieces(np.array([a]), np.array([b]), np.array([r]))[:, :, 0]
    scale = fast_dubins.dubins_scale(a, b, r)
    assert scale == float(dubins.dubins_scale(np.array([a]), np.array([b]), np.array([r]))[0])
    for index, name in enumerate(CANDIDATE_NAMES):
        if index not in ours:
            assert np.isnan(theirs[index]).all(), name
            continue
        for x, y in zip(ours[index], theirs[index].tolist()):  # an arc of 2 pi r is one of 0 (snapped)
            assert abs(x - y) <= 1e-11 * scale or abs(abs(x - y) - 2 * math.pi * r) <= 1e-11 * scale, name


@SETTINGS
@given(**PAIR)
def test_classify(ax, ay, at, bx, by, bt, r):
    """The class, sets O1-O5, Chen's l1, l2 and the shortest word of a pair, from the same Dubins pieces."""
    a, b = Pose(ax, ay, at), Pose(bx, by, bt)
    p, q, radius = np.array([a]), np.array([b]), np.array([r])
    pieces = dubins.candidate_pieces(p, q, radius)
    existing = [(i, tuple(pieces[i, :, 0].tolist())) for i in range(len(CANDIDATE_NAMES))
                if not np.isnan(pieces[i, :, 0]).any()]
    ours = fast_reachability.classify(a, b, r, existing)
    theirs = reachability.classify(p, q, radius, pieces)
    assert ours.class_code == int(theirs.class_code[0])
    assert ours.sets == tuple(theirs.sets[0].tolist())
    assert ours.shortest_index == int(theirs.shortest_index[0])
    assert ours.has_gap == bool(theirs.has_gap[0])
    if ours.has_gap:
        assert _close(ours.l1, float(theirs.l1[0]), 1e-12) and _close(ours.l2, float(theirs.l2[0]), 1e-12)
