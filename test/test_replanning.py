"""The objective ``nearest`` (ccc_planner/replanning.py): stable replans.

Every path goes through test/validator.py.  The 1 000 random replans are in bench/replan_bench.py; here the
paper's Example 1 and 30 seeded replans.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import reachable_cases
from replan_cases import family_reaches, point_on
from validator import assert_valid_path, check_path

from ccc_planner import plan, plan_all, reachable_lengths
from ccc_planner.continuation import plan_continuous
from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.replanning import (
    closest_point,
    distances_to_path,
    family_of,
    hausdorff_distance,
    plan_nearest,
    remainder,
)

EX1 = ((-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0))


def assert_valid(path, start, goal, length, r_min):
    problems = check_path(path, start, goal, length, r_min)
    assert not problems, problems


def test_remainder_is_the_rest_of_the_path():
    old = plan(*EX1, 11.152)
    for s in np.linspace(0.0, old.length, 23).tolist():
        start = point_on(old, s)
        rest = remainder(old, start[:2])
        assert abs(rest.length - (old.length - s)) <= 1e-9 * old.length
        assert_valid(rest, start, EX1[1], old.length - s, 1.0)
        assert hausdorff_distance(rest, old) <= s + 1e-9  # a part of the old path
    index, s, distance = closest_point(old, (0.0, 5.0))
    assert distance == pytest.approx(min(distances_to_path(np.array([[0.0, 5.0]]), old)))


def test_distances_to_path_are_exact():
    """Against a dense sampling of the path (2e4 points, 5.6e-4 m apart: within 3e-4 m)."""
    old = plan(*EX1, 11.152)
    dense = np.array([point_on(old, s)[:2] for s in np.linspace(0.0, old.length, 20_001)])
    rng = np.random.default_rng(3)
    points = rng.uniform(-4.0, 3.0, (30, 2))
    exact = distances_to_path(points, old)
    brute = np.min(np.hypot(points[:, None, 0] - dense[None, :, 0], points[:, None, 1] - dense[None, :, 1]), axis=1)
    assert np.all(exact <= brute + 1e-12) and np.all(brute - exact <= 3e-4)
    assert np.max(distances_to_path(dense[::199], old)) < 1e-12


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.5, 0.9, 0.999])
def test_no_change_of_length_returns_the_remainder(fraction):
    """With dL = 0 and the new start on the old path, the replan is the old remainder (within 1e-9)."""
    old = plan(*EX1, 11.152)
    start = point_on(old, fraction * old.length)
    rest = remainder(old, start[:2])
    new = plan_nearest(start, EX1[1], rest.length, 1.0, reference=old)
    assert_valid(new, start, EX1[1], rest.length, 1.0)
    assert hausdorff_distance(new, rest) <= 1e-9
    assert abs(new.length - rest.length) <= 1e-9


def test_start_on_the_first_arc_keeps_family_and_k():
    """The remainder from a point on the first arc is the same member: same family, same k."""
    old = plan(*EX1, 11.152)
    start = point_on(old, 0.5 * old.segments[0].length)
    rest = remainder(old, start[:2])
    for change in (0.0, 1e-3, -1e-3, 1e-2):
        new = plan_nearest(start, EX1[1], rest.length * (1 + change), 1.0, reference=old)
        assert family_of(new) == family_of(old)
        assert_valid(new, start, EX1[1], rest.length * (1 + change), 1.0)
        if change == 0.0:
            assert new.k == old.k


REPLANS = reachable_cases(30, seed=23, modes=("interior", "long"))


@pytest.mark.parametrize("case", REPLANS, ids=[f"replan{i}" for i in range(len(REPLANS))])
def test_random_replans_keep_the_family_whenever_it_reaches(case):
    rng = np.random.default_rng(abs(hash(case.u)) % 2**32)
    old = plan(case.start, case.goal, case.length, case.r_min)
    start = point_on(old, rng.uniform(0.0, old.length))
    rest = remainder(old, start[:2])
    same = plan_nearest(start, case.goal, rest.length, case.r_min, reference=old)
    scale = max(1.0, math.dist(start[:2], case.goal[:2]), rest.length, case.r_min)
    assert hausdorff_distance(same, rest) <= 1e-9 * scale
    d_length = rest.length * rng.uniform(-0.01, 0.01)
    try:
        new = plan_nearest(start, case.goal, rest.length + d_length, case.r_min, reference=old)
    except UnreachableLengthError:
        return  # a shorter length below the new pair's shortest path
    assert_valid(new, start, case.goal, rest.length + d_length, case.r_min)
    if family_of(old) is not None and family_reaches(start, case.goal, rest.length + d_length, case.r_min, old):
        assert family_of(new) == family_of(old)
    else:  # the candidate nearest to the remainder
        candidates = plan_all(start, case.goal, rest.length + d_length, case.r_min)
        nearest = min(hausdorff_distance(p, rest) for p in candidates)
        assert family_of(new) == family_of(old) or hausdorff_distance(new, rest) <= nearest + 1e-12


def test_family_gone_takes_the_nearest_candidate():
    """From a point on the middle arc of Example 1's path, 1 % shorter: the family (L, R, right branch) has no
    member of that length any more; the replan is the plan_all candidate nearest to the remainder."""
    old = plan(*EX1, 11.152)
    start = point_on(old, old.segments[0].length + 0.3 * old.segments[1].length)
    rest = remainder(old, start[:2])
    length = rest.length * 0.99
    assert not family_reaches(start, EX1[1], length, 1.0, old)
    new = plan_nearest(start, EX1[1], length, 1.0, reference=old)
    assert_valid(new, start, EX1[1], length, 1.0)
    distances = [hausdorff_distance(p, rest) for p in plan_all(start, EX1[1], length, 1.0)]
    assert hausdorff_distance(new, rest) == min(distances)
    assert family_of(new) != family_of(old)


def test_reference_must_be_a_path():
    with pytest.raises(InvalidInputError, match="reference"):
        plan_nearest(*EX1, 11.152, 1.0, reference=None)
    with pytest.raises(InvalidInputError, match="reference"):
        plan_nearest(*EX1, 11.152, 1.0, reference=(1, 2, 3))
    old = plan(*EX1, 11.152)
    with pytest.raises(UnreachableLengthError):
        plan_nearest(*EX1, 5.0, 1.0, reference=old)
    with pytest.raises(InvalidInputError, match="length"):
        plan_nearest(*EX1, -1.0, 1.0, reference=old)


def test_a_dubins_reference_gets_the_nearest_candidate():
    """A Dubins path carries no k (no family): the replan is the candidate nearest to its remainder."""
    old = reachable_lengths(*EX1, 1.0).shortest.to_trajectory()
    assert family_of(old) is None
    start = point_on(old, 0.5)
    rest = remainder(old, start[:2])
    new = plan_nearest(start, EX1[1], rest.length * 1.01, 1.0, reference=old)
    assert_valid(new, start, EX1[1], rest.length * 1.01, 1.0)
    assert hausdorff_distance(new, rest) == min(hausdorff_distance(p, rest)
                                                for p in plan_all(start, EX1[1], rest.length * 1.01, 1.0))


def test_plan_offers_the_replanning_objectives() -> None:
    """``plan(..., objective="continuous" | "nearest", reference=...)`` is the core's replanning entry point:
    the same paths as plan_continuous / plan_nearest; plan_all refuses them by name."""
    start, goal, length = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0), 9.5
    continuous = plan(start, goal, length, 1.0, objective="continuous")
    assert continuous == plan_continuous(start, goal, length, 1.0)
    assert_valid_path(continuous, start, goal, length, 1.0)
    nearest = plan(start, goal, length + 0.01, 1.0, objective="nearest", reference=continuous)
    assert nearest == plan_nearest(start, goal, length + 0.01, 1.0, reference=continuous)
    assert_valid_path(nearest, start, goal, length + 0.01, 1.0)
    with pytest.raises(InvalidInputError, match="reference"):
        plan(start, goal, length, 1.0, objective="nearest")
    with pytest.raises(InvalidInputError, match="objective of plan only"):
        plan_all(start, goal, length, 1.0, objective="continuous")
