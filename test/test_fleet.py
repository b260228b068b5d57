"""Fleet arrival (issue 12): the common time against an independent interval intersection and a brute-force
scan, every path through the validator, refusals that carry F, bad input naming the vehicle and field, the
interval algebra, the separation plan_fleet reports (test_separation.py: its screenings), the vectorised code
path, and the fleet plot."""

from __future__ import annotations

import functools
import io
import json
import math
import pickle

import numpy as np
import pytest
from fleet_cases import (
    EX1_GOAL,
    EX1_START,
    brute_force_earlier,
    check_fleet,
    close,
    oracle_feasible,
    random_fleet,
    same_intervals,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from test_plotting import check_png, png_size
from validator import assert_valid_path

from ccc_planner import batch, time_sets
from ccc_planner import fleet as fleet_module
from ccc_planner.cli import dumps, main, path_result
from ccc_planner.errors import CCCPlannerError, InvalidInputError, UnreachableLengthError
from ccc_planner.fleet import FleetVehicle, InfeasibleArrivalError, feasible_arrival_times, plan_fleet
from ccc_planner.geometry import Pose
from ccc_planner.plotting import plot_fleet

UNSAMPLED = functools.partial(plan_fleet, resolution=None)


def _window_and_desired(rng: np.random.Generator) -> dict:
    """Half plain; else a window (often infeasible), a desired time, or the smoothest objective."""
    mode = rng.random()
    if mode < 0.5:
        return {}
    if mode < 0.65:
        earliest = float(rng.uniform(0.0, 30.0))
        return {"earliest": earliest, "latest": earliest + float(rng.choice([0.0, rng.uniform(0.0, 3.0)]))}
    if mode < 0.9:
        return {"desired": float(rng.uniform(0.0, 40.0))}
    return {"objective": "smoothest"}


@pytest.mark.parametrize("part", range(3))
def test_random_fleets_match_the_oracle(part):
    """3 x 100 seeded fleets of 2-8 vehicles (mixed classes, Oc gaps, equal and coincident poses, offsets,
    speeds, radii): T and F as the independent intersection (1e-9), no earlier grid time at 1e-4 s (every third
    fleet), every path valid with length v (T + d).  bench/fleet_bench.py --acceptance runs 10^4 of 2-20."""
    rng = np.random.default_rng([2026, part])
    failures = []
    for number in range(100):
        fleet = random_fleet(rng, size=int(rng.integers(2, 9)))
        options = _window_and_desired(rng)
        problems = check_fleet(fleet, **options, brute_force=number % 3 == 0, planner=UNSAMPLED)
        if problems:
            failures.append((number, options, problems[:3]))
    assert not failures, failures[:5]


def test_fleets_of_every_pair_kind_match_the_oracle():
    """Fleets of every pair kind (coincident, equal, straight ahead besides random and Oc) agree with the oracle."""
    rng = np.random.default_rng(7)
    kinds = ("random", "random", "oc_gap", "coincident", "equal", "straight_ahead")
    failures = []
    for number in range(60):
        fleet = random_fleet(rng, kinds=kinds)
        problems = check_fleet(fleet, **_window_and_desired(rng), brute_force=number % 4 == 0, planner=UNSAMPLED)
        if problems:
            failures.append((number, problems[:3]))
    assert not failures, failures[:5]


def test_vectorised_sets_agree_with_the_float_sets():
    """F from the vectorised sets equals the pairwise intersection of every vehicle's reachable_lengths (1e-12)."""
    rng = np.random.default_rng(11)
    for fleet in (random_fleet(rng, kinds=("random", "oc_gap", "coincident", "equal")) for _ in range(40)):
        assert same_intervals(feasible_arrival_times(fleet, earliest=-math.inf), oracle_feasible(fleet), 1e-12)


def test_the_sets_are_computed_once_and_the_paths_searched_together(monkeypatch):
    """plan_fleet computes the fleet's reachable sets once (vectorised) and searches every path in one vectorised
    search from them: no plan() per vehicle, no second reachability, no plan_batch without a cluster."""
    calls = {"sets": 0, "search": 0}
    sets, search = fleet_module.intervals_and_pieces_unchecked, batch.choose_paths

    def counted(name, fn):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return fn(*args, **kwargs)
        return wrapper

    monkeypatch.setattr(fleet_module, "intervals_and_pieces_unchecked", counted("sets", sets))
    monkeypatch.setattr(batch, "choose_paths", counted("search", search))  # via batch.solve_reachable
    monkeypatch.setattr(fleet_module, "plan", None)  # a call would raise TypeError
    monkeypatch.setattr(batch, "plan_batch", None)
    fleet = random_fleet(np.random.default_rng(5), size=10, kinds=("random", "oc_gap", "coincident"))
    result = plan_fleet(fleet)
    assert calls == {"sets": 1, "search": 1}
    assert not check_fleet(fleet, planner=lambda vehicles, **options: result)


@pytest.mark.parametrize("chunk", [7, 1024])
def test_plan_reachable_is_plan_batch(chunk, monkeypatch):
    """The in-process search from computed sets gives plan_batch's paths and errors (lengths that are unreachable,
    beyond the supported range, infinite), object for object, whatever its chunks: what the cluster path
    (plan_batch) returns too."""
    monkeypatch.setattr(fleet_module, "PLAN_CHUNK", chunk)
    rng = np.random.default_rng(21)
    n = 300
    starts, goals = rng.uniform(-10, 10, (n, 3)), rng.uniform(-10, 10, (n, 3))
    r_mins = rng.choice([1.0, 0.5, 2.0], n)
    lengths = rng.uniform(0.0, 45.0, n)
    lengths[:3] = (math.inf, 2e12, -1.0)
    goals[3] = starts[3]  # coincident poses: length 0 or 2 pi r_min and beyond
    lengths[3:5] = (0.0, 1.0)
    goals[4] = starts[4]
    columns = fleet_module.FleetColumns([{"start": a, "goal": b, "r_min": r} for a, b, r in
                                         zip(starts.tolist(), goals.tolist(), r_mins.tolist())])
    reach, pieces = fleet_module.intervals_and_pieces_unchecked(columns.starts, columns.goals, columns.r_mins)
    here = fleet_module.plan_reachable(columns.starts, columns.goals, lengths, columns.r_mins, reach, pieces)
    there = batch.plan_batch([{"start": a, "goal": b, "length": length, "r_min": r} for a, b, length, r in
                              zip(starts.tolist(), goals.tolist(), lengths.tolist(), r_mins.tolist())])
    kinds = [type(x).__name__ for x in here]
    assert kinds == [type(x).__name__ for x in there]
    assert {"Trajectory", "InvalidInputError", "UnreachableLengthError"} <= set(kinds)
    for a, b, length, r, path, other in zip(starts, goals, lengths, r_mins, here, there):
        if isinstance(path, Exception):
            assert str(path) == str(other)
        else:
            assert path.to_dict() == other.to_dict()
            assert_valid_path(path, tuple(a), tuple(b), float(length), float(r))


PLAIN_FLEETS = [
    [{"start": [0, 0, 0], "goal": [5, 1, 1], "r_min": 2, "speed": 3, "offset": -1, "id": "ints"}],
    [FleetVehicle((0.0, 0.0, 0.0), (3.0, 4.0, 2e4)), {"start": (1.0, 2.0, -3e5), "goal": [1.0, 2.0, 0.0]}],
    [{"start": [0.0, 0.0, 0.0], "goal": [1e12 - 1e-3, 0.0, 0.0]}],  # near the largest supported distance
    [{"start": [9.99e6, 0.0, 0.0], "goal": [9.99e6, 1.0, 0.0]}],  # near the largest supported coordinate
    [{"start": [0.0, 0.0, 0.0], "goal": [0.0, 0.0, 1.0], "r_min": 1.5e-100}],  # near the smallest radius
]
NOT_PLAIN_FLEETS = [
    [{"start": np.array([0.0, 0.0, 0.0]), "goal": [1.0, 2.0, 3.0]}],  # numpy arrays and numbers
    [{"start": [np.float64(0.5), 0.0, 0.0], "goal": [1.0, 2.0, 3.0], "speed": np.float32(2.0)}],
    [{"start": [0.0, 0.0, 0.0], "goal": [1.0, 2.0, 3.0], "r_min": True}],  # refused: not a number
    [{"start": [0.0, 0.0, 0.0], "goal": [1e12 + 1.0, 0.0, 0.0]}],  # refused: beyond the supported distance
    [{"start": [0.0, 0.0, 0.0], "goal": [1.0, 2.0, 2 ** 1100]}],  # refused: beyond the float range
    [{"start": [0.0, 0.0, 0.0], "goal": [1.0, 0.0, 0.0], "speed": -1}],  # refused: speed <= 0
]


@pytest.mark.parametrize("fleet, is_plain", [(f, True) for f in PLAIN_FLEETS] + [(f, False) for f in NOT_PLAIN_FLEETS])
def test_vectorised_input_checks_are_the_per_vehicle_checks(fleet, is_plain, monkeypatch):
    """Plain fleets (floats and ints in lists and tuples) are checked vectorised, the same table as the per-vehicle
    checks, bounds of the supported range included; anything else, and any bad value, goes through the per-vehicle
    checks (the very error naming vehicle and field)."""
    plain = fleet_module.plain_table(fleet)
    assert (plain is not None) == is_plain
    try:
        ids, table = fleet_module.checked_table(fleet)
    except InvalidInputError as error:
        expected: object = error
        assert plain is None
    else:
        expected = (ids, table.tolist())
        if plain is not None:
            assert (plain[0], plain[1].tolist()) == expected
    monkeypatch.setattr(fleet_module, "checked_table", None)  # plain fleets do not call it
    if plain is not None:
        columns = fleet_module.FleetColumns(fleet)
        assert np.hstack([columns.starts, columns.goals]).tolist() == [row[:6] for row in expected[1]]


def test_example_1_gap_and_a_coincident_vehicle_leave_an_isolated_time():
    """Example 1 (Oc: [3.48, 4.15] u [6.85, inf) m) with a vehicle whose start is its goal, offset -4 s:
    {4} u [4 + 2 pi, inf) s.  F = {4} u [4 + 2 pi, inf) and the earliest time is the isolated point."""
    fleet = [{"start": EX1_START, "goal": EX1_GOAL, "id": "ex1"},
             {"start": (1.0, 1.0, 0.0), "goal": (1.0, 1.0, 0.0), "offset": -4.0, "id": "hover"}]
    result = plan_fleet(fleet)
    assert result.feasible_times == ((4.0, 4.0), (4.0 + 2 * math.pi, math.inf))
    assert result.arrival_time == 4.0 and result.arrival_times == (4.0, 0.0)
    assert result.paths[1].word == "" and result.paths[1].length == 0.0
    assert_valid_path(result.paths[0], EX1_START, EX1_GOAL, 4.0, 1.0)
    assert not check_fleet(fleet)


def test_desired_time_in_a_gap_moves_to_the_nearest_feasible_time():
    fleet = [FleetVehicle(EX1_START, EX1_GOAL, id="a"), FleetVehicle((0.0, 0.0, 0.0), (20.0, 0.0, 0.0), speed=10.0)]
    inside = plan_fleet(fleet, desired_time=8.0)
    assert inside.arrival_time == 8.0 and inside.desired_time_met is True and inside.note == ""
    low, high = inside.feasible_times[0][1], inside.feasible_times[1][0]  # the gap of Example 1
    near_low = plan_fleet(fleet, desired_time=low + 0.1)
    assert near_low.arrival_time == low and near_low.desired_time_met is False
    assert "not feasible" in near_low.note and f"{low:.9g}" in near_low.note
    assert plan_fleet(fleet, desired_time=high - 0.1).arrival_time == high
    tie = 0.5 * (low + high)  # equally near both ends (to round-off): the later one
    expected = high if high - tie <= tie - low else low
    assert plan_fleet(fleet, desired_time=tie).arrival_time == expected
    assert time_sets.nearest_time(((0.0, 1.0), (3.0, math.inf)), 2.0) == 3.0  # an exact tie: later


def test_infeasible_window_is_refused_with_f():
    fleet = [{"start": EX1_START, "goal": EX1_GOAL}, {"start": (0.0, 0.0, 0.0), "goal": (0.0, 0.0, 0.0)}]
    everywhere = oracle_feasible(fleet)
    with pytest.raises(InfeasibleArrivalError) as info:
        plan_fleet(fleet, earliest=4.2, latest=6.0)
    exc = info.value
    assert isinstance(exc, UnreachableLengthError) and isinstance(exc, CCCPlannerError)
    assert same_intervals(exc.feasible_times, everywhere) and exc.window == (4.2, 6.0)
    assert str(exc) == ("no common arrival time in the window [4.2, 6] s; feasible common arrival times: "
                        "[6.84899286, inf) s")
    again = pickle.loads(pickle.dumps(exc))
    assert type(again) is InfeasibleArrivalError and str(again) == str(exc) and again.window == exc.window
    with pytest.raises(InfeasibleArrivalError):
        plan_fleet(fleet, earliest=5.0, latest=6.0, desired_time=5.5)


def test_offsets_fix_the_arrival_order():
    fleet = [{"start": (0.0, 0.0, 0.0), "goal": (10.0, 0.0, 0.0), "speed": 2.0, "id": "first"},
             {"start": (0.0, 5.0, 0.0), "goal": (10.0, 5.0, 0.0), "speed": 2.0, "offset": 3.0, "id": "second"}]
    result = plan_fleet(fleet)
    assert result.arrival_time == 5.0 and result.arrival_times == (5.0, 8.0)
    assert close(result.paths[1].length, 16.0)
    assert not check_fleet(fleet)


BAD_FLEETS = [
    ([], "vehicles", "at least one"),
    ("uav", "vehicles", "list"),
    ([{"start": [0, 0, 0]}], "vehicles[0]", "missing goal"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "colour": "red"}], "vehicles[0]", "unknown field(s) colour"),
    ([{"start": [0, 0], "goal": [1, 0, 0], "id": "u1"}], "vehicles[0] (id 'u1').start", "three numbers"),
    ([{"start": [0, 0, 0], "goal": [1, 0, math.nan]}], "vehicles[0].goal", "finite"),
    ([{"start": [0, 0, 0], "goal": [1, 0, True]}], "vehicles[0].goal.theta", "not bool"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0]}, {"start": [0, 0, 0], "goal": [1, 0, 0], "speed": 0.0}],
     "vehicles[1].speed", "> 0"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "speed": "2"}], "vehicles[0].speed", "not str"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "speed": math.inf}], "vehicles[0].speed", "finite"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "r_min": -1.0, "id": 7}], "vehicles[0] (id 7).r_min", "> 0"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "offset": math.nan}], "vehicles[0].offset", "finite"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "offset": None}], "vehicles[0].offset", "number"),
    ([{"start": [0, 0, 0], "goal": [1, 0, 0], "id": "a"}, {"start": [0, 0, 0], "goal": [1, 0, 0], "id": "a"}],
     "vehicles[1].id", "repeats the id of vehicles[0]"),
    ([{"start": [0, 0, 0], "goal": [1e15, 0, 0]}], "vehicles[0].goal", "supported"),
    ([17], "vehicles[0]", "a FleetVehicle or a mapping"),
    ([FleetVehicle((0, 0, 0), (1, 0, 0)), FleetVehicle((0, 0, 0), (1, 0, "x"), id="b")],
     "vehicles[1] (id 'b').goal.theta", "not str"),
    ([FleetVehicle((0, 0, 0), (1, 0, 0), offset=math.inf)], "vehicles[0].offset", "finite"),
]


