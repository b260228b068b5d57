"""Tests of ccc_planner.reachability (Chen et al.'s reachable-length set; paper Examples 1 and 2)."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ompl import base as ob
from validator import assert_valid_path

from ccc_planner.dubins import dubins_candidates, shortest_path
from ccc_planner.errors import InvalidInputError
from ccc_planner.geometry import Pose
from ccc_planner.reachability import (
    CLASS_NAMES,
    SET_NAMES,
    Reachability,
    reachable_intervals,
    reachable_lengths,
)

TWO_PI = 2.0 * math.pi
EXAMPLE_1 = ((-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0))
EXAMPLE_2 = ((-30.0, 10.0, 0.714), (0.0, 0.0, 0.0))


# ----------------------------------------------------------------------------------------------
# an independent construction of the CCC and CSC lengths (complex numbers, position angles)


def _centre(pose, sign: float, r: float) -> complex:
    """Centre of the left (sign=+1) / right (-1) circle at ``pose``."""
    return complex(pose[0], pose[1]) + sign * r * 1j * cmath.exp(1j * pose[2])


def _arc(sign: float, from_angle: float, to_angle: float) -> float:
    """Angle turned on a circle moving from position angle ``from_angle`` to ``to_angle`` (sign = sense)."""
    return (sign * (to_angle - from_angle)) % TWO_PI


def _position_angle(pose, sign: float) -> float:
    """Position angle of the pose on its circle of sense ``sign``: heading - sign * pi/2."""
    return pose[2] - sign * math.pi / 2


def ccc_lengths_by_hand(start, goal, word: str, r: float) -> list[float]:
    """Both CCC lengths via the law of cosines at the first centre (sorted)."""
    s = 1.0 if word[0] == "L" else -1.0
    c1, c3 = _centre(start, s, r), _centre(goal, s, r)
    dist = abs(c3 - c1)
    if not 0 < dist <= 4 * r:
        return []
    out = []
    for side in (1, -1):
        gamma = math.acos(dist / (4 * r))
        c2 = c1 + 2 * r * cmath.exp(1j * (cmath.phase(c3 - c1) + side * gamma))
        t1_angle = cmath.phase(c2 - c1)  # position angle of the first tangent point on circle 1
        t3_angle = cmath.phase(c2 - c3)  # ... of the second tangent point on circle 3
        first = _arc(s, _position_angle(start, s), t1_angle)
        middle = _arc(-s, cmath.phase(c1 - c2), cmath.phase(c3 - c2))
        last = _arc(s, t3_angle, _position_angle(goal, s))
        out.append(r * (first + middle + last))
    return sorted(out)


def csc_lengths_by_hand(start, goal, r: float) -> dict[str, float]:
    """CSC lengths from tangent lines between circles (outer for LSL/RSR, inner for LSR/RSL)."""
    out = {}
    for word in ("LSL", "RSR", "LSR", "RSL"):
        s1, s3 = (1.0 if ch == "L" else -1.0 for ch in word[::2])
        c1, c3 = _centre(start, s1, r), _centre(goal, s3, r)
        v = c3 - c1
        if s1 == s3:
            straight, heading = abs(v), cmath.phase(v)
        elif abs(v) >= 2 * r:
            straight = math.sqrt(abs(v) ** 2 - 4 * r * r)
            heading = cmath.phase(v) - math.atan2(2 * r * s3, straight)
        else:
            continue
        first = (s1 * (heading - start[2])) % TWO_PI
        last = (s3 * (goal[2] - heading)) % TWO_PI
        out[word] = r * (first + last) + straight
    return out


def ompl_length(start, goal, r: float) -> float:
    space = ob.DubinsStateSpace(r)
    a, b = space.allocState(), space.allocState()
    for state, pose in ((a, start), (b, goal)):
        state.setX(pose[0])
        state.setY(pose[1])
        state.setYaw(pose[2])
    return space.distance(a, b)


# ----------------------------------------------------------------------------------------------
# paper examples


def test_example_1_exact_l1_l2():
    start, goal = EXAMPLE_1
    reach = reachable_lengths(start, goal, 1.0)
    assert reach.shortest.word == "RSL"
    assert reach.l_m == pytest.approx(3.4837, abs=1e-4)
    assert reach.l_m == pytest.approx(ompl_length(start, goal, 1.0), abs=1e-12)
    assert reach.reachability_class == "Oc" and reach.sets == ()

    lrl = ccc_lengths_by_hand(start, goal, "LRL", 1.0)
    rlr = ccc_lengths_by_hand(start, goal, "RLR", 1.0)
    csc = csc_lengths_by_hand(start, goal, 1.0)
    assert min(csc.values()) == pytest.approx(reach.l_m, abs=1e-12)
    others = [v for k, v in csc.items() if k != "RSL"]
    l1 = max(lrl[0], rlr[0])
    l2 = min([reach.l_m + TWO_PI, lrl[1], rlr[1], *others])
    print(f"Example 1: l_m = {reach.l_m:.12f}, l1 = {reach.l1:.12f}, l2 = {reach.l2:.12f}")
    assert reach.l1 == pytest.approx(l1, abs=1e-12)
    assert reach.l2 == pytest.approx(l2, abs=1e-12)
    # the paper's printed 4.144 / 6.856 come from a coarse sweep
    assert reach.l1 == pytest.approx(4.144, abs=5e-3) and reach.l2 == pytest.approx(6.856, abs=1e-2)
    assert reach.intervals == ((reach.l_m, reach.l1), (reach.l2, math.inf))


def test_example_1_lengths_of_the_paper_table():
    reach = reachable_lengths(*EXAMPLE_1)
    for length in (3.484, 3.60, 4.05, 7.00, 11.15, 12.45, 14.90):
        assert reach.contains(length)
    for length in (3.40, 4.2, 5.0, 6.8):
        assert not reach.contains(length)
    assert reach.nearest_below(5.0) == reach.l1 and reach.nearest_above(5.0) == reach.l2
    assert reach.nearest_below(3.0) is None and reach.nearest_above(3.0) == reach.l_m
    assert reach.nearest_below(4.0) == 4.0 == reach.nearest_above(4.0)


def test_example_1_witness_paths_are_valid():
    """The paths at l_m, l1 and l2 exist (candidates), checked by the independent validator."""
    start, goal = EXAMPLE_1
    reach = reachable_lengths(start, goal, 1.0)
    by_length = {round(c.length, 12): c for c in dubins_candidates(start, goal, 1.0)}
    for length in (reach.l_m, reach.l1, reach.l2):
        path = by_length[round(length, 12)]
        assert_valid_path(path.to_trajectory(), start, goal, length, 1.0)


def test_example_1_with_printed_heading():
    """With the printed 0.785 rad, l_m = 3.4833, not the paper's 3.484: the paper used pi/4."""
    reach = reachable_lengths((-3.0, 1.0, 0.785), (0.0, 0.0, 0.0), 1.0)
    assert reach.reachability_class == "Oc" and reach.l_m == pytest.approx(3.48333, abs=1e-5)


