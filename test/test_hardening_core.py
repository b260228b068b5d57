"""Hardening of the planning core (issue 14, items 1-4): the supported input range, strict number types, huge
headings, poses 1e-9 r_min apart, length precision 1e-12 and no near-duplicate samples.

Every test here failed before its fix (the fix named in its docstring); every returned path is checked by
``test/validator.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import canonical_pose, reachable_cases
from validator import assert_valid_path

from ccc_planner import InvalidInputError, plan, plan_all, reachable_lengths
from ccc_planner.batch import plan_batch
from ccc_planner.reachability import reachable_intervals
from ccc_planner.sampling import sample_trajectory

EX1_A, ORIGIN = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0)
#: The six lengths of the paper's Example 1 table (m), and the 4.05 m of the issue.
EX1_LENGTHS = (3.60, 4.05, 7.00, 11.15, 12.45, 14.90)
HUGE_INT = 10**400


def scale_of(start, goal, length, r_min) -> float:
    """max(1, |AB|, length, r_min) (metres), as the validator's tolerance."""
    return max(1.0, math.dist(start[:2], goal[:2]), length, r_min)


def _request(start=EX1_A, goal=ORIGIN, length=7.0, r_min=1.0) -> dict:
    return {"start": start, "goal": goal, "length": length, "r_min": r_min}


# --------------------------------------------------------------------------- item 1: huge lengths


@pytest.mark.parametrize("length", [1e156, 7e154, 1e20, 1e12 * (1 + 1e-9)])
def test_length_beyond_the_supported_range_is_refused(length: float) -> None:
    """Before: plan returned a one-arc path ending at the start (1e156; overflow in b_bar) or a path of a meaningless
    length; now an InvalidInputError naming the length and the largest supported length, 1e12 r_min."""
    for call in (plan, plan_all):
        with pytest.raises(InvalidInputError, match=r"length = .*largest supported length is 1e\+12 x r_min = 1e\+12"):
            call(EX1_A, ORIGIN, length, 1.0)
    bad, good = plan_batch([_request(length=length), _request()])
    assert isinstance(bad, InvalidInputError) and bad.name == "length"
    assert_valid_path(good, EX1_A, ORIGIN, 7.0, 1.0)


@pytest.mark.parametrize("r_min", [1.0, 0.25, 40.0])
def test_largest_supported_length_is_planned_precisely(r_min: float) -> None:
    """The largest supported length, 1e12 r_min, gets a valid path within 1e-12 (relative) of the length
    (before: 3.3e-12 off at r_min 1)."""
    length = 1e12 * r_min
    for path in (plan(EX1_A, ORIGIN, length, r_min), plan_batch([_request(length=length, r_min=r_min)])[0]):
        assert_valid_path(path, EX1_A, ORIGIN, length, r_min)
        assert abs(path.length - length) <= 1e-12 * length


# --------------------------------------------------------------------------- item 2: ints beyond the float range


@pytest.mark.parametrize("field", ["start.x", "start.y", "start.theta", "goal.x", "goal.theta", "length", "r_min"])
@pytest.mark.parametrize("sign", [1, -1])
def test_integer_beyond_the_float_range_is_invalid_input(field: str, sign: int) -> None:
    """A 400-digit int anywhere: before, a raw OverflowError from plan, plan_all, reachable_lengths and plan_batch
    (the whole batch); now InvalidInputError naming the field, and in a batch only that request fails."""
    values = _request()
    values["start"], values["goal"] = list(EX1_A), list(ORIGIN)
    if "." in field:
        name, attr = field.split(".")
        values[name][("x", "y", "theta").index(attr)] = sign * HUGE_INT
    else:
        values[field] = sign * HUGE_INT
    args = (values["start"], values["goal"], values["length"], values["r_min"])
    for call in (plan, plan_all):
        with pytest.raises(InvalidInputError, match="float range") as info:
            call(*args)
        assert info.value.name == field and len(str(info.value)) < 200
    if field != "length":
        with pytest.raises(InvalidInputError, match="float range"):
            reachable_lengths(values["start"], values["goal"], values["r_min"])
    bad, good = plan_batch([values, _request()])
    assert isinstance(bad, InvalidInputError) and bad.name == field
    assert_valid_path(good, EX1_A, ORIGIN, 7.0, 1.0)


