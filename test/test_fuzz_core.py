"""Fault and fuzz tests of the planning core (CI-sized; ``bench/fuzz.py`` runs the same generators 10^5 times).

Contract checked by ``cases.check_case`` on every input: a path that passes ``test/validator.py`` exactly when
``reachable_lengths(...).contains(L)``, ``UnreachableLengthError`` exactly when not, ``InvalidInputError`` for
bad input (NaN, inf, r_min <= 0, length < 0, wrong shape or type, text, bools, ints beyond the float range, unknown
objective, a problem outside the supported range: see ``cases.unsupported``); never another exception
(``PlanningFailure`` included), never an invalid path.

Hypothesis runs derandomised (fixed examples, no database) without its shrink phase, so the file's run time is
bounded even while cases fail; a failure prints the exact ``plan(...)`` call.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import (
    BAD_VALUES,
    KINDS,
    N_UNIFORMS,
    PAIR_KINDS,
    Case,
    build_case,
    canonical_pose,
    check_case,
    reachable_cases,
)
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from validator import check_path, geometry_differences

from ccc_planner import plan, reachable_lengths
from ccc_planner.batch import plan_batch
from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.objectives import paper_key as _paper_key
from ccc_planner.reachability import CLASS_NAMES, reachable_intervals

FUZZ = settings(derandomize=True, deadline=None, max_examples=40, phases=[Phase.explicit, Phase.generate],
                database=None)
UNIFORMS = st.lists(st.floats(0.0, 1.0), min_size=N_UNIFORMS, max_size=N_UNIFORMS)


def _assert_ok(case: Case) -> None:
    outcome = check_case(case)
    assert outcome.ok, f"{case.kind}/{case.mode}: {case.call_repr()}\n  " + "\n  ".join(outcome.problems)


# --------------------------------------------------------------------------- hypothesis, one test per kind


@pytest.mark.parametrize("kind", KINDS)
@FUZZ
@given(u=UNIFORMS)
def test_fuzz_paper(kind: str, u: list[float]) -> None:
    """40 derandomised examples per kind (400 in all), objective 'paper'."""
    _assert_ok(build_case(kind, u, "paper"))


@settings(derandomize=True, deadline=None, max_examples=200, phases=[Phase.explicit, Phase.generate], database=None)
@given(kind=st.sampled_from(tuple(PAIR_KINDS)), u=UNIFORMS)
def test_fuzz_smoothest(kind: str, u: list[float]) -> None:
    """The 'smoothest' objective on 200 adversarial examples."""
    _assert_ok(build_case(kind, u, "smoothest"))


def _signature(v, i: int = 0) -> tuple[str, bool]:
    """Class and gap of pair ``i`` of a vectorised answer."""
    return CLASS_NAMES[int(v.class_code[i])], bool(v.has_gap[i])


@settings(derandomize=True, deadline=None, max_examples=400, phases=[Phase.explicit, Phase.generate],
          database=None)
@given(kind=st.sampled_from(tuple(PAIR_KINDS)), u=UNIFORMS)
def test_vectorised_reachability_agrees_with_scalar(kind: str, u: list[float]) -> None:
    """``reachable_intervals`` (vectorised, numpy) and ``reachable_lengths`` (Python floats) give the same set on
    adversarial pairs (goal on the start's circle, straight ahead, centres 4 r_min apart, word endpoints ...).

    The two compute the Dubins pieces with different round-off (numpy's arctan2 is not libm's); where a ``>=``
    of the definitions of O1-O5 is decided by that round-off the class (and a gap of one ulp) may differ, but
    only where the vectorised answer itself changes when the input moves by one ulp."""
    start, goal, r = PAIR_KINDS[kind](list(u))
    scalar = reachable_lengths(start, goal, r)
    vec = reachable_intervals(np.array([start]), np.array([goal]), r)
    tol = 1e-9 * max(1.0, scalar.l_m, r)
    assert abs(vec.l_m[0] - scalar.l_m) <= tol
    if (scalar.reachability_class, scalar.has_gap) == _signature(vec) or (not scalar.has_gap and not vec.has_gap[0]):
        if scalar.has_gap:
            assert abs(vec.l1[0] - scalar.l1) <= tol and abs(vec.l2[0] - scalar.l2) <= tol
        return
    neighbours = [(q["start"], q["goal"]) for q in _one_ulp_neighbours({"start": start, "goal": goal})]
    moved = reachable_intervals(np.array([a for a, _ in neighbours]), np.array([b for _, b in neighbours]), r)
    assert any(_signature(moved, i) != _signature(vec) for i in range(len(neighbours))), (start, goal, r)


# --------------------------------------------------------------------------- deterministic sweeps


@pytest.mark.parametrize("seed", [11, 12])
def test_random_reachable_sweep(seed: int) -> None:
    """150 reachable random cases per seed (lengths at/near l_m, l1, l2, interior, long) all get valid paths."""
    bad = []
    for case in reachable_cases(150, seed=seed):
        outcome = check_case(case)
        if not outcome.ok:
            bad.append(f"{case.mode}: {case.call_repr()}: {outcome.problems[:2]}")
    assert not bad, f"{len(bad)} failures:\n" + "\n".join(bad)


@pytest.mark.parametrize(("field", "value"), BAD_VALUES, ids=[f"{f}={v!r}" for f, v in BAD_VALUES])
def test_bad_input_is_refused(field: str, value: object) -> None:
    """Every bad value of every argument is refused with InvalidInputError (and nothing else)."""
    values: dict[str, object] = {"start": [1.0, 2.0, 0.3], "goal": [5.0, -1.0, 2.0], "length": 12.0, "r_min": 1.0,
                                 "objective": "paper"}
    if "." in field:
        name, attr = field.split(".")
        values[name][("x", "y", "theta").index(attr)] = value  # type: ignore[index]
    else:
        values[field] = value
    with pytest.raises(InvalidInputError):
        plan(values["start"], values["goal"], values["length"], values["r_min"], values["objective"])  # type: ignore[arg-type]
    if field.split(".")[0] in ("start", "goal", "r_min"):
        with pytest.raises(InvalidInputError):
            reachable_lengths(values["start"], values["goal"], values["r_min"])  # type: ignore[arg-type]


@pytest.mark.parametrize("n", [-3, -1, 1, 2, 1000])
def test_heading_offsets_of_two_pi_give_the_same_length_set(n: int) -> None:
    """Headings +- 2 pi n describe the same poses: same reachable set, and a valid path for each."""
    start, goal, r = (0.5, -1.0, 0.7), (6.0, 3.0, -2.2), 1.3
    base = reachable_lengths(start, goal, r)
    shifted_start = (start[0], start[1], start[2] + 2 * math.pi * n)
    shifted_goal = (goal[0], goal[1], goal[2] - 2 * math.pi * n)
    moved = reachable_lengths(shifted_start, shifted_goal, r)
    assert len(moved.intervals) == len(base.intervals)
    for (lo, hi), (blo, bhi) in zip(moved.intervals, base.intervals):
        assert lo == pytest.approx(blo, rel=1e-9) and hi == pytest.approx(bhi, rel=1e-9)
    _assert_ok(Case(shifted_start, shifted_goal, base.l_m + 3.0, r))


@pytest.mark.parametrize("r_min", [1e-3, 1e3])
@pytest.mark.parametrize("length_factor", [1.0, 1.5, 1e3])
def test_extreme_radius(r_min: float, length_factor: float) -> None:
    """Tiny and huge r_min with short and huge lengths: a valid path or the documented error."""
    start, goal = (0.0, 0.0, 0.0), (7.0, 4.0, 2.0)
    reach = reachable_lengths(start, goal, r_min)
    _assert_ok(Case(start, goal, reach.l_m * length_factor, r_min))


def test_coincident_poses_contract() -> None:
    """A = B: length 0 (empty path) and >= 2 pi r_min are reachable, lengths in between are not."""
    start = (3.0, -2.0, 1.0)
    r = 1.5
    _assert_ok(Case(start, start, 0.0, r))
    _assert_ok(Case(start, start, 2 * math.pi * r, r))
    _assert_ok(Case(start, start, 25.0, r))
    with pytest.raises(UnreachableLengthError):
        plan(start, start, 0.5 * 2 * math.pi * r, r)


def test_batch_returns_errors_in_place() -> None:
    """plan_batch puts the documented exception in the slot of a bad request and valid paths elsewhere."""
    from ccc_planner import batch
    good = {"start": (0.0, 0.0, 0.0), "goal": (6.0, 2.0, 1.0), "length": 12.0, "r_min": 1.0, "objective": "paper"}
    requests = [good, {**good, "length": float("nan")}, {**good, "r_min": -1.0}, {**good, "length": 0.1}, good]
    out = batch.plan_batch(requests)
    assert len(out) == len(requests)
    assert isinstance(out[1], InvalidInputError) and isinstance(out[2], InvalidInputError)
    assert isinstance(out[3], UnreachableLengthError)
    for i in (0, 4):
        _assert_ok(Case(good["start"], good["goal"], good["length"], 1.0))
        assert not isinstance(out[i], Exception)


# --------------------------------------------------------------------------- recorded failures
# Regression cases: failures the fuzzers found (bench/fuzz.py seed 20240601 / these tests), since fixed in the
# solver. Keep them: do not delete them or loosen the validator to make them pass.

FUZZ_REGRESSIONS = {
    # near-straight middle arc (k ~ +-pi/2, |r2| ~ 1e3..1e9 m): its angle is inaccurate, |r2| * angle != length
    "near_straight_middle_angle_word_endpoint": Case(
        (-1.8986264561063027, 4.341375356645689, 0.7893310727338136),
        (2.4048343467832387, 10.85189993614121, -2.3522615798528386), 14.865240736260994, 0.7652721059178107),
    "near_straight_middle_angle_straight_ahead": Case(
        (-3.029569838062225, 8.784734186318875, -1.7690209552774139),
        (-3.029570034991261, 8.78473320590113, -1.7690209552774139), 7.49597863093317, 1.193021893269289),
    "near_straight_middle_angle_LL": Case(
        (5.656399165703483, 9.97729849057459, -1.4613511161535457),
        (11.126571310151288, 5.590277177337554, 1.680241538436248), 12.74668370272402, 2.479131381857977),
    # arc of angle ~2 pi - 4e-8 (near-full loop): stored end pose differs from the integrated one by ~1e-8..1e-5 m
    "near_full_loop_end_pose": Case(
        (9.002700242246348, -9.38935856832889, -2.726209648268697),
        (6.507763399966127, -8.528767425280815, -10.504471966737807), 22.701306862315256, 1.9410504532326214),
    "near_full_loop_end_pose_on_start_circle": Case(
        (5.613268619944729, -1.3206051927590523, 2.786829226053707),
        (9.137795015126233, 0.8309413621616031, -1.690693641994185), 28.299282451867207, 2.6298717511031535),
    "near_full_loop_end_pose_1e-5": Case(
        (-4.539453356230318, -7.767762545488395, -2.914201929426471),
        (-2.5023695579511243, -5.30886496815533, -7.89427966088427), 29.653185891709917, 2.632734917935231),
    # PlanningFailure although reachable_lengths(...).contains(L)
    "planning_failure_straight_ahead_2r": Case(
        (2.918199793145142, 8.057516290918201, -3.0760919759464933),
        (1.4462796917880196, 7.960966410100805, -3.0760919759464933), 2.7446607485260155, 0.7375416368356797),
    "planning_failure_on_start_circle": Case(
        (-3.4083903478363053, 0.940502013712361, -2.911138409958204),
        (-4.0955663272182115, 0.6688750296298142, -2.6191851372151325), 16.700452059149868, 2.5399391748429148),
    "planning_failure_near_coincident_huge_length": Case(
        (5.1108692464819105, -6.081250848225334, 1.0283930559612644),
        (5.110869246478891, -6.081250848230015, 1.0283930559612644), 10650.902400576217, 1.0505751885645522),
    "planning_failure_near_coincident_l1": Case(
        (-2.776635740583342, 4.0907630710915655, 0.3933723459306071),
        (-2.7766357419431493, 4.090763070527242, 0.3933723459306071), 9.250451809747574, 0.7361275655609254),
    # found by the 10^5 run of bench/fuzz.py (seed 20240601), still failing at hand-over: PlanningFailure
    "near_coincident_long_fuzz202": Case(
        (-8.244627866733863, -8.934066076634224, -3.0178172150448206),
        (-8.244627866733863, -8.934066076634224, -3.017817215021635), 22.750466950608782, 2.2242107730786866),
    "straight_ahead_1e-15_long_fuzz214": Case(
        (0.13714301860926925, -0.04653588139345466, 1.7066275168744245),
        (0.13714301860913383, -0.04653588139246387, 1.7066275168744245), 25.478023578311813, 0.9821125180602517),
    "straight_ahead_1e-6_interior": Case(
        (0.4896082098566623, 7.073258521550394, -1.7415242229233387),
        (0.4896080399569548, 7.073257536089035, -1.7415242229233387), 6.560916084851944, 1.1536481955743532),
    "on_start_circle_interior": Case(
        (0.19217537991929046, -3.5909347558014715, -1.5663858003033169),
        (-0.07635631307496121, -4.403849967917926, -2.2133002299531332), 9.333113494099567, 1.3467502414877082),
    "on_start_circle_full_loop": Case(
        (4.934697164783177, 7.529969033891755, 2.282060857707113),
        (4.934697164784123, 7.529969033890658, -4.001124449471473), 21.389640717431153, 1.4480335196073937),
    "word_endpoint_near_coincident_interior": Case(
        (-8.005238427299767, -8.305004161065819, 1.1139010756997514),
        (-8.005238426858604, -8.305004160168393, 1.1139010756997514), 12.973575914615008, 2.833047509659142),
    # same position, headings 1.6e-8 / 7e-9 / 9e-9 rad apart: the chord c2 - c1 of the middle arc (~1e-8 m) lost its
    # direction when taken from absolute coordinates, so the loop members failed the consistency check
    "same_position_heading_1e-8_interior": Case(
        (-7.178022711887017, -6.397886083141648, 1.6138103344003927),
        (-7.178022711887017, -6.397886083141648, 1.613810317901377), 14.924827562710863, 1.094629228408373),
    "same_position_heading_7e-9_long": Case(
        (-1.6369170157440438, -3.60252858841021, -1.1601587212807352),
        (-1.6369170157440438, -3.60252858841021, -1.1601587283109338), 23.745392089338267, 1.713616279450859),
    "same_position_heading_9e-9_right": Case(
        (0.4973680985759765, -2.533946839387644, 2.1222690707161695),
        (0.4973680985759765, -2.533946839387644, 2.1222690800596067), 20.30364241518314, 1.53880469887616),
    # seed 777 of the 10^5 run: goal ~3e-8 (relative) off the start circle; a CSC word L + 3e-9 R as long as l_m
    # closed the on-circle gap in l2 (l1 kept it), so L in the gap was "reachable" but had no path: PlanningFailure
    "on_start_circle_csc_closes_gap_fuzz777": Case(
        (-4.292339504754428, -3.270405363894806, -0.3854324411547026),
        (-0.577919544138517, -1.7736323599937902, 1.1515482146943998), 6.693887914871201, 2.8808353771364974),
    # smoothest objective, goal 1.9e-8 m ahead on the start circle, L = 1.8e-8 m (= l_m): PlanningFailure
    "smoothest_tiny_length_on_start_circle": Case(
        (-5.442988592128958, -10.0, -0.6117513183281109),
        (-5.442988576703157, -10.000000010821644, -0.6117513246112962), 1.8092004821647888e-08, 2.9989764072825182,
        "smoothest"),
    # the exact smoothest search: pairs coincident to the set's tolerance (heading 4e-11 apart) held L = 0 for
    # every radius, and the path at the largest radius tried met only that radius's tolerance (4.7e-5 m long)
    "smoothest_zero_length_near_coincident": Case(
        (2.8089393570399657, 2.2811609213161965, 2.013144499546631),
        (2.8089393570399657, 2.2811609213161965, 2.013144499505522), 0.0, 2.1709488815022437, "smoothest"),
    # poses 1.8e-9 m / 3.2e-9 rad apart, l_m a near-full LSL loop, L = l_m + 1.4e-9: PlanningFailure (the +-r_min
    # families are ill-conditioned, d(o1, o3) ~ 1e-9 m; fixed by the one-radius path of the largest radius)
    "close_pair_near_full_loop_l_m_p": Case(
        (-8.733396013134815, -0.8373476678532876, 0.5287386341582124),
        (-8.733396011429253, -0.837347667217281, 0.5287386309596707), 3.575754185187376, 0.5690989533501418),
    # heading 2e6 rad: differences of headings lost 5e-10 rad, so most requests got PlanningFailure
    "heading_2e6": Case((-3.0, 1.0, 2e6), (4.0, 2.0, -1e6), 14.0, 1.0),
    "smoothest_l1_near_coincident": Case(
        (-3.63361945445952, -6.1382713809498, 3.078694782141755),
        (-3.63361945445952, -6.1382713809498, 3.078694782176218), 0.0, 0.6184474655050862, "smoothest"),
}


@pytest.mark.parametrize("name", sorted(FUZZ_REGRESSIONS))
def test_recorded_fuzz_case(name: str) -> None:
    """Cases the fuzzers once found broken (see the comment above FUZZ_REGRESSIONS) stay fixed."""
    _assert_ok(FUZZ_REGRESSIONS[name])


def _one_ulp_neighbours(request: dict) -> list[dict]:
    """The request with the goal's x or the start's heading moved by one ulp either way."""
    out = []
    for key, i in (("goal", 0), ("start", 2)):
        for direction in (math.inf, -math.inf):
            pose = list(request[key])
            pose[i] = math.nextafter(pose[i], direction)
            out.append({**request, key: tuple(pose)})
    return out


@settings(derandomize=True, deadline=None, max_examples=300, phases=[Phase.explicit, Phase.generate],
          database=None)
@given(kind=st.sampled_from(tuple(PAIR_KINDS)), u=UNIFORMS)
def test_plan_and_plan_batch_agree(kind: str, u: list[float]) -> None:
    """``plan`` searches one query on floats, ``plan_batch`` vectorised: on adversarial pairs and lengths
    (l_m, l1, l2, just beside them, huge) both give valid paths, the same curve to 1e-9 or the same error.

    Where the curves differ, the two paths are equally good (the same objective key: a tie, broken by k, where
    one search rejected an ill-conditioned member that the other accepted, e.g. poses 3e-12 m apart), or the
    input is a knife edge: a float decides whether a degenerate member (an empty arc, |r2| = r_min to round-off)
    is found, and ``plan_batch`` itself answers differently when the input moves by one ulp (together about
    13 in 47 000 of these adversarial cases)."""
    case = build_case(kind, u, "paper")
    request = {"start": case.start, "goal": case.goal, "length": case.length, "r_min": case.r_min}
    (batched,) = plan_batch([request])
    try:
        single = plan(case.start, case.goal, case.length, case.r_min)
    except (UnreachableLengthError, InvalidInputError) as error:
        assert type(batched) is type(error), (case.call_repr(), batched)
        return
    assert not isinstance(batched, Exception), (case.call_repr(), batched)
    for path in (single, batched):
        assert not check_path(path, canonical_pose(case.start), canonical_pose(case.goal), case.length, case.r_min), (
            case.call_repr())
    scale = max(1.0, case.length, case.r_min, math.dist(case.start[:2], case.goal[:2]))
    if geometry_differences(single, batched, scale) and _paper_key(single) != _paper_key(batched):
        neighbours = plan_batch(_one_ulp_neighbours(request))
        assert any(geometry_differences(n, batched, scale) for n in neighbours), (
            case.call_repr(), single.word, batched.word)
