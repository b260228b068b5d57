"""Tests of ccc_planner.dubins against OMPL's DubinsStateSpace and the independent path validator.

OMPL 2.0.1 (``ompl`` on PyPI) is the reference: ``DubinsStateSpace(r).distance(s1, s2)``
is the forward (asymmetric, ``isSymmetric=False`` by default) Dubins length in
**metres** (checked below), not in units of the turning radius.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ompl import base as ob  # a hard dependency of the tests: no skip if missing
from validator import assert_valid_path, integrate

from ccc_planner.dubins import (
    CANDIDATE_NAMES,
    WORDS,
    DubinsPath,
    candidate_segment_lengths,
    dubins_candidates,
    shortest_lengths,
    shortest_path,
)
from ccc_planner.errors import InvalidInputError
from ccc_planner.geometry import Pose

TOL = 1e-9
TWO_PI = 2.0 * math.pi


# ----------------------------------------------------------------------------------------------
# reference and data


class OmplDubins:
    """OMPL Dubins lengths (metres).

    A ``DubinsStateSpace`` per radius would be exact, but thousands of spaces make
    interpreter exit take minutes; so a few radii get their own space and the
    rest are scaled into the unit-radius space (OMPL itself divides by the radius).
    """

    def __init__(self) -> None:
        self._spaces: dict[float, tuple] = {}

    def _space(self, r_min: float):
        if r_min not in self._spaces:
            space = ob.DubinsStateSpace(r_min)
            self._spaces[r_min] = (space, space.allocState(), space.allocState())
        return self._spaces[r_min]

    def length(self, start, goal, r_min: float) -> float:
        r_min = float(r_min)
        own = r_min in self._spaces or len(self._spaces) < 8
        space, s1, s2 = self._space(r_min if own else 1.0)
        unit = 1.0 if own else r_min
        for state, pose in ((s1, start), (s2, goal)):
            state.setX(float(pose[0]) / unit)
            state.setY(float(pose[1]) / unit)
            state.setYaw(float(pose[2]))
        return space.distance(s1, s2) * unit

    def lengths(self, starts, goals, radii) -> np.ndarray:
        return np.array([self.length(p, q, r) for p, q, r in zip(starts, goals, radii)])

OMPL = OmplDubins()


def random_pairs(n: int, seed: int):
    """Random starts/goals (positions within 10 r_min-ish) and log-uniform radii in [0.1, 10] m."""
    rng = np.random.default_rng(seed)
    radii = 10.0 ** rng.uniform(-1, 1, n)
    span = radii * rng.uniform(0.5, 8.0, n)
    starts = np.column_stack([rng.uniform(-1, 1, n) * 50, rng.uniform(-1, 1, n) * 50, rng.uniform(-np.pi, np.pi, n)])
    goals = np.column_stack(
        [starts[:, 0] + span * rng.uniform(-1, 1, n), starts[:, 1] + span * rng.uniform(-1, 1, n),
         rng.uniform(-np.pi, np.pi, n)]
    )
    return starts, goals, radii


def _on_circle(starts, radii, turn, angle):
    """Goal reached from ``starts`` by turning ``angle`` rad on the circle of signed radius ``turn * radii``."""
    r = turn * radii
    th = starts[:, 2]
    cx, cy = starts[:, 0] - r * np.sin(th), starts[:, 1] + r * np.cos(th)
    th2 = th + turn * angle
    return np.column_stack([cx + r * np.sin(th2), cy - r * np.cos(th2), th2])


def edge_pairs(n_per_kind: int, seed: int):
    """Degenerate and near-degenerate pairs, ``n_per_kind`` of each of ten kinds (deterministic)."""
    rng = np.random.default_rng(seed)
    m = n_per_kind
    kinds = []

    def base():
        radii = 10.0 ** rng.uniform(-1, 1, m)
        starts = np.column_stack([rng.uniform(-20, 20, m), rng.uniform(-20, 20, m), rng.uniform(-np.pi, np.pi, m)])
        return starts, radii

    # goal on the start's turning circle (left / right), any angle incl. ~0, ~pi, ~2pi
    starts, radii = base()
    special = rng.choice([0.0, 1e-12, math.pi, TWO_PI - 1e-12], m // 2)
    angle = np.concatenate([rng.uniform(0, TWO_PI, m - m // 2), special])
    turn = rng.choice([-1.0, 1.0], m)
    kinds.append((starts, _on_circle(starts, radii, turn, angle), radii))
    # straight ahead, heading +- 2 pi n
    starts, radii = base()
    d = radii * rng.uniform(0, 20, m)
    n_turns = rng.integers(-3, 4, m)
    goals = np.column_stack([starts[:, 0] + d * np.cos(starts[:, 2]), starts[:, 1] + d * np.sin(starts[:, 2]),
                             starts[:, 2] + TWO_PI * n_turns])
    kinds.append((starts, goals, radii))
    # coincident (heading +- 2 pi n)
    starts, radii = base()
    goals = starts.copy()
    goals[:, 2] += TWO_PI * rng.integers(-3, 4, m)
    kinds.append((starts, goals, radii))
    # straight behind (same heading), short and long
    starts, radii = base()
    d = radii * rng.uniform(0, 6, m)
    goals = np.column_stack([starts[:, 0] - d * np.cos(starts[:, 2]), starts[:, 1] - d * np.sin(starts[:, 2]),
                             starts[:, 2]])
    kinds.append((starts, goals, radii))
    # random with headings offset by +- 2 pi n (large n)
    starts, goals, radii = random_pairs(m, seed + 1)
    starts[:, 2] += TWO_PI * rng.integers(-50, 51, m)
    goals[:, 2] += TWO_PI * rng.integers(-50, 51, m)
    kinds.append((starts, goals, radii))
    # tiny and huge r_min
    for exponent in (-6, 6):
        starts, goals, radii = random_pairs(m, seed + 10 + exponent)
        kinds.append((starts, goals, radii * 10.0**exponent))
    # near-degenerate: on-circle goals perturbed by ~1e-14 r (below every snap) or ~1e-4 r (above OMPL's)
    starts, radii = base()
    goals = _on_circle(starts, radii, rng.choice([-1.0, 1.0], m), rng.uniform(0, TWO_PI, m))
    size = np.where(np.arange(m) % 2 == 0, 1e-14, 1e-4)[:, None]
    goals += size * rng.normal(0, 1, (m, 3)) * np.column_stack([radii, radii, np.ones(m)])
    kinds.append((starts, goals, radii))
    # arc - arc tangency: goal turned on a circle of the other sense after a first arc (D = 2 r for LSR / RSL)
    starts, radii = base()
    turn = rng.choice([-1.0, 1.0], m)
    mid = _on_circle(starts, radii, turn, rng.uniform(0, TWO_PI, m))
    kinds.append((starts, _on_circle(mid, radii, -turn, rng.uniform(0, TWO_PI, m)), radii))
    # CCC with the terminal circles 4 r apart (D = 4 r): arc, half turn of the other sense, arc
    starts, radii = base()
    mid = _on_circle(starts, radii, turn, rng.uniform(0, TWO_PI, m))
    mid = _on_circle(mid, radii, -turn, np.full(m, math.pi))
    kinds.append((starts, _on_circle(mid, radii, turn, rng.uniform(0, TWO_PI, m)), radii))
    starts = np.concatenate([k[0] for k in kinds])
    goals = np.concatenate([k[1] for k in kinds])
    radii = np.concatenate([k[2] for k in kinds])
    return starts, goals, radii


def scale_of(starts, goals, radii):
    return np.maximum.reduce([np.ones(len(radii)), radii, np.hypot(*(goals[:, :2] - starts[:, :2]).T)])


RANDOM = random_pairs(10_000, seed=12345)
EDGE = edge_pairs(1_000, seed=777)


# ----------------------------------------------------------------------------------------------
# agreement with OMPL


def test_ompl_distance_is_in_metres():
    assert OMPL.length((0, 0, 0), (0, 5.0, math.pi), 2.5) == pytest.approx(math.pi * 2.5, rel=1e-12)
    assert OMPL.length((0, 0, 0), (10.0, 0, 0), 2.5) == pytest.approx(10.0, rel=1e-12)


def _relative_errors(data):
    starts, goals, radii = data
    ours = shortest_lengths(starts, goals, radii)
    return (ours - OMPL.lengths(starts, goals, radii)) / scale_of(starts, goals, radii)


def test_vectorised_lengths_agree_with_ompl_on_random_pairs():
    err = np.abs(_relative_errors(RANDOM))
    print(f"random: max |ours - OMPL| / scale = {err.max():.3g} over {len(err)} pairs")
    assert err.max() <= TOL


def test_vectorised_lengths_agree_with_ompl_on_edge_pairs():
    """Edge cases agree to 1e-9 except where OMPL's own tolerances bite.

    OMPL snaps angles in (-1e-7, 0) and within 5e-7 of 2 pi to 0 and accepts
    inner tangents with ``tmp >= -1e-7`` (``DUBINS_ZERO``), and its square root of
    a round-off-sized ``tmp`` is ~1e-8: on such pairs (goal on or near the start's
    circle, where an inner tangent degenerates) OMPL reports up to ~2e-8 of the scale
    too much. There we require our length to be the shorter one, by less than 1e-7 of
    the scale, and our path to be valid (independent validator, 1e-9): a valid path
    shorter than OMPL's length shows OMPL's value is not the minimum.
    """
    err = _relative_errors(EDGE)
    outside = np.flatnonzero(np.abs(err) > TOL)
    print(f"edge: {len(err) - len(outside)}/{len(err)} pairs agree with OMPL to {TOL:g}; "
          f"max |err| elsewhere {np.abs(err).max():.3g}")
    assert len(outside) <= 0.01 * len(err)
    assert (err[outside] < 0).all() and (err[outside] > -1e-7).all()
    starts, goals, radii = EDGE
    for i in outside:
        path = shortest_path(starts[i], goals[i], radii[i])
        assert_valid_path(path.to_trajectory(), starts[i], goals[i], path.length, radii[i])


def test_on_circle_goals_are_exact_arcs():
    """A goal reached by turning up to pi on the start's circle: the arc, to round-off (OMPL: ~1e-8)."""
    rng = np.random.default_rng(4)
    n = 2000
    radii = 10.0 ** rng.uniform(-2, 2, n)
    starts = np.column_stack([rng.uniform(-30, 30, n), rng.uniform(-30, 30, n), rng.uniform(-np.pi, np.pi, n)])
    angle = rng.uniform(0, math.pi, n)
    goals = _on_circle(starts, radii, rng.choice([-1.0, 1.0], n), angle)
    lengths = shortest_lengths(starts, goals, radii)
    err = np.abs(lengths - radii * angle) / np.maximum(1.0, radii)
    print(f"on-circle arcs: max |length - r angle| / max(1, r) = {err.max():.3g}")
    assert err.max() <= 1e-12