@pytest.mark.parametrize("vehicles, name, reason", BAD_FLEETS)
def test_bad_vehicles_are_refused_naming_vehicle_and_field(vehicles, name, reason):
    with pytest.raises(InvalidInputError) as info:
        plan_fleet(vehicles)
    assert info.value.name == name and reason in str(info.value)


def test_unknown_fields_of_mixed_key_types_are_refused():
    """Unknown keys that do not sort together (an int and a string) are named, not a TypeError."""
    with pytest.raises(InvalidInputError) as caught:
        plan_fleet([{"start": [0, 0, 0], "goal": [5, 0, 0], 1: 2, "zz": 3}])
    assert caught.value.name == "vehicles[0]" and caught.value.reason == "unknown field(s) 1, zz"


@pytest.mark.parametrize("options, name", [
    ({"earliest": math.nan}, "earliest"), ({"earliest": None}, "earliest"), ({"latest": -1.0}, "latest"),
    ({"latest": "soon"}, "latest"), ({"desired_time": math.inf}, "desired_time"),
    ({"earliest": 5.0, "desired_time": 2.0}, "desired_time"), ({"objective": "fastest"}, "objective"),
    ({"objective": None}, "objective"), ({"resolution": 0.0}, "resolution"), ({"resolution": True}, "resolution"),
])
def test_bad_options_are_refused(options, name):
    with pytest.raises(InvalidInputError) as info:
        plan_fleet([{"start": [0, 0, 0], "goal": [5, 0, 0]}], **options)
    assert info.value.name == name