def test_integers_within_the_float_range_are_numbers() -> None:
    """Python and numpy ints and numpy floats stay accepted (and give the float inputs' path)."""
    reference = plan((-3.0, 1.0, 0.0), (0.0, 0.0, 0.0), 12.0, 1.0)
    for start, length, r_min in (((-3, 1, 0), 12, 1), ((np.int64(-3), np.int32(1), np.float32(0)), np.int16(12),
                                                        np.float64(1.0))):
        path = plan(start, (0, 0, 0), length, r_min)
        assert_valid_path(path, (-3.0, 1.0, 0.0), ORIGIN, 12.0, 1.0)
        assert path.to_dict() == reference.to_dict()


# --------------------------------------------------------------------------- item 3: types and ranges


@pytest.mark.parametrize("value", ["20", "000", b"20", True, False, np.bool_(True)])
@pytest.mark.parametrize("field", ["start.x", "goal.theta", "length", "r_min"])
def test_text_and_booleans_are_not_numbers(field: str, value: object) -> None:
    """Before: "20" planned as 20, "000" as 0, True as 1; now InvalidInputError naming the field, from plan,
    reachable_lengths, plan_batch (that request only) and the vectorised reachable_intervals."""
    values = _request(length=12.0)
    values["start"], values["goal"] = list(EX1_A), list(ORIGIN)
    if "." in field:
        name, attr = field.split(".")
        values[name][("x", "y", "theta").index(attr)] = value
    else:
        values[field] = value
    with pytest.raises(InvalidInputError) as info:
        plan(values["start"], values["goal"], values["length"], values["r_min"])
    assert info.value.name == field
    if field != "length":
        with pytest.raises(InvalidInputError):
            reachable_lengths(values["start"], values["goal"], values["r_min"])
        with pytest.raises(InvalidInputError):
            reachable_intervals([values["start"]], [values["goal"]], values["r_min"])
    bad, good = plan_batch([values, _request()])
    assert isinstance(bad, InvalidInputError) and bad.name == field
    assert_valid_path(good, EX1_A, ORIGIN, 7.0, 1.0)


@pytest.mark.parametrize("pose", ["123", b"123"])
def test_a_pose_of_text_is_refused(pose: object) -> None:
    """Before: the string "123" unpacked into the pose (1, 2, 3)."""
    with pytest.raises(InvalidInputError) as info:
        plan(pose, ORIGIN, 12.0)
    assert info.value.name == "start"


@pytest.mark.parametrize("r_min", [1e-300, 5e-324, 1e-101, 1e101, 1e300])
def test_r_min_outside_the_supported_range_is_refused(r_min: float) -> None:
    """Before: a traceback (OverflowError in scalar._round_key) for r_min 1e-300; now InvalidInputError naming
    r_min and the supported range, from plan, plan_batch and reachable_lengths."""
    start, goal = (0.0, 0.0, 0.0), (5.0 * r_min, 2.0 * r_min, 1.0)  # proportional: only r_min is out of range
    with pytest.raises(InvalidInputError, match=r"r_min = .*\[1e-100, 1e\+100\] m"):
        plan(start, goal, 20.0 * r_min, r_min)
    with pytest.raises(InvalidInputError, match="r_min"):
        reachable_lengths(start, goal, r_min)
    with pytest.raises(InvalidInputError, match="r_min"):
        reachable_intervals([ORIGIN, start], [(5.0, 2.0, 1.0), goal], [1.0, r_min])
    (bad,) = plan_batch([_request(start, goal, 20.0 * r_min, r_min)])
    assert isinstance(bad, InvalidInputError) and bad.name == "r_min"


@pytest.mark.parametrize("r_min", [1e-100, 1e-9, 1e9, 1e100])
def test_r_min_at_the_ends_of_the_range_plans(r_min: float) -> None:
    """Proportional problems at the ends of the supported r_min range get valid paths."""
    start, goal = (0.0, 0.0, 0.0), (5.0 * r_min, 2.0 * r_min, 1.0)
    length = reachable_lengths(start, goal, r_min).l_m + 3.0 * r_min
    assert_valid_path(plan(start, goal, length, r_min), start, goal, length, r_min)


def test_distance_beyond_the_supported_range_is_refused() -> None:
    """A goal 1e13 r_min away: InvalidInputError naming the goal and the largest distance (before: planned and
    its set computed); plan refuses its (necessarily as long) length first."""
    with pytest.raises(InvalidInputError, match=r"goal = .*largest supported distance is 1e\+12 x r_min"):
        reachable_lengths(ORIGIN, (1e13, 0.0, 0.0), 1.0)
    with pytest.raises(InvalidInputError, match="largest supported distance"):
        reachable_intervals([ORIGIN, ORIGIN], [(5.0, 2.0, 1.0), (1e13, 0.0, 0.0)], 1.0)
    with pytest.raises(InvalidInputError, match="largest supported length"):
        plan(ORIGIN, (1e13, 0.0, 0.0), 2e13, 1.0)