def test_goals_a_nanometre_off_the_circle_are_reached_exactly():
    """Between our snap (1e-10) and OMPL's (1e-7), the exact shortest path may need a loop; it is valid."""
    rng = np.random.default_rng(5)
    n = 300
    radii = np.ones(n)
    starts = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)])
    goals = _on_circle(starts, radii, rng.choice([-1.0, 1.0], n), rng.uniform(0, math.pi, n))
    goals += 1e-9 * rng.normal(0, 1, (n, 3))
    for p, q, r in zip(starts, goals, radii):
        path = shortest_path(p, q, r)
        assert_valid_path(path.to_trajectory(), p, q, path.length, r)
        assert all(path.length <= c.length + 1e-12 for c in dubins_candidates(p, q, r))


@pytest.mark.parametrize("name, data", [("random", RANDOM), ("edge", EDGE)])
def test_scalar_agrees_with_vectorised_and_ompl(name, data):
    starts, goals, radii = (a[::5] for a in data)
    lengths, words = shortest_lengths(starts, goals, radii, return_words=True)
    for p, q, r, length, word in zip(starts, goals, radii, lengths, words):
        path = shortest_path(p, q, r)
        scale = max(1.0, r, math.dist(p[:2], q[:2]))
        assert abs(path.length - length) <= 1e-12 * scale
        assert path.word == WORDS[word]
        if name == "random":  # edge pairs: see the OMPL tolerance note above
            assert abs(path.length - OMPL.length(p, q, r)) <= TOL * scale