def test_a_length_beyond_the_supported_range_names_the_vehicle():
    """The window forces a length above the planner's largest (1e12 r_min): the error says which vehicle."""
    fleet = [{"start": [0, 0, 0], "goal": [5, 0, 0], "r_min": 1e-6, "id": "tiny"}]
    with pytest.raises(InvalidInputError) as info:
        plan_fleet(fleet, earliest=2e6)
    assert info.value.name == "vehicles[0] (id 'tiny').length" and "largest supported length" in str(info.value)



@pytest.mark.parametrize(("goal", "offset"), [([3, 0, 0], -1e300), ([3, 0, 0], -1e20), ([10, -4, 1.0], -1e17)])
def test_an_offset_beyond_the_precision_of_the_common_time_is_refused_naming_it(goal, offset):
    """T = l_m / 1 m/s - offset, then T + offset is known only to ulp(|offset|) (1e284, 16384 or 16 s): the length
    would be decided by round-off.  The first two were a PlanningFailure (the rounded length fell outside the set),
    the third was planned at 16 m against the earliest 11.2 m; all three are bad input."""
    with pytest.raises(InvalidInputError) as info:
        plan_fleet([{"start": [0, 0, 0], "goal": goal, "offset": offset, "id": "late"}])
    assert info.value.name == "vehicles[0] (id 'late').offset" and info.value.value == offset
    assert "too large for this fleet" in str(info.value) and "length tolerance" in str(info.value)