@pytest.mark.parametrize("offset", [1e9, -3e9])
def test_coordinates_far_from_the_origin_are_refused(offset: float) -> None:
    """Poses 1e9 m from the origin, 20 m apart: their round-off (1e-7 m) exceeds the path tolerance, so the
    planner raised PlanningFailure or returned paths the validator rejects; now InvalidInputError naming the pose."""
    start, goal = (offset, offset, 0.3), (offset + 12.0, offset - 16.0, 2.0)
    with pytest.raises(InvalidInputError, match=r"start = .*coordinate beyond"):
        plan(start, goal, 40.0, 1.0)


def test_coordinates_of_a_map_frame_plan() -> None:
    """UTM-sized coordinates (5e5, 5e6 m) with a 20 m problem are within the supported range and plan validly."""
    start, goal = (5e5 + 0.25, 5e6 - 0.5, 0.3), (5e5 + 12.0, 5e6 - 16.0, 2.0)
    length = reachable_lengths(start, goal, 1.0).l_m + 2.5
    assert_valid_path(plan(start, goal, length, 1.0), start, goal, length, 1.0)


@pytest.mark.parametrize("heading", [2e6, -2e6, 1e7, 3.3e9, -1e15, 1e300])
def test_huge_headings_are_reduced_exactly(heading: float) -> None:
    """Before: PlanningFailure for most requests with |theta| >= 2e6 rad (differences of headings lost their
    precision); now as_pose reduces them exactly modulo 2 pi and plan and plan_batch give valid paths (checked with
    the same headings in [-pi, pi]; up to 1e7 rad also with the headings as given)."""
    start, goal = (-3.0, 1.0, heading), (4.0, 2.0, -0.5 * heading)
    reach = reachable_lengths(start, goal, 1.0)
    for length in (reach.l_m, reach.l_m + 1.0, reach.l_m + 9.0):
        for path in (plan(start, goal, length, 1.0), plan_batch([_request(start, goal, length)])[0]):
            assert_valid_path(path, canonical_pose(start), canonical_pose(goal), length, 1.0)
            if abs(heading) <= 1e7:
                assert_valid_path(path, start, goal, length, 1.0)


def test_heading_reduction_is_exact() -> None:
    """The reduced heading is the float nearest to theta - 2 pi n: libm's sin and cos (exact reduction) agree."""
    from ccc_planner.geometry import reduced_heading

    for theta in (1e4 + 0.5, 2e6, -7.77e12, 1e22, 2.0**1000, -1.7e308):
        r = reduced_heading(theta)
        assert -math.pi <= r <= math.pi
        assert abs(math.sin(r) - math.sin(theta)) <= 4e-16 and abs(math.cos(r) - math.cos(theta)) <= 4e-16
    assert reduced_heading(3.0) == 3.0 and reduced_heading(-9999.0) == -9999.0  # small headings unchanged


@pytest.mark.parametrize(("start", "goal", "length", "r_min"), [
    # 1.8e-9 m apart, heading 3.2e-9 rad: l_m is a near-full LSL loop; L = l_m + 1.4e-9 (bench/fuzz-like probe)
    ((-8.733396013134815, -0.8373476678532876, 0.5287386341582124),
     (-8.733396011429253, -0.837347667217281, 0.5287386309596707), 3.575754185187376, 0.5690989533501418),
])
def test_poses_1e9_apart_just_above_l_m(start, goal, length, r_min) -> None:
    """Before: PlanningFailure (the +-r_min families are ill-conditioned, d(o1, o3) ~ 1e-9 m); now the last
    resort includes the one-radius path of the largest radius (the Dubins path at rho >= r_min)."""
    assert reachable_lengths(start, goal, r_min).contains(length)
    for path in (plan(start, goal, length, r_min), plan_batch([_request(start, goal, length, r_min)])[0]):
        assert_valid_path(path, start, goal, length, r_min)


# --------------------------------------------------------------------------- item 4: length precision


def test_example1_lengths_are_precise_to_1e12() -> None:
    """Before: Example 1 at 4.05 m gave 4.050000000244133 (6e-11 relative); now every Example 1 length comes back
    within 1e-12 (relative to the problem's scale), from plan and from plan_batch."""
    batch = plan_batch([_request(length=length) for length in EX1_LENGTHS])
    for length, batched in zip(EX1_LENGTHS, batch):
        for path in (plan(EX1_A, ORIGIN, length), batched):
            assert_valid_path(path, EX1_A, ORIGIN, length, 1.0)
            assert abs(path.length - length) <= 1e-12 * scale_of(EX1_A, ORIGIN, length, 1.0), (length, path.length)