def test_candidate_segment_lengths_match_scalar_candidates():
    starts, goals, radii = (a[:500] for a in RANDOM)
    pieces = candidate_segment_lengths(starts, goals, radii)
    assert pieces.shape == (8, 3, 500)
    for i, (p, q, r) in enumerate(zip(starts, goals, radii)):
        by_name = {c.word + ("_" + c.variant if c.variant else ""): c for c in dubins_candidates(p, q, r)}
        for k, name in enumerate(CANDIDATE_NAMES):
            if name in by_name:
                np.testing.assert_allclose(pieces[k, :, i], by_name[name].segment_lengths, rtol=0, atol=1e-12 * r * 10)
            else:
                assert np.isnan(pieces[k, :, i]).all()


# ----------------------------------------------------------------------------------------------
# validity of the constructed paths


@pytest.mark.parametrize("name, data", [("random", RANDOM), ("edge", EDGE)])
def test_shortest_paths_are_valid(name, data):
    starts, goals, radii = (a[::10] for a in data)
    for p, q, r in zip(starts, goals, radii):
        path = shortest_path(p, q, r)
        assert_valid_path(path.to_trajectory(), p, q, path.length, r)


def test_every_candidate_reaches_the_goal():
    starts, goals, radii = (a[:400] for a in RANDOM)
    for p, q, r in zip(starts, goals, radii):
        for cand in dubins_candidates(p, q, r):
            assert_valid_path(cand.to_trajectory(), p, q, cand.length, r)