def test_a_large_offset_that_rounding_keeps_is_planned():
    """-1e6 s of offset: T + offset keeps the 3 m to ~1e-10 s, within the tolerance: planned as usual."""
    result = plan_fleet([{"start": [0, 0, 0], "goal": [3, 0, 0], "offset": -1e6},
                         {"start": [0, 0, 0], "goal": [3, 1, 0]}], resolution=None)
    assert result.arrival_time == pytest.approx(1e6 + 3.0)
    for path, start, goal, speed, when in zip(result.paths, ([0, 0, 0], [0, 0, 0]), ([3, 0, 0], [3, 1, 0]),
                                              result.speeds, result.arrival_times):
        assert_valid_path(path, Pose(*start), Pose(*goal), speed * when, 1.0)

# ---------------------------------------------------------------------------------------------
# interval algebra


def test_common_times_cases():
    inf = math.inf
    gaps = np.array([1.0, 2.0, 5.0]), np.array([2.0, 3.0, 6.0])
    assert time_sets.common_times(np.array([0.0, 0.5]), *gaps) == ((0.5, 1.0), (2.0, 2.0), (3.0, 5.0), (6.0, inf))
    assert time_sets.common_times(np.array([0.0]), *gaps, earliest=2.0, latest=5.5) == ((2.0, 2.0), (3.0, 5.0))
    assert time_sets.common_times(np.array([0.0]), *gaps, earliest=2.5, latest=2.9) == ()
    nested = np.array([1.0, 1.5]), np.array([4.0, 2.0])
    assert time_sets.common_times(np.array([0.0]), *nested) == ((0.0, 1.0), (4.0, inf))
    assert time_sets.common_times(np.array([3.0]), np.empty(0), np.empty(0), 0.0, 3.0) == ((3.0, 3.0),)