def test_example_2():
    reach = reachable_lengths(*EXAMPLE_2, r_min=1.0)
    assert reach.shortest.word == "RSL"
    assert reach.l_m == pytest.approx(31.809, abs=5e-4)
    assert reach.reachability_class == "O"
    assert "O3" in reach.sets
    assert set(reach.sets) & {"O1", "O2", "O4", "O5"}  # paper's lemma: O3 has no unique elements
    assert reach.intervals == ((reach.l_m, math.inf),)
    assert reach.l1 is None and reach.l2 is None
    assert reach.to_dict() == {
        "class": "O",
        "sets": list(reach.sets),
        "shortest": {"word": "RSL", "length": reach.l_m},
        "l1": None,
        "l2": None,
        "reachable": [[reach.l_m, None]],
    }


# ----------------------------------------------------------------------------------------------
# classes on random pairs


def random_pairs(n: int, seed: int, span: float = 5.0):
    rng = np.random.default_rng(seed)
    starts = np.column_stack([rng.uniform(-span, span, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    goals = np.column_stack([rng.uniform(-span, span, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    return starts, goals


def test_class_frequencies():
    starts, goals = random_pairs(20_000, seed=2024)
    result = reachable_intervals(starts, goals, 1.0)
    counts = np.bincount(result.class_code, minlength=4)
    fractions = dict(zip(CLASS_NAMES, (counts / counts.sum()).round(4).tolist()))
    oc = result.class_code == CLASS_NAMES.index("Oc")
    no_gap = float(np.mean(result.l1[oc] >= result.l2[oc]))
    print(f"class fractions (positions in [-5, 5]^2, r_min = 1): {fractions}; Oc with l1 >= l2: {no_gap:.3f}")
    assert counts[CLASS_NAMES.index("CCC")] > 0 and counts[CLASS_NAMES.index("O")] > 0 and oc.sum() > 100
    assert 0.15 <= no_gap <= 0.35  # "about a quarter"
    assert not result.has_gap[oc & (result.l1 >= result.l2)].any()


def test_oc_pair_without_gap():
    starts, goals = random_pairs(5_000, seed=9)
    result = reachable_intervals(starts, goals, 1.0)
    i = int(np.flatnonzero((result.class_code == CLASS_NAMES.index("Oc")) & ~result.has_gap)[0])
    reach = reachable_lengths(starts[i], goals[i], 1.0)
    assert reach.reachability_class == "Oc" and reach.l1 >= reach.l2
    assert reach.intervals == ((reach.l_m, math.inf),) and not reach.has_gap


def test_ccc_class_pair():
    reach = reachable_lengths((0.0, 0.0, 0.0), (0.5, 0.5, math.pi), 1.0)
    assert reach.shortest.word in ("LRL", "RLR")
    assert reach.reachability_class == "CCC" and reach.sets == ()
    assert reach.intervals == ((reach.l_m, math.inf),) and reach.l1 is None


def test_vectorised_agrees_with_scalar():
    starts, goals = random_pairs(5_000, seed=31)
    radii = 10.0 ** np.random.default_rng(32).uniform(-0.5, 0.5, 5_000)
    result = reachable_intervals(starts, goals, radii)
    for i, (p, q, r) in enumerate(zip(starts, goals, radii)):
        reach = reachable_lengths(p, q, r)
        eps = 1e-12 * max(1.0, reach.l_m)
        assert CLASS_NAMES[result.class_code[i]] == reach.reachability_class
        assert tuple(n for n, held in zip(SET_NAMES, result.sets[i]) if held) == reach.sets
        assert abs(result.l_m[i] - reach.l_m) <= eps
        assert bool(result.has_gap[i]) == reach.has_gap
        if reach.l1 is None:
            assert np.isnan(result.l1[i]) and np.isnan(result.l2[i])
        else:
            assert abs(result.l1[i] - reach.l1) <= eps and abs(result.l2[i] - reach.l2) <= eps


# ----------------------------------------------------------------------------------------------
# coincident poses and invalid input


@pytest.mark.parametrize("turns", [0, 1, -3])
def test_coincident_poses(turns):
    reach = reachable_lengths((2.0, -1.0, 0.5), (2.0, -1.0, 0.5 + TWO_PI * turns), 2.0)
    assert reach.reachability_class == "coincident"
    assert reach.l_m == 0.0
    assert reach.intervals == ((0.0, 0.0), (4 * math.pi, math.inf))
    assert reach.contains(0.0) and not reach.contains(1.0) and reach.contains(4 * math.pi) and reach.contains(100.0)
    assert reach.nearest_below(1.0) == 0.0 and reach.nearest_above(1.0) == 4 * math.pi
    assert reach.to_dict()["reachable"] == [[0.0, 0.0], [4 * math.pi, None]]
    vec = reachable_intervals(np.array([[2.0, -1.0, 0.5]]), np.array([[2.0, -1.0, 0.5 + TWO_PI * turns]]), 2.0)
    assert vec.class_code[0] == CLASS_NAMES.index("coincident") and vec.has_gap[0]
    assert vec.l1[0] == 0.0 and vec.l2[0] == 4 * math.pi


@pytest.mark.parametrize(
    "start, goal, r_min, name",
    [
        ((math.nan, 0, 0), (1, 1, 0), 1.0, "start"),
        ((0, 0, math.inf), (1, 1, 0), 1.0, "start"),
        ((0, 0, 0), (1, -math.inf, 0), 1.0, "goal"),
        ((0, 0, 0), (1, 1, 0), 0.0, "r_min"),
        ((0, 0, 0), (1, 1, 0), -2.0, "r_min"),
        ((0, 0, 0), (1, 1, 0), math.nan, "r_min"),
        ((0, 0, 0), (1, 1, 0), "one", "r_min"),
    ],
)
def test_invalid_input_names_the_value(start, goal, r_min, name):
    with pytest.raises(InvalidInputError) as info:
        reachable_lengths(start, goal, r_min)
    assert info.value.name == name
    assert name in str(info.value)


def test_invalid_arrays():
    with pytest.raises(InvalidInputError) as info:
        reachable_intervals(np.zeros((2, 3)), np.full((2, 3), np.nan), 1.0)
    assert info.value.name == "goals[0]"


def _hypot_disagreements(count: int) -> list[tuple[float, float]]:
    """Offsets (dx, dy) whose ``np.hypot`` and ``math.hypot`` differ (by an ulp), from a fixed random sequence."""
    rng, found = np.random.default_rng(7), []
    while len(found) < count:
        dx, dy = rng.uniform(0.1, 10.0, 2).tolist()
        if float(np.hypot(dx, dy)) != math.hypot(dx, dy):
            found.append((dx, dy))
    return found


def _radius_at(distance: float) -> float:
    """The r_min (m) whose largest supported start-goal distance ``MAX_LENGTH_RATIO * r_min`` is ``distance``."""
    from ccc_planner.geometry import MAX_LENGTH_RATIO

    r = distance / MAX_LENGTH_RATIO
    while MAX_LENGTH_RATIO * r > distance:
        r = math.nextafter(r, 0.0)
    while MAX_LENGTH_RATIO * math.nextafter(r, math.inf) <= distance:
        r = math.nextafter(r, math.inf)
    return r


def test_arrays_refuse_exactly_the_pairs_reachable_lengths_refuses_at_the_distance_bound():
    """A start-goal distance at ``MAX_LENGTH_RATIO x r_min`` to the ulp, where ``np.hypot`` and ``math.hypot``
    round differently: the vectorised check agrees with the scalar one on every pair (it once decided with
    np.hypot), and a pair it passes does not hide a later one outside the range."""
    for dx, dy in _hypot_disagreements(6):
        for distance in (float(np.hypot(dx, dy)), math.hypot(dx, dy)):
            r = _radius_at(distance)
            start, goal = (0.0, 0.0, 0.0), (dx, dy, 0.0)
            try:
                reachable_lengths(start, goal, r)
                scalar = None
            except InvalidInputError as exc:
                scalar = exc.name
            try:
                reachable_intervals(np.array([start]), np.array([goal]), r)
                vectorised = None
            except InvalidInputError as exc:
                vectorised = exc.name
            assert vectorised == scalar, (dx, dy, r)
            with pytest.raises(InvalidInputError) as info:  # the second pair's r_min is below the range
                reachable_intervals(np.array([start, start]), np.array([goal, goal]), np.array([r, 1e-200]))
            assert info.value.name == ("r_min" if scalar is None else scalar)


# ----------------------------------------------------------------------------------------------
# properties

coord = st.floats(-20, 20, allow_nan=False)
pose = st.tuples(coord, coord, st.floats(-7, 7, allow_nan=False))
radius = st.floats(0.1, 5, allow_nan=False)


def _check_intervals(reach: Reachability) -> None:
    ivs = reach.intervals
    assert ivs[0][0] == reach.l_m
    assert math.isinf(ivs[-1][1])
    for lo, hi in ivs:
        assert lo <= hi
    for (_, hi), (lo, _) in zip(ivs, ivs[1:]):
        assert hi < lo


@settings(max_examples=300, deadline=None, derandomize=True)
@given(pose, pose, radius)
def test_intervals_sorted_disjoint_from_l_m(start, goal, r):
    reach = reachable_lengths(start, goal, r)
    _check_intervals(reach)
    assert reach.l_m == shortest_path(start, goal, r).length
    assert reach.shortest.length == reach.l_m
    assert reach.contains(reach.l_m) and reach.contains(reach.l_m + 1e6)
    d = reach.to_dict()
    assert d["class"] == reach.reachability_class and d["reachable"][-1][1] is None


@settings(max_examples=300, deadline=None, derandomize=True)
@given(pose, pose, radius, st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi))
def test_invariant_under_rigid_motion(start, goal, r, tx, ty, rot):
    def move(p):
        c, s = math.cos(rot), math.sin(rot)
        return (c * p[0] - s * p[1] + tx, s * p[0] + c * p[1] + ty, p[2] + rot)

    a = reachable_lengths(start, goal, r)
    b = reachable_lengths(move(start), move(goal), r)
    eps = 1e-9 * max(1.0, r, a.l_m)
    assert b.reachability_class == a.reachability_class
    assert b.sets == a.sets
    assert b.l_m == pytest.approx(a.l_m, abs=eps)
    for x, y in ((a.l1, b.l1), (a.l2, b.l2)):
        assert (x is None) == (y is None)
        if x is not None:
            assert y == pytest.approx(x, abs=eps)
    assert len(a.intervals) == len(b.intervals)


# --------------------------------------------------------------------------- degenerate pairs at the tolerance
# (found by bench/fuzz.py): poses equal to within round-off, goals a micrometre straight ahead


def test_poses_equal_to_round_off_are_coincident():
    """Same position, headings 3.7e-10 rad apart: a 1e-10 m Dubins word is round-off, not a path that
    makes lengths below a full loop reachable."""
    from ccc_planner import UnreachableLengthError, plan

    start = (5.211639017969154, -1.1658416008906225, 0.906529556765814)
    goal = (5.211639017969154, -1.1658416008906225, 0.9065295563914972)
    r = 0.6755795792011796
    reach = reachable_lengths(start, goal, r)
    assert reach.reachability_class == "coincident" and reach.has_gap
    (lo, hi), (loop, top) = reach.intervals
    assert lo == hi < 1e-9 and loop == pytest.approx(2 * math.pi * r) and math.isinf(top)
    with pytest.raises(UnreachableLengthError):
        plan(start, goal, 0.3236870470683646, r)
    for length in (loop, 1.5 * loop):
        assert_valid_path(plan(start, goal, length, r), start, goal, length, r)


def test_goal_a_micrometre_straight_ahead_has_the_gap():
    """B 1e-6 m ahead of A with r_min 2.5 m: a path of 0.9 mm cannot come back to B; LSR's straight is
    sqrt(D^2 - 4 r^2) with D ~ 2 r, computed without cancellation so LSR is seen to be the bare straight."""
    from ccc_planner import UnreachableLengthError, plan

    start = (-5.7600991541134565, 1.891375262082704, -0.12728535686560913)
    goal = (-5.760098162203306, 1.8913751351407724, -0.12728535686560913)
    r = 2.524414020142706
    reach = reachable_lengths(start, goal, r)
    assert reach.has_gap and reach.l_m == pytest.approx(1e-6, rel=1e-3)
    assert reach.l2 > 2 * math.pi * r * 0.99
    with pytest.raises(UnreachableLengthError):
        plan(start, goal, 0.0008904518721807491, r)
    assert_valid_path(plan(start, goal, reach.l2, r), start, goal, reach.l2, r)


def test_goal_a_nanoradian_off_the_start_circle_keeps_the_gap():
    """B on A's right circle after 0.85 rad, its heading 2e-9 rad off: the short RLR's middle arc is ~1e-9 m,
    so that word is the circle's arc (not a CCC path widening [l_m, l1]); the on-circle gap stays."""
    from ccc_planner import UnreachableLengthError, plan

    start = (-0.18039434950277933, -3.2227693717521855, -2.082463545642365)
    goal = (-0.9956038830416579, -3.8220880977809673, -2.932835647898149)
    r = 1.2264593132301165
    reach = reachable_lengths(start, goal, r)
    assert reach.has_gap and reach.l1 == pytest.approx(reach.l_m) and reach.l2 > 8.7
    with pytest.raises(UnreachableLengthError):
        plan(start, goal, 2.7668461749844324, r)
    for length in (reach.l_m, reach.l2, 20.0):
        assert_valid_path(plan(start, goal, length, r), start, goal, length, r)


def test_the_cached_reachable_set_is_the_computed_one():
    """The per-pair cache: the same answer as a fresh computation, keyed by the exact input (signed zeros
    apart), with its candidates an immutable tuple."""
    from ccc_planner import reachability

    reachability._cached_reachable_lengths.cache_clear()
    a, b = Pose(-3.0, 1.0, math.pi / 4), Pose(0.0, 0.0, 0.0)
    first = reachability.reachable_lengths_and_candidates(a, b, 1.0)
    again = reachability.reachable_lengths_and_candidates(Pose(-3.0, 1.0, math.pi / 4), Pose(0.0, 0.0, 0.0), 1.0)
    assert again[0] is first[0] and reachability._cached_reachable_lengths.cache_info().hits == 1
    fresh = reachability._cached_reachable_lengths.__wrapped__(tuple(a), tuple(b), 1.0, (1.0,) * 6)
    assert fresh == first and isinstance(first[1], tuple)
    reachability.reachable_lengths_and_candidates(a, Pose(0.0, 0.0, -0.0), 1.0)
    assert reachability._cached_reachable_lengths.cache_info().misses == 2  # -0.0 is a pair of its own
    assert reachable_lengths(a, b, 2.0).r_min == 2.0


#: Goals within round-off of the start's circle, the arc from start to goal longer than pi r_min, whose shortest
#: word LSL has an empty straight that splits the arc arbitrarily, its first part just under pi r_min (from the fleet
#: acceptance run and the golden queries): they were classified Oc with a gap that the planner's own paths fill.
NEAR_CIRCLE_PAIRS = [
    ((-4.138039239216571, 1.5813066733308, -0.8555754534002485),
     (-3.809389232286832, 4.213672801670834, 3.748754182400728), 1.7821720876669864, (8.2057, 19.4034)),
    ((2.5312790442918587, -8.974688158798326, 0.6609071783508125),
     (-2.1309156551749364, -6.38620781679281, 4.608614811653526), 2.898557241258138, (11.44, 29.66)),
]


@pytest.mark.parametrize("start, goal, r_min, old_gap", NEAR_CIRCLE_PAIRS)
def test_a_goal_on_the_start_circle_past_a_half_turn_has_no_gap(start, goal, r_min, old_gap):
    """An LSL / RSR shortest path with an empty straight is one arc; one of pi r_min or more reaches every longer
    length (O1): both twins say [l_m, inf), and plan and plan_batch find valid paths across the old gap."""
    from ccc_planner import plan, plan_batch

    one = reachable_lengths(start, goal, r_min)
    many = reachable_intervals(np.array([start]), np.array([goal]), np.array([r_min]))
    assert one.reachability_class == "O" and one.intervals == ((one.l_m, math.inf),)
    assert not many.has_gap[0] and many.l_m[0] == one.l_m
    lengths = np.linspace(*old_gap, 7)[1:-1].tolist()
    batch = plan_batch([{"start": start, "goal": goal, "length": length, "r_min": r_min} for length in lengths])
    for length, path in zip(lengths, batch):
        assert_valid_path(path, start, goal, length, r_min)
        assert_valid_path(plan(start, goal, length, r_min), start, goal, length, r_min)