# ----------------------------------------------------------------------------------------------
# degenerate cases


@pytest.mark.parametrize("turn, letter", [(1.0, "L"), (-1.0, "R")])
@pytest.mark.parametrize("angle", [1e-6, 0.3, math.pi, 5.0, TWO_PI - 1e-6])
def test_goal_on_start_circle_is_one_arc(turn, letter, angle):
    start = np.array([[1.0, -2.0, 0.4]])
    goal = _on_circle(start, np.array([2.0]), np.array([turn]), np.array([angle]))[0]
    path = shortest_path(start[0], goal, 2.0)
    assert path.length == pytest.approx(2.0 * angle, rel=1e-9)
    traj = path.to_trajectory()
    assert traj.word == letter
    assert traj.changeover_points == ()
    assert_valid_path(traj, start[0], goal, path.length, 2.0)


@pytest.mark.parametrize("d", [1e-3, 0.5, 3.0, 1e4])
def test_goal_straight_ahead_is_one_straight(d):
    start = Pose(3.0, 4.0, -2.0)
    goal = Pose(3.0 + d * math.cos(-2.0), 4.0 + d * math.sin(-2.0), -2.0 + 4 * math.pi)
    path = shortest_path(start, goal, 1.0)
    assert path.length == pytest.approx(d, rel=1e-9)
    segs = path.segments()
    assert len(segs) == 1 and segs[0].letter == "S"
    assert_valid_path(path.to_trajectory(), start, goal, d, 1.0)


@pytest.mark.parametrize("extra_turns", [0, 1, -2])
def test_coincident_poses_have_length_zero(extra_turns):
    start = Pose(-7.0, 2.0, 1.0)
    path = shortest_path(start, Pose(-7.0, 2.0, 1.0 + TWO_PI * extra_turns), 1.5)
    assert path.length == 0.0
    assert path.segments() == ()
    traj = path.to_trajectory()
    assert traj.word == "" and traj.length == 0.0 and traj.end_pose == start


def test_no_negative_or_two_pi_pieces():
    for data in (RANDOM, EDGE):
        pieces = candidate_segment_lengths(*data)
        radii = data[2]
        finite = pieces[~np.isnan(pieces)]
        assert (finite >= 0.0).all()
        arcs = pieces[:, [0, 2], :] / radii
        assert (arcs[~np.isnan(arcs)] < TWO_PI - 1e-10).all()