interval_ends = st.integers(0, 40).map(float)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(interval_ends, interval_ends, interval_ends, st.booleans()), min_size=1, max_size=6),
       interval_ends, st.one_of(st.none(), interval_ends))
def test_common_times_is_the_intersection(members, earliest, latest):
    """On integer ends (exact in floats): the intersection of the members' sets [a, inf) \\ (b, c), against a
    pairwise closed-interval intersection."""
    first, gap_lo, gap_hi, expected = [], [], [], [(earliest, math.inf if latest is None else latest)]
    for a, b, c, gap in members:
        b, c = a + b / 2, a + b / 2 + c / 2 + 0.5
        first.append(a)
        own = [(a, b), (c, math.inf)] if gap else [(a, math.inf)]
        if gap:
            gap_lo.append(b)
            gap_hi.append(c)
        expected = [(max(x, y), min(u, w)) for x, u in expected for y, w in own]
        expected = sorted((lo, hi) for lo, hi in expected if lo <= hi)
    got = time_sets.common_times(np.array(first), np.array(gap_lo), np.array(gap_hi), earliest,
                                 math.inf if latest is None else latest)
    merged = []
    for lo, hi in expected:  # the pairwise pieces of one connected set may touch; common_times gives it once
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
        else:
            merged.append((lo, hi))
    assert list(got) == merged


