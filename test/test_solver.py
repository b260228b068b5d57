"""The elongation solver: every reachable length gets a valid path, nothing else does."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from validator import assert_valid_path, check_path, path_differences

from ccc_planner import InvalidInputError, UnreachableLengthError, plan, plan_all, reachable_lengths
from ccc_planner.batch import plan_batch
from ccc_planner.candidates import family_paths

EX1_A, ORIGIN = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0)
EX2_A = (-30.0, 10.0, 0.714)


def planned(start, goal, length, r_min=1.0, objective="paper"):
    """Plan and validate independently."""
    path = plan(start, goal, length, r_min, objective)
    assert_valid_path(path, start, goal, length, r_min)
    return path


class TestPaperExample1:
    """A = (-3, 1, pi/4), B = origin, r_min = 1: RSL, l_m = 3.4837, class O^c."""

    def test_reachable_set_is_exact_not_the_coarse_print(self):
        reach = reachable_lengths(EX1_A, ORIGIN, 1.0)
        assert reach.shortest.word == "RSL"
        assert reach.l_m == pytest.approx(3.4837, abs=5e-5)
        assert reach.reachability_class == "Oc"
        # the paper prints l1 = 4.144 and l2 = 6.856 from a sweep: off in the third decimal
        assert reach.l1 == pytest.approx(4.146581430822, abs=1e-9)
        assert reach.l2 == pytest.approx(6.848992856743, abs=1e-9)
        assert abs(reach.l1 - 4.144) > 2e-3 and abs(reach.l2 - 6.856) > 5e-3

    @pytest.mark.parametrize("length", [3.60, 4.05, 7.00, 11.15, 12.45, 14.90])
    def test_every_tabled_length(self, length):
        path = planned(EX1_A, ORIGIN, length)
        assert len(path.changeover_points) <= 2

    def test_ends_of_the_reachable_intervals_exactly(self):
        reach = reachable_lengths(EX1_A, ORIGIN, 1.0)
        for length in (reach.l_m, reach.l_m * (1 + 1e-12), reach.l1, reach.l2, reach.l2 * (1 + 1e-12)):
            planned(EX1_A, ORIGIN, length)
        assert planned(EX1_A, ORIGIN, reach.l_m).word == "RSL"

    def test_gap_is_refused_with_the_reachable_intervals(self):
        reach = reachable_lengths(EX1_A, ORIGIN, 1.0)
        with pytest.raises(UnreachableLengthError) as err:
            plan(EX1_A, ORIGIN, 5.0)
        assert err.value.reachable == reach.intervals
        assert err.value.nearest_below == pytest.approx(reach.l1)
        assert err.value.nearest_above == pytest.approx(reach.l2)
        assert "5 m" in str(err.value) and "4.14658" in str(err.value) and "6.84899" in str(err.value)
        with pytest.raises(UnreachableLengthError):
            plan(EX1_A, ORIGIN, reach.l1 + 1e-6)
        with pytest.raises(UnreachableLengthError) as below:
            plan(EX1_A, ORIGIN, 3.0)
        assert below.value.nearest_below is None and below.value.nearest_above == pytest.approx(reach.l_m)


class TestPaperExample2:
    """A = (-30, 10, 0.714), B = origin, r_min = 1: RSL, l_m = 31.809, class O3."""

    def test_reachable_set(self):
        reach = reachable_lengths(EX2_A, ORIGIN, 1.0)
        assert reach.shortest.word == "RSL" and reach.l_m == pytest.approx(31.809, abs=5e-4)
        assert "O3" in reach.sets and reach.intervals == ((reach.l_m, math.inf),)

    @pytest.mark.parametrize(("r1", "r3", "k"), [(-2.5, 1.5, 0.805), (-5.5, -3.58, 0.167), (-1.0, -1.01, 3.328),
                                                 (13.79, 10.01, -0.242), (1.94, 12.01, 2.029)])
    def test_the_length_44_5_family_for_the_tabled_terminal_radii(self, r1, r3, k):
        """The paper's Table: for these (r1, r3) a path of 44.5 m exists at the printed k."""
        paths = family_paths(EX2_A, ORIGIN, 44.5, 1.0, [r1], [r3])
        assert paths
        for path in paths:
            assert_valid_path(path, EX2_A, ORIGIN, 44.5, 1.0)
        assert min(abs(p.k - k) for p in paths) < 5e-3

    def test_plan_and_smoothest(self):
        paper = planned(EX2_A, ORIGIN, 44.5)
        smooth = planned(EX2_A, ORIGIN, 44.5, objective="smoothest")
        assert smooth.min_abs_radius >= paper.min_abs_radius
        assert smooth.min_abs_radius > 3.0