def test_half_turn_goal_behind_and_paper_examples():
    assert shortest_path((0, 0, 0), (0, 2, math.pi), 1.0).length == pytest.approx(math.pi)
    ex1 = shortest_path((-3, 1, math.pi / 4), (0, 0, 0), 1.0)
    assert ex1.word == "RSL" and ex1.length == pytest.approx(3.4837, abs=1e-4)
    ex2 = shortest_path((-30, 10, 0.714), (0, 0, 0), 1.0)
    assert ex2.word == "RSL" and ex2.length == pytest.approx(31.809, abs=5e-4)


# ----------------------------------------------------------------------------------------------
# the two CCC solutions


def _middle_centre(path: DubinsPath):
    segs = path.segments()
    assert len(segs) == 3, path
    return np.array(segs[1].center)


@pytest.mark.parametrize("word", ["LRL", "RLR"])
def test_both_ccc_solutions_exist_and_mirror(word):
    start, goal, r = Pose(0.0, 0.0, 0.3), Pose(1.2, 0.4, 2.0), 1.0
    sols = [c for c in dubins_candidates(start, goal, r) if c.word == word]
    assert [s.variant for s in sols] == ["short", "long"]
    short, long = sols
    assert short.length < long.length - 1e-6
    sign = 1.0 if word[0] == "L" else -1.0
    c1 = np.array([start.x - sign * r * math.sin(start.theta), start.y + sign * r * math.cos(start.theta)])
    c3 = np.array([goal.x - sign * r * math.sin(goal.theta), goal.y + sign * r * math.cos(goal.theta)])
    m_short, m_long = _middle_centre(short), _middle_centre(long)
    for m in (m_short, m_long):
        assert np.linalg.norm(m - c1) == pytest.approx(2 * r) and np.linalg.norm(m - c3) == pytest.approx(2 * r)
    np.testing.assert_allclose((m_short + m_long) / 2, (c1 + c3) / 2, atol=1e-12)  # mirror images
    assert np.linalg.norm(m_short - m_long) > 0.1
    for s in sols:
        assert s.middle_length > 0 and s.variant in ("short", "long")
        assert_valid_path(s.to_trajectory(), start, goal, s.length, r)


def test_ccc_missing_when_terminal_circles_far_apart():
    words = {c.word for c in dubins_candidates((0, 0, 0), (20, 0, 0), 1.0)}
    assert words == {"LSL", "RSR", "LSR", "RSL"}


def test_properties_of_a_csc_path():
    start, goal = Pose(-6.0, 2.0, math.pi / 4), Pose(0.0, 0.0, 0.0)
    path = shortest_path(start, goal, 2.0)  # paper Example 1 scaled by 2
    assert path.word == "RSL" and path.variant == "" and path.is_csc
    assert path.eta == pytest.approx(path.segment_lengths[0] / 2.0)
    assert path.zeta == pytest.approx(path.segment_lengths[2] / 2.0)
    assert path.middle_length == path.segment_lengths[1]
    traj = path.to_trajectory(desired_length=path.length)
    assert traj.r1 == -2.0 and traj.r3 == 2.0 and math.isinf(traj.r2) and math.isnan(traj.k)
    assert len(traj.changeover_points) == 2
    assert_valid_path(traj, start, goal, path.length, 2.0)


def test_ccc_trajectory_radii():
    start, goal = Pose(0.0, 0.0, 0.3), Pose(1.2, 0.4, 2.0)
    for cand in dubins_candidates(start, goal, 1.5):
        if cand.word == "RLR":
            traj = cand.to_trajectory()
            assert (traj.r1, traj.r2, traj.r3) == (-1.5, 1.5, -1.5)


# ----------------------------------------------------------------------------------------------
# input validation