def test_random_lengths_are_precise_to_1e12() -> None:
    """240 random reachable cases (at and just beside l_m, l1, l2, interior, long): plan and plan_batch lengths
    within 1e-12 of the scale (before: up to 1e-10; 38 % above 1e-12)."""
    cases = reachable_cases(240, seed=5)
    batch = plan_batch([_request(c.start, c.goal, c.length, c.r_min) for c in cases])
    for case, batched in zip(cases, batch):
        tol = 1e-12 * scale_of(case.start, case.goal, case.length, case.r_min)
        for path in (plan(case.start, case.goal, case.length, case.r_min), batched):
            assert_valid_path(path, case.start, case.goal, case.length, case.r_min)
            assert abs(path.length - case.length) <= tol, (case.call_repr(), path.length - case.length)


def test_smoothest_lengths_are_precise_to_1e12() -> None:
    """The smoothest objective's path (the Dubins path at the largest radius) within 1e-12 of the scale: before,
    the radius search stopped 1e-11 (relative) from the end of the set (21 % of these cases above 1e-12)."""
    for case in reachable_cases(60, seed=9):
        path = plan(case.start, case.goal, case.length, case.r_min, "smoothest")
        assert_valid_path(path, case.start, case.goal, case.length, case.r_min)
        tol = 1e-12 * scale_of(case.start, case.goal, case.length, case.r_min)
        assert abs(path.length - case.length) <= tol, (case.call_repr(), path.length - case.length)


# --------------------------------------------------------------------------- sampling: no near-duplicate poses


@pytest.mark.parametrize("step", [0.05, 0.01, 0.15])
def test_no_sample_within_1e9_of_the_end(step: float) -> None:
    """A path 2.4e-10 m longer than a multiple of the step: before, its last grid pose lay 2.4e-10 m before the
    goal (kept: SNAP * step is smaller); now samples closer than 1e-9 of the scale are merged (the end kept)."""
    length = 4.050000000244133
    path = plan(EX1_A, ORIGIN, length)
    assert_valid_path(path, EX1_A, ORIGIN, length, 1.0)
    samples = sample_trajectory(path, step)
    assert np.diff(samples.s).min() > 1e-9 * scale_of(EX1_A, ORIGIN, length, 1.0)
    assert samples.s[-1] == path.length and (samples.x[-1], samples.y[-1]) == path.goal[:2]
    assert np.diff(samples.s).max() <= step + 1e-9 * scale_of(EX1_A, ORIGIN, length, 1.0)


def test_random_paths_have_no_near_duplicate_samples() -> None:
    """Lengths a hair above multiples of the step, on random reachable cases: consecutive samples more than 1e-9
    of the scale apart, the start first and the goal last, and never more than a step (and the merge gap) apart."""
    for i, case in enumerate(reachable_cases(60, seed=8)):
        step = 0.1 * (1 + i % 7)
        length = (math.ceil(case.length / step) + 1) * step + 10.0 ** (-12 + i % 4)
        if not reachable_lengths(case.start, case.goal, case.r_min).contains(length):
            continue
        path = plan(case.start, case.goal, length, case.r_min)
        assert_valid_path(path, case.start, case.goal, length, case.r_min)
        s = sample_trajectory(path, step).s
        gaps, scale = np.diff(s), scale_of(case.start, case.goal, length, case.r_min)
        assert gaps.min() > 1e-9 * scale, case.call_repr()
        assert s[0] == 0.0 and s[-1] == path.length and gaps.max() <= step + 1e-9 * scale


@pytest.mark.parametrize("objective", ["smoothest", "paper"])
def test_smoothest_last_resort_does_not_recurse(objective: str) -> None:
    """Headings 1e-9 rad apart, L far above l_m: the search at the largest radius fell back to the
    largest-radius search at that same radius, without end (RecursionError in plan and plan_fleet)."""
    start = (8.17141319376998, 1.3227163256394814, -2.5919938515630565)
    goal = (4.068771834479176, -1.1903703423938305, -2.5919938525630566)
    length, r_min = 49.71819131002314, 2.4055805276930036
    path = plan(start, goal, length, r_min=r_min, objective=objective)
    assert_valid_path(path, start, goal, length, r_min)