# ---------------------------------------------------------------------------------------------
# separation


def _pose_at(path, s: float) -> tuple[float, float]:
    """Position (m) at arc length s (m) by walking the segments with Segment.pose_at (independent of fleet.py)."""
    for seg in path.segments:
        if s <= seg.length:
            pose = seg.pose_at(s)
            return pose.x, pose.y
        s -= seg.length
    end = path.end_pose
    return end.x, end.y


def test_min_separation_against_a_direct_scan():
    rng = np.random.default_rng(3)
    for _ in range(4):
        fleet = random_fleet(rng, size=4, kinds=("random", "oc_gap", "equal"))
        result = plan_fleet(fleet, resolution=0.2)
        dt = result.separation_time_step
        assert close(dt, 0.2 / max(result.speeds), 1e-15)
        best = (math.inf, None)
        for k in range(int(max(result.arrival_times) / dt) + 1):
            t = k * dt
            where = [(_pose_at(p, v * t) if t <= end else None)
                     for p, v, end in zip(result.paths, result.speeds, result.arrival_times)]
            for i in range(4):
                for j in range(i + 1, 4):
                    if where[i] and where[j]:
                        d = math.dist(where[i], where[j])
                        best = min(best, (d, t), key=lambda b: b[0])
        assert abs(result.min_separation - best[0]) <= 1e-9 and result.separation_time == pytest.approx(best[1])


def test_parallel_straights_are_two_metres_apart():
    fleet = [{"start": [0, 0, 0], "goal": [10, 0, 0], "id": "a"}, {"start": [0, 2, 0], "goal": [10, 2, 0], "id": "b"}]
    result = plan_fleet(fleet)
    assert result.arrival_time == 10.0 and result.paths[0].word == "S"
    assert result.min_separation == pytest.approx(2.0, abs=1e-12) and result.separation_pair == ("a", "b")
    assert plan_fleet(fleet[:1]).min_separation is None
    assert plan_fleet(fleet, resolution=None).min_separation is None


def test_brute_force_oracle_can_fail():
    """The oracle's scan finds an earlier time when one exists (it is not vacuous)."""
    fleet = [{"start": [0, 0, 0], "goal": [5, 0, 0]}]
    assert brute_force_earlier(fleet, 0.0, 6.0) == pytest.approx(5.0, abs=1e-4)


# ---------------------------------------------------------------------------------------------
# ccc-plan fleet and the plot

FLEET_JSON = {"vehicles": [{"id": "uav1", "start": [-3.0, 1.0, math.pi / 4], "goal": [0.0, 0.0, 0.0]},
                           {"id": "uav2", "start": [-6.0, -4.0, 0.3], "goal": [2.0, -1.0, 1.2], "speed": 1.5},
                           {"id": "uav3", "start": [4.0, 5.0, -2.0], "goal": [1.0, 3.0, math.pi], "r_min": 0.8,
                            "offset": 1.0}]}


def _fleet_cli(argv: list[str], stdin: str) -> tuple[int, list[dict]]:
    out = io.StringIO()
    code = main(["fleet", *argv], stdin=io.StringIO(stdin), stdout=out)
    return code, [json.loads(line) for line in out.getvalue().splitlines()]


def test_cli_fleet_prints_t_f_and_every_path():
    code, [body] = _fleet_cli([], json.dumps(FLEET_JSON))
    result = plan_fleet(FLEET_JSON["vehicles"])
    assert code == 0 and body["ok"] is True and body["arrival_time"] == result.arrival_time
    assert body["feasible_times"] == [[lo, None if math.isinf(hi) else hi] for lo, hi in result.feasible_times]
    assert body["min_separation"] == result.min_separation
    assert body["separation"]["vehicles"] == list(result.separation_pair)
    for vehicle, path, asked in zip(body["vehicles"], result.paths, FLEET_JSON["vehicles"]):
        assert vehicle["id"] == asked["id"]
        assert vehicle["arrival_time"] == result.arrival_time + asked.get("offset", 0.0)
        assert {k: vehicle[k] for k in path_result(path) if k != "ok"} == json.loads(dumps(path.to_dict()))
        assert_valid_path(path, asked["start"], asked["goal"], asked.get("speed", 1.0) * vehicle["arrival_time"],
                          asked.get("r_min", 1.0))