@pytest.mark.parametrize(
    "start, goal, r_min, name",
    [
        ((math.nan, 0, 0), (1, 1, 0), 1.0, "start"),
        ((0, 0, 0), (1, math.inf, 0), 1.0, "goal"),
        ((0, 0, 0), (1, 1, 0), 0.0, "r_min"),
        ((0, 0, 0), (1, 1, 0), -1.0, "r_min"),
        ((0, 0, 0), (1, 1, 0), math.nan, "r_min"),
        ((0, 0, 0), (1, 1, 0), math.inf, "r_min"),
        ((0, 0), (1, 1, 0), 1.0, "start"),
    ],
)
def test_invalid_inputs_are_named(start, goal, r_min, name):
    for fn in (shortest_path, dubins_candidates):
        with pytest.raises(InvalidInputError) as info:
            fn(start, goal, r_min)
        assert info.value.name == name


def test_invalid_array_inputs_are_named():
    good = np.zeros((3, 3))
    bad = good.copy()
    bad[1, 2] = math.nan
    cases = [(bad, good, 1.0, "starts[1]"), (good, bad, 1.0, "goals[1]"), (good, good, -1.0, "r_min"),
             (good, good, np.array([1.0, 0.0, 1.0]), "r_min[1]"), (good[:, :2], good, 1.0, "starts"),
             (good, good[:2], 1.0, "goals"), (good, good, np.ones(2), "r_min")]
    for starts, goals, r_min, name in cases:
        with pytest.raises(InvalidInputError) as info:
            shortest_lengths(starts, goals, r_min)
        assert info.value.name == name


# ----------------------------------------------------------------------------------------------
# properties

coord = st.floats(-50, 50, allow_nan=False)
heading = st.floats(-10, 10, allow_nan=False)
pose = st.tuples(coord, coord, heading)
radius = st.floats(0.05, 20, allow_nan=False)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(pose, pose, radius)
def test_shortest_is_bounded_by_distance_and_candidates(start, goal, r):
    path = shortest_path(start, goal, r)
    scale = max(1.0, r, math.dist(start[:2], goal[:2]))
    assert path.length >= math.dist(start[:2], goal[:2]) - 1e-12 * scale
    assert all(path.length <= c.length + 1e-12 * scale for c in dubins_candidates(start, goal, r))
    end = integrate(start, [(0.0 if s.signed_radius is None else 1 / s.signed_radius, s.length)
                            for s in path.segments()])
    if end:
        assert math.dist(end[-1][:2], goal[:2]) <= 1e-9 * scale


@settings(max_examples=300, deadline=None, derandomize=True)
@given(pose, pose, radius)
def test_reversal_and_mirror_symmetry(start, goal, r):
    length = shortest_path(start, goal, r).length
    scale = max(1.0, r, math.dist(start[:2], goal[:2]))
    reversed_pair = shortest_path((goal[0], goal[1], goal[2] + math.pi), (start[0], start[1], start[2] + math.pi), r)
    mirrored = shortest_path((start[0], -start[1], -start[2]), (goal[0], -goal[1], -goal[2]), r)
    assert reversed_pair.length == pytest.approx(length, abs=1e-9 * scale)
    assert mirrored.length == pytest.approx(length, abs=1e-9 * scale)


def test_shortest_lengths_in_blocks_are_the_same(monkeypatch):
    """``shortest_lengths`` works in blocks of ``SHORTEST_CHUNK`` pairs: block boundaries change no bit."""
    from ccc_planner import dubins

    rng = np.random.default_rng(17)
    starts = np.column_stack([rng.uniform(-5, 5, (103, 2)), rng.uniform(-4, 4, 103)])
    goals = np.column_stack([rng.uniform(-5, 5, (103, 2)), rng.uniform(-4, 4, 103)])
    radii = rng.uniform(0.5, 2.0, 103)
    whole, words = dubins.shortest_lengths(starts, goals, radii, return_words=True)
    monkeypatch.setattr(dubins, "SHORTEST_CHUNK", 7)
    blocks, block_words = dubins.shortest_lengths(starts, goals, radii, return_words=True)
    assert np.array_equal(whole, blocks) and np.array_equal(words, block_words)
    assert dubins.shortest_lengths(starts[:0], goals[:0], 1.0).shape == (0,)