poses = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-4 * math.pi, 4 * math.pi))


@settings(max_examples=250, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(poses, poses, st.floats(0.2, 4.0), st.floats(0.0, 1.0), st.sampled_from(["near_lm", "spread", "gap_ends"]))
def test_any_length_gives_a_valid_path_or_unreachable_exactly_outside_the_set(start, goal, r_min, u, where):
    reach = reachable_lengths(start, goal, r_min)
    if where == "near_lm":
        length = reach.l_m + u * 1e-3 * r_min
    elif where == "spread":
        length = reach.l_m * (1 + 3 * u) + 20 * u * r_min
    else:
        base = reach.l1 if reach.l1 is not None and u < 0.5 else (reach.l2 or reach.l_m)
        length = max(0.0, base + (u - 0.5) * 1e-6)
    try:
        path = plan(start, goal, length, r_min)
    except UnreachableLengthError as error:
        assert not reach.contains(length), f"refused a reachable length {length}: {error}"
        return
    assert reach.contains(length)
    assert_valid_path(path, start, goal, length, r_min)


@pytest.mark.parametrize("case", ["coincident", "on_start_circle_left", "on_start_circle_right", "straight_ahead",
                                  "heading_plus_4pi", "tiny_r_min", "huge_r_min"])
def test_degenerate_configurations(case):
    a = (1.5, -2.0, 0.7)
    r = 1.0
    if case == "coincident":
        b = a
    elif case.startswith("on_start_circle"):
        s = 1 if case.endswith("left") else -1
        cx, cy = a[0] - s * r * math.sin(a[2]), a[1] + s * r * math.cos(a[2])
        th = a[2] + s * 2.0
        b = (cx + s * r * math.sin(th), cy - s * r * math.cos(th), th)
    elif case == "straight_ahead":
        b = (a[0] + 3 * math.cos(a[2]), a[1] + 3 * math.sin(a[2]), a[2])
    elif case == "heading_plus_4pi":
        b = (4.0, 1.0, -0.3 + 4 * math.pi)
    else:
        b = (4.0, 1.0, -0.3)
        r = 1e-3 if case == "tiny_r_min" else 1e3
    reach = reachable_lengths(a, b, r)
    lengths = [reach.l_m, reach.l_m + 0.1 * r, reach.l_m + 10 * r, 1e4 * r]
    if reach.l1 is not None:
        lengths += [reach.l1, reach.l2]
    for length in lengths:
        if reach.contains(length):
            path = planned(a, b, length, r)
            if case.startswith("on_start_circle") and length == reach.l_m:
                assert path.word in ("L", "R")  # a single arc, not a needless loop
            if case == "straight_ahead" and length == reach.l_m:
                assert path.word == "S"
        else:
            with pytest.raises(UnreachableLengthError):
                plan(a, b, length, r)


def test_coincident_poses():
    a = (2.0, 3.0, -1.0)
    assert planned(a, a, 0.0).segments == ()
    loop = planned(a, a, 2 * math.pi)
    assert loop.word in ("L", "R") and loop.segments[0].angle == pytest.approx(2 * math.pi)
    planned(a, a, 50.0)
    with pytest.raises(UnreachableLengthError) as err:
        plan(a, a, 3.0)
    assert err.value.reachable == ((0.0, 0.0), (2 * math.pi, math.inf))


def test_huge_lengths():
    for length in (1e3, 1e4, 1e5):
        planned(EX1_A, ORIGIN, length)


@pytest.mark.parametrize(("args", "name"), [
    (((math.nan, 0, 0), ORIGIN, 5.0, 1.0), "start"),
    ((EX1_A, (0, math.inf, 0), 5.0, 1.0), "goal"),
    ((EX1_A, ORIGIN, -1.0, 1.0), "length"),
    ((EX1_A, ORIGIN, math.nan, 1.0), "length"),
    ((EX1_A, ORIGIN, math.inf, 1.0), "length"),
    ((EX1_A, ORIGIN, 5.0, 0.0), "r_min"),
    ((EX1_A, ORIGIN, 5.0, -2.0), "r_min"),
    ((EX1_A, ORIGIN, 5.0, math.nan), "r_min"),
    (((1, 2), ORIGIN, 5.0, 1.0), "start"),
    ((EX1_A, ORIGIN, "five", 1.0), "length"),
])
def test_invalid_input_names_the_value(args, name):
    with pytest.raises(InvalidInputError) as err:
        plan(*args)
    assert err.value.name == name
    assert name in str(err.value)


def test_unknown_objective_is_refused():
    with pytest.raises(InvalidInputError, match="objective"):
        plan(EX1_A, ORIGIN, 7.0, 1.0, objective="fastest")


def test_plan_all_gives_distinct_valid_candidates_paper_first():
    paths = plan_all(EX1_A, ORIGIN, 12.45, 1.0)
    assert len(paths) >= 3
    signatures = {(p.word, tuple(round(s.length, 6) for s in p.segments)) for p in paths}
    assert len(signatures) == len(paths)
    for p in paths:
        assert_valid_path(p, EX1_A, ORIGIN, 12.45, 1.0)
        assert abs(abs(p.r1) - 1.0) < 1e-12 and abs(abs(p.r3) - 1.0) < 1e-12
    assert not path_differences(plan(EX1_A, ORIGIN, 12.45, 1.0), paths[0])  # plan searches on floats first


def test_smoothest_maximises_the_smallest_radius():
    for length in (7.0, 11.15, 14.9):
        paper = planned(EX1_A, ORIGIN, length)
        smooth = planned(EX1_A, ORIGIN, length, objective="smoothest")
        assert smooth.min_abs_radius >= paper.min_abs_radius - 1e-12
        for other in plan_all(EX1_A, ORIGIN, length, 1.0, objective="smoothest")[:10]:
            assert smooth.min_abs_radius >= other.min_abs_radius - 1e-9


def _random_request(rng: np.random.Generator, at_l_m: bool = False) -> dict:
    """A random request in a 20 m box, r_min in [0.5, 3], length l_m or up to 15 m above it."""
    a = [*rng.uniform(-10, 10, 2), rng.uniform(-math.pi, math.pi)]
    b = [*rng.uniform(-10, 10, 2), rng.uniform(-math.pi, math.pi)]
    r = float(rng.uniform(0.5, 3))
    length = reachable_lengths(a, b, r).l_m + (0.0 if at_l_m else float(rng.uniform(0, 15)))
    return {"start": a, "goal": b, "length": length, "r_min": r}


def test_batch_gives_the_same_paths_as_plan():
    rng = np.random.default_rng(11)
    requests = [_random_request(rng) for _ in range(60)]
    requests += [{"start": [0, 0, math.nan], "goal": [1, 1, 1], "length": 3.0}, {"goal": [1, 1, 1]},
                 {"start": list(EX1_A), "goal": list(ORIGIN), "length": 5.0}]
    results = plan_batch(requests)
    assert isinstance(results[-3], InvalidInputError) and isinstance(results[-2], InvalidInputError)
    assert isinstance(results[-1], UnreachableLengthError)
    for request, result in zip(requests[:-3], results[:-3]):
        args = (request["start"], request["goal"], request["length"], request["r_min"])
        try:
            single = plan(*args)
        except UnreachableLengthError:
            assert isinstance(result, UnreachableLengthError)
            continue
        assert not check_path(result, *args)
        assert not path_differences(result, single)


def test_batch_in_chunks_gives_the_same_paths_as_plan(monkeypatch):
    """plan_batch solves its queries in chunks: chunk boundaries (and a bad request inside a chunk) change nothing."""
    from ccc_planner import batch

    rng = np.random.default_rng(12)
    requests = [_random_request(rng, at_l_m=i % 4 == 0) for i in range(23)]
    requests.insert(7, {"start": list(EX1_A), "goal": list(ORIGIN), "length": 5.0})  # unreachable: in the gap
    monkeypatch.setattr(batch, "CHUNK", 4)
    results = plan_batch(requests)
    assert isinstance(results[7], UnreachableLengthError)
    for request, result in zip(requests, results):
        if request["length"] == 5.0:
            continue
        single = plan(request["start"], request["goal"], request["length"], request["r_min"])
        assert not path_differences(result, single)


@pytest.mark.parametrize("above", [1e-9, 1e-6, 1e-4, 6e-4, 1e-3])
def test_lengths_just_above_l2_with_the_goal_on_the_start_circle(above: float):
    """Goal on the start's turning circle (l1 = l_m, l2 = l_m + 2 pi r_min): the +-r_min families are
    degenerate just above l2 and the varied-radius grid missed these lengths (found by the plan/plan_batch
    agreement test); a loop of radius (L - l_m) / 2 pi at an end serves them."""
    a, b, r = (-6.073933334981113, -1.3689936294010452, 1.7209275751472215), (
        -6.310747706329514, -1.0152193626862072, 2.600441840669634), 0.5
    reach = reachable_lengths(a, b, r)
    assert reach.reachability_class == "Oc" and math.isclose(reach.l2, reach.l_m + 2 * math.pi * r)
    length = reach.l2 + above
    for path in (plan(a, b, length, r), plan_batch([{"start": a, "goal": b, "length": length, "r_min": r}])[0]):
        assert_valid_path(path, a, b, length, r)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(a=poses, b=poses, r=st.floats(0.3, 3.0), extra=st.floats(0.0, 30.0))
def test_smoothest_radius_is_the_largest_that_reaches_the_length(a, b, r, extra):
    """``largest_radius`` is where the length leaves the reachable sets: reachable at rho, not a little above;
    the smoothest path's smallest radius is rho, and no candidate of ``plan_all`` has a larger one."""
    from ccc_planner.geometry import Pose
    from ccc_planner.smoothest import LARGEST_RADIUS_FACTOR, largest_radius
    from ccc_planner.tolerances import problem_scale

    length = reachable_lengths(a, b, r).nearest_above(reachable_lengths(a, b, r).l_m + extra)
    rho = largest_radius(Pose(*a), Pose(*b), length, r)
    assert rho is not None and rho >= r
    assert reachable_lengths(a, b, rho).contains(length)
    if 2 * rho <= LARGEST_RADIUS_FACTOR * problem_scale(a, b, length, r):  # else: reachable with any radius
        assert not reachable_lengths(a, b, rho * (1 + 1e-6)).contains(length, tol=0.0)
    smooth = plan(a, b, length, r, objective="smoothest")
    assert_valid_path(smooth, a, b, length, r)
    assert smooth.min_abs_radius >= rho * (1 - 1e-9) and smooth.r_min == r
    for other in plan_all(a, b, length, r, objective="smoothest")[:5]:
        assert smooth.min_abs_radius >= other.min_abs_radius - 1e-9


def test_smoothest_examples_of_the_paper():
    """Example 1 (L = 11.152) and Example 2 (L = 44.5): the smallest radius is the largest possible (the grid
    search of r1, r3 that this replaced found 1.2396 and 8.9586 m)."""
    for a, length, rho in ((EX1_A, 11.152, 1.3292587), (EX2_A, 44.5, 9.4793033)):
        smooth = planned(a, ORIGIN, length, objective="smoothest")
        assert math.isclose(smooth.min_abs_radius, rho, rel_tol=1e-6)