@pytest.mark.parametrize("change, code, error, text", [
    ({"earliest": 4.2, "latest": 6.0}, 3, "infeasible", "no common arrival time in the window"),
    ({"latest": True}, 2, "invalid_input", "invalid latest = true"),
    ({"lastest": 5.0}, 2, "invalid_input", "unknown field(s)"),
    ({"objective": "fast"}, 2, "invalid_input", "invalid objective"),
    ({"vehicles": {"id": 1}}, 2, "invalid_input", "JSON array"),
    ({"vehicles": [{"id": "u", "start": [0, 0, 0], "goal": [1, 0, 0], "speed": "2"}]}, 2, "invalid_input",
     "invalid vehicles[0] (id 'u').speed = \"2\": must be a JSON number, not a string"),
    ({"vehicles": [{"start": [0, 0, 0], "goal": [1, 0, 0], "color": "red"}]}, 2, "invalid_input", "color"),
])
def test_cli_fleet_refusals(change, code, error, text):
    got, [body] = _fleet_cli([], json.dumps({**FLEET_JSON, **change}))
    assert got == code and body["ok"] is False and body["error"] == error and text in body["message"]
    if error == "infeasible":
        assert body["feasible_times"] == [[6.848992856742634, None]]
    else:
        assert "feasible_times" not in body


def test_cli_fleet_refuses_text_that_is_not_a_fleet():
    for text in ("", "[1, 2]", "{nope", '{"vehicles": [{"start": [0, 0, NaN], "goal": [1, 0, 0]}]}'):
        code, [body] = _fleet_cli([], text)
        assert code == 2 and body["error"] == "invalid_input"


def test_cli_fleet_batch_answers_every_line():
    lines = [json.dumps({"id": "a", **FLEET_JSON}), "{broken", json.dumps({"id": 7, "vehicles": []}),
             json.dumps({"id": "c", **FLEET_JSON, "earliest": 4.2, "latest": 6.0}), "",
             json.dumps({"id": "d", "vehicles": [{"start": [0, 0, 0], "goal": [5, 0, 0]}]})]
    code, bodies = _fleet_cli(["--batch"], "\n".join(lines) + "\n")
    assert code == 0 and [b["id"] for b in bodies] == ["a", None, 7, "c", "d"]
    assert [b["ok"] for b in bodies] == [True, False, False, False, True]
    assert [b.get("error") for b in bodies] == [None, "invalid_input", "invalid_input", "infeasible", None]
    assert bodies[4]["arrival_time"] == 5.0 and bodies[4]["min_separation"] is None
    single = _fleet_cli([], json.dumps({"id": "a", **FLEET_JSON}))[1][0]
    assert bodies[0] == {"id": "a", **single}


def test_cli_fleet_plot(tmp_path):
    out = tmp_path / "fleet.png"
    code, [body] = _fleet_cli(["--plot", str(out)], json.dumps(FLEET_JSON))
    assert code == 0 and body["ok"]
    check_png(out)
    assert _fleet_cli(["--batch", "--plot", str(tmp_path / "no.png")], "")[0] == 2
    assert not (tmp_path / "no.png").exists()
    refused = tmp_path / "refused.png"
    assert _fleet_cli(["--plot", str(refused)], json.dumps({**FLEET_JSON, "latest": 1.0}))[0] == 3
    assert not refused.exists()


def test_plot_fleet_of_many_vehicles_and_a_window(tmp_path):
    vehicles = random_fleet(np.random.default_rng(12), size=26, kinds=("random", "oc_gap", "coincident"))
    result = plan_fleet(vehicles, earliest=3.0, latest=60.0)
    out = plot_fleet(result, tmp_path / "many.png")
    check_png(out)
    width, height = png_size(out)
    assert height > width  # the strip below the plane
