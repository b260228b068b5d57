"""The fleet separation (ccc_planner.separation): every screening (every pair by blocks; the grid search per span,
refined through halving blocks) gives the very distance, pair and time of comparing every pair at every sample time
(ties, coincident vehicles, vehicles that arrived and stand still, speed classes); the grid search finds every pair
within reach; the motion bound keeps every block that comes within its limit; positions match sample_trajectory and
the segments' own poses for paths of 0-3 segments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fleet_cases import random_fleet
from hypothesis import given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner import separation as separation_module
from ccc_planner.fleet import plan_fleet
from ccc_planner.geometry import Pose, Trajectory, arc_segment, straight_segment
from ccc_planner.sampling import sample_trajectory
from ccc_planner.solver import plan


def _planned(vehicles: list[dict], **options):
    """plan_fleet without the separation, every path through the validator."""
    result = plan_fleet(vehicles, resolution=None, **options)
    for vehicle, path, speed, end in zip(vehicles, result.paths, result.speeds, result.arrival_times):
        assert_valid_path(path, tuple(vehicle["start"]), tuple(vehicle["goal"]), speed * end, vehicle.get("r_min", 1.0))
    return result


def _scan_every_pair(paths, speeds, ends, resolution: float) -> tuple[float, int, int, float, float]:
    """Every pair at every sample time t_k = k dt (dt = resolution / max speed) while both travel; ties: the
    earliest time, then the lowest pair."""
    speeds, ends = np.asarray(speeds, dtype=float), np.asarray(ends, dtype=float)
    dt = resolution / speeds.max()
    times = np.arange(int(np.floor(ends.max() / dt)) + 1) * dt
    where = separation_module.positions_at(separation_module.path_table(paths), times[:, None] * speeds)
    first, second = np.triu_indices(len(speeds), 1)
    live = (times[:, None] <= ends)[:, first] & (times[:, None] <= ends)[:, second]
    dist = np.where(live, np.abs(where[:, first] - where[:, second]), np.inf)
    step, pair = np.nonzero(dist == dist.min())  # row-major: earliest time first, then the pair order
    return float(dist.min()), int(first[pair[0]]), int(second[pair[0]]), float(times[step[0]]), float(dt)


def _scan_result(result, resolution: float) -> tuple[float, int, int, float, float]:
    return _scan_every_pair(result.paths, result.speeds, result.arrival_times, resolution)


def _both_screenings(paths, speeds, ends, resolution: float, monkeypatch) -> list:
    """min_separation by every pair (small fleets) and by the grid search (large ones)."""
    out = []
    for limit in (1000, 1):
        monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", limit)
        out.append(separation_module.min_separation(paths, speeds, ends, resolution))
    return out


@pytest.mark.parametrize("size, kinds", [(6, ("random", "oc_gap")), (30, ("random", "equal", "coincident")),
                                         (70, ("random", "oc_gap")), (60, ("random", "equal", "coincident")),
                                         (50, ("equal",))])  # a formation: every pair within reach
def test_screened_separation_equals_the_scan_of_every_pair(size, kinds, monkeypatch):
    """Both screenings (every pair by blocks; the grid search above ALL_PAIRS_VEHICLES) find the very distance, pair
    and time of comparing every pair at every sample time, including ties (repeated vehicles: distance 0 at
    t = 0) and vehicles that have arrived (offsets), whatever the chunks (a span per group, groups sized by the
    pairs within reach, a few candidates and positions at a time included)."""
    result = _planned(random_fleet(np.random.default_rng(size), size=size, kinds=kinds))
    expected = _scan_result(result, 0.1)
    for limit, chunk in ((1, 32_768), (1000, 32_768), (1, 50), (1000, 50)):  # chunk: candidates scanned at once
        monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", limit)
        monkeypatch.setattr(separation_module, "CANDIDATE_CHUNK", chunk)
        monkeypatch.setattr(separation_module, "MIDDLE_CHUNK", 1 << 18 if chunk > 50 else 1000)
        monkeypatch.setattr(separation_module, "SPAN_GROUP_POINTS", 1 << 17 if chunk > 50 else 1)  # a span per group
        monkeypatch.setattr(separation_module, "PAIR_SEARCH_CANDIDATES", 1 << 21 if chunk > 50 else 97)
        monkeypatch.setattr(separation_module, "EVALUATION_CHUNK", 1 << 13 if chunk > 50 else 61)
        assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.1) == expected
    monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", 1)
    monkeypatch.setattr(separation_module, "SPAN_GROUP_POINTS", 1 << 16)
    monkeypatch.setattr(separation_module, "SPAN_GROUP_PAIRS", 40)  # groups sized by the pairs found (dense: small)
    assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.1) == expected


@pytest.mark.parametrize("span, widths", [(64, (32, 16, 8, 4)), (64, (16, 4)), (48, (16, 1)), (8, (8,)),
                                          (96, (48, 24, 12, 6, 3)), (1, (1,))])
def test_refined_grid_separation_equals_the_scan_of_every_pair(span, widths, monkeypatch):
    """The large-fleet screening (grid search per span, then blocks refined coarse to fine) and the every-pair one
    find the distance, pair and time of comparing every pair at every sample time, whatever the span and block
    widths (partial spans and blocks at the horizon's end included; spans of one sample: no motion), with offsets
    (vehicles that have arrived)."""
    result = _planned(random_fleet(np.random.default_rng(span + len(widths)), size=40, kinds=("random", "oc_gap")))
    expected = _scan_result(result, 0.13)
    monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", 1)
    monkeypatch.setattr(separation_module, "SPAN_STEPS", span)
    monkeypatch.setattr(separation_module, "REFINE_BLOCKS", widths)
    assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.13) == expected
    monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", 1000)  # every pair, by blocks of another width
    monkeypatch.setattr(separation_module, "SCREEN_BLOCK", max(1, span // 2))
    assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.13) == expected


@pytest.mark.parametrize("classes", [1, 2, 3, 5])
def test_speed_classes_keep_the_separation_that_of_the_scan(classes, monkeypatch):
    """However many speed classes the grid search uses (speeds on the classes' bounds v_max / 2^c included, and a
    fleet of one speed), the separation of a 60-vehicle fleet is that of comparing every pair at every sample."""
    fleet = random_fleet(np.random.default_rng(70 + classes), size=60, kinds=("random", "oc_gap", "equal"))
    for index, vehicle in enumerate(fleet[:12]):
        vehicle["speed"] = 4.0 / 2.0 ** (index % 4)  # 4, 2, 1, 0.5: on the bounds
    monkeypatch.setattr(separation_module, "SPEED_CLASSES", classes)
    monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", 1)
    for vehicles in (fleet, [{**vehicle, "speed": 1.5} for vehicle in fleet]):
        result = _planned(vehicles)
        expected = _scan_result(result, 0.11)
        assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.11) == expected


def test_a_large_spread_fleet_has_the_separation_of_the_scan():
    """A 150-vehicle fleet spread as the benchmark's (poses times 3) takes the grid search with the span it
    chooses itself; its separation is that of comparing every pair at every sample time."""
    fleet = random_fleet(np.random.default_rng(150), size=150, kinds=("random", "random", "oc_gap"))
    for vehicle in fleet:
        vehicle.pop("offset", None)
        for key in ("start", "goal"):
            vehicle[key] = [3.0 * vehicle[key][0], 3.0 * vehicle[key][1], vehicle[key][2]]
    result = _planned(fleet)
    assert len(fleet) > separation_module.ALL_PAIRS_VEHICLES
    expected = _scan_result(result, 0.25)
    assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.25) == expected


def test_a_fleet_spreading_apart_has_spans_without_pairs_within_reach():
    """41 vehicles leaving a ring of 10 m radially for 1 km: after the first spans no two are within reach, so a
    group of spans finds no pair at all (that raised ValueError from an empty concatenate); the separation is
    still that of the scan, at the start."""
    angles = [2.0 * math.pi * i / 41 for i in range(41)]
    fleet = [{"start": [10.0 * math.cos(a), 10.0 * math.sin(a), a],
              "goal": [1000.0 * math.cos(a), 1000.0 * math.sin(a), a]} for a in angles]
    result = _planned(fleet)
    assert len(fleet) > separation_module.ALL_PAIRS_VEHICLES
    expected = _scan_result(result, 0.5)
    assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.5) == expected
    assert plan_fleet(fleet).min_separation == expected[0]  # the default resolution: the same t = 0


def test_vehicles_that_arrived_stand_still_while_the_others_pass(monkeypatch):
    """Travel times beyond a path's length / speed: the vehicle stands at its goal (and counts) until then.  A
    vehicle parked at (5, 0) from t = 5 s is passed at 0.3 m by one that gets there at t = 7 s; coincident
    vehicles tie at distance 0 (the earliest time, then the lowest pair); one vehicle has no separation."""
    parked = plan((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), 5.0, 1.0)
    passing = plan((-2.0, 0.3, 0.0), (8.0, 0.3, 0.0), 10.0, 1.0)
    far = plan((0.0, 40.0, 0.0), (10.0, 40.0, 0.0), 10.0, 1.0)
    for path, (start, goal, length) in ((parked, ((0, 0, 0), (5, 0, 0), 5.0)),
                                        (passing, ((-2, 0.3, 0), (8, 0.3, 0), 10.0)),
                                        (far, ((0, 40, 0), (10, 40, 0), 10.0))):
        assert_valid_path(path, start, goal, length, 1.0)
    paths, speeds, ends = [far, parked, passing], [1.0, 1.0, 1.0], [10.0, 10.0, 10.0]
    expected = _scan_every_pair(paths, speeds, ends, 0.05)
    assert expected[:3] == (pytest.approx(0.3, abs=1e-12), 1, 2) and expected[3] == pytest.approx(7.0, abs=0.03)
    assert _both_screenings(paths, speeds, ends, 0.05, monkeypatch) == [expected, expected]
    paths, ends = [far, parked, passing], [10.0, 6.0, 10.0]  # the parked one leaves at 6 s: the pass is not counted
    expected = _scan_every_pair(paths, speeds, ends, 0.05)
    assert expected[0] > 1.0 and _both_screenings(paths, speeds, ends, 0.05, monkeypatch) == [expected, expected]
    twins = [parked, far, parked, far]
    expected = _scan_every_pair(twins, [1.0, 2.0, 1.0, 2.0], [5.0, 5.0, 5.0, 5.0], 0.05)
    assert expected[:4] == (0.0, 0, 2, 0.0)
    assert _both_screenings(twins, [1.0, 2.0, 1.0, 2.0], [5.0, 5.0, 5.0, 5.0], 0.05, monkeypatch) == [expected] * 2
    two = _both_screenings([parked, passing], [1.0, 2.0], [5.0, 5.0], 0.05, monkeypatch)
    assert two == [_scan_every_pair([parked, passing], [1.0, 2.0], [5.0, 5.0], 0.05)] * 2
    assert separation_module.min_separation([parked], [1.0], [5.0]) is None


def _pairs_by_brute_force(middle, speeds, tau, bound, slack) -> set[tuple[int, int, int]]:
    first, second = np.triu_indices(middle.shape[1], 1)
    d = np.abs(middle[:, first] - middle[:, second])
    reach = bound + (speeds[first] + speeds[second]) * tau[:, None] + slack
    span, pair = np.nonzero(d <= reach)
    return set(zip(span.tolist(), first[pair].tolist(), second[pair].tolist()))


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(2, 40), st.integers(1, 4), st.sampled_from([0.0, 1e-3, 0.5]),
       st.sampled_from([1, 2, 3, 4]), st.sampled_from([5, 1 << 21]), st.integers(0, 2 ** 32 - 1))
def test_the_grid_search_finds_every_pair_within_reach(groups, n, classes, bound, clustering, chunk, seed):
    """pairs_within_reach returns every (span, i < j) within the reach of the two speeds, once, and nothing beyond a
    hair farther (PAIR_SEARCH_ROUND_OFF of the reach and of the spans' extent): points clustered or spread
    (coincident ones included), one or several speeds and classes, spans of no motion (tau 0), a few candidates at
    a time or all at once."""
    rng = np.random.default_rng(seed)
    scale = [0.0, 0.5, 5.0, 200.0][clustering - 1]
    middle = rng.normal(size=(groups, n)) * scale + 1j * rng.normal(size=(groups, n)) * scale
    middle[:, n // 2] = middle[:, 0]  # coincident vehicles
    speeds = rng.choice([1.0, 2.0, 0.5, float(rng.uniform(0.3, 5.0))], n)
    tau = rng.choice([0.0, 0.01, 0.3, 2.0], groups)
    if n > 2:  # a pair just within reach: its distance (rounded down) is the reach (the farthest one must be found)
        direction = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi))
        middle[:, 1] = middle[:, 2] + np.nextafter(bound + (speeds[1] + speeds[2]) * tau, 0.0) * direction
    slack = 1e-12
    old = separation_module.SPEED_CLASSES, separation_module.PAIR_SEARCH_CANDIDATES
    separation_module.SPEED_CLASSES, separation_module.PAIR_SEARCH_CANDIDATES = classes, chunk
    try:
        span, i, j = separation_module.pairs_within_reach(middle, speeds, tau, bound, slack)
    finally:
        separation_module.SPEED_CLASSES, separation_module.PAIR_SEARCH_CANDIDATES = old
    got = list(zip(span.tolist(), i.tolist(), j.tolist()))
    assert len(got) == len(set(got)) and all(a < b for _, a, b in got)
    expected = _pairs_by_brute_force(middle, speeds, tau, bound, slack)
    assert expected <= set(got)
    corner = middle.real.min(axis=1, keepdims=True) + 1j * middle.imag.min(axis=1, keepdims=True)
    hair = 2.0 * separation_module.PAIR_SEARCH_ROUND_OFF * max(1.0, float(np.abs(middle - corner).max()))
    reach = bound + (speeds[i] + speeds[j]) * tau[span]
    assert not (np.abs(middle[span, i] - middle[span, j]) > reach * (1.0 + hair) + hair + 3.0 * slack).any()


def test_the_span_adapts_to_the_fleet_and_the_separation_stays_the_scan(monkeypatch):
    """A sparse fleet gets long spans (few position evaluations), a dense one short ones (few pairs per span);
    either way the separation is that of comparing every pair at every sample time."""
    fleet = random_fleet(np.random.default_rng(61), size=30, kinds=("random", "oc_gap"))
    sparse = [{**v, "start": [25.0 * v["start"][0], 25.0 * v["start"][1], v["start"][2]],
               "goal": [25.0 * v["goal"][0], 25.0 * v["goal"][1], v["goal"][2]]} for v in fleet]
    dense = random_fleet(np.random.default_rng(62), size=30, kinds=("random", "equal"))
    monkeypatch.setattr(separation_module, "ALL_PAIRS_VEHICLES", 1)
    spans = []
    for vehicles in (sparse, dense):
        result = _planned(vehicles)
        speeds, ends = np.array(result.speeds), np.array(result.arrival_times)
        dt = 0.3 / speeds.max()
        table = separation_module.path_table(result.paths)
        motion = separation_module.fleet_motion(table, speeds, ends, dt)
        steps = int(np.floor(ends.max() / dt)) + 1
        spans.append(separation_module.span_steps(motion, steps, 0.0))
        expected = _scan_result(result, 0.3)
        assert separation_module.min_separation(result.paths, result.speeds, result.arrival_times, 0.3) == expected
    assert spans[0] > separation_module.PROBE_SPAN > spans[1]


def test_the_motion_bound_keeps_every_block_that_comes_within_the_limit():
    """may_come_within (the large-fleet screen: the speeds' bound and the second-order one from the relative
    velocity and the paths' curvature) keeps every (pair, block of sample times) whose nearest sampled distance is
    within the limit (blocks across arrivals included: offsets), and it screens: it drops more far blocks than the
    speeds' bound alone would."""
    rng = np.random.default_rng(31)
    size = 24
    fleet = random_fleet(rng, size=size, kinds=("random", "oc_gap", "equal"))
    for vehicle in fleet:  # arrivals spread over the horizon
        vehicle["offset"] = float(rng.uniform(-3.0, 3.0))
    result = _planned(fleet)
    speeds, ends = np.array(result.speeds), np.array(result.arrival_times)
    table, positions_at = separation_module.path_table(result.paths), separation_module.positions_at
    dt = 0.05 / speeds.max()
    steps = int(ends.max() / dt) + 1
    motion = separation_module.fleet_motion(table, speeds, ends, dt)
    count = 6000
    a = rng.integers(0, size, count)
    b = (a + rng.integers(1, size, count)) % size
    k0 = rng.integers(0, steps, count)
    k1 = np.minimum(k0 + rng.choice([1, 2, 5, 16, 33, 64], count), steps)
    nearest = np.full(count, np.inf)
    for offset in range(64):  # every sample of every block (clamped positions: arrived vehicles stand still)
        k = np.minimum(k0 + offset, k1 - 1)
        t = k * dt
        gap = np.abs(positions_at(table, t * speeds[a], a) - positions_at(table, t * speeds[b], b))
        nearest = np.minimum(nearest, gap)
    mid = k0 + (k1 - k0) // 2
    t_mid = mid * dt
    p_a, p_b = positions_at(table, t_mid * speeds[a], a), positions_at(table, t_mid * speeds[b], b)
    tau = np.maximum(t_mid - k0 * dt, (k1 - 1) * dt - t_mid)
    screened = 0
    for limit in (0.0, 0.05, 0.3, 1.0, 3.0):
        kept = separation_module.may_come_within(motion, a, b, t_mid, k0 * dt, (k1 - 1) * dt, p_a, p_b, limit)
        assert set(np.flatnonzero(nearest <= limit).tolist()) <= set(kept.tolist())
        speeds_bound = np.count_nonzero(np.abs(p_a - p_b) - (speeds[a] + speeds[b]) * tau <= limit)
        assert kept.size <= speeds_bound
        screened += speeds_bound - kept.size
    assert screened > 0


def test_positions_match_sample_trajectory():
    rng = np.random.default_rng(8)
    fleet = random_fleet(rng, size=12, kinds=("random", "oc_gap", "coincident", "straight_ahead"))
    result = plan_fleet(fleet, objective="smoothest", resolution=None)
    for vehicle, path, end in zip(fleet, result.paths, result.arrival_times):
        assert_valid_path(path, tuple(vehicle["start"]), tuple(vehicle["goal"]), vehicle["speed"] * end,
                          vehicle["r_min"])
    table = separation_module.path_table(result.paths)
    for i, path in enumerate(result.paths):
        samples = sample_trajectory(path, 0.05)
        arc = np.zeros((samples.s.size, len(result.paths)))
        arc[:, i] = samples.s
        got = separation_module.positions_at(table, arc)[:, i]
        assert np.max(np.abs(got - (samples.x + 1j * samples.y))) <= 1e-9


def _path(start: Pose, pieces: list[tuple[float | None, float]]) -> Trajectory:
    """A path of the given pieces (signed radius m or None for a straight, length m) from ``start``."""
    segments = []
    pose = start
    for radius, length in pieces:
        segment = straight_segment(pose, length) if radius is None else arc_segment(pose, radius, length / abs(radius))
        segments.append(segment)
        pose = segment.end
    word = "".join(segment.letter for segment in segments)
    total = sum(segment.length for segment in segments)
    changes = tuple(tuple(a.end[:2]) for a, b in zip(segments, segments[1:]) if a.curvature != b.curvature)
    return Trajectory(word, tuple(segments), start, pose, total, total, 1.0, math.nan, math.nan, math.nan, math.nan,
                      changes)


def test_path_table_positions_for_paths_of_zero_to_three_segments():
    """positions_at of paths of 0, 1, 2 and 3 segments (arcs both ways, straights) are the segments' own poses
    (Segment.pose_at), clamped to the path: before the start at the start, beyond the end at the end."""
    start = Pose(1.0, -2.0, 0.7)
    paths = [_path(start, []), _path(start, [(None, 3.0)]), _path(start, [(1.5, 2.0), (None, 1.0)]),
             _path(start, [(-1.0, 1.0), (2.0, 4.0), (-1.0, 0.5)]), _path(start, [(1.0, 2.0 * math.pi)])]
    for path in paths:
        assert_valid_path(path, tuple(start), tuple(path.goal), path.length, 1.0)
    table = separation_module.path_table(paths)
    for s in np.linspace(-1.0, 8.0, 91):
        got = separation_module.positions_at(table, np.full(len(paths), s))
        for k, path in enumerate(paths):
            rest, expected = min(max(s, 0.0), path.length), path.goal[:2]
            for segment in path.segments:
                if rest <= segment.length:
                    expected = segment.pose_at(rest)[:2]
                    break
                rest -= segment.length
            assert abs(got[k] - complex(*expected)) <= 1e-12, (k, s)


def test_the_largest_acceleration_covers_every_segment_travelled():
    """largest_acceleration is at least speed^2 |curvature| of every segment a vehicle travels between two times
    (joins and the path's end included: sampled densely, and at the joins themselves), at most that of its whole
    path, and below half of it for many intervals (the middle circle of an elongated path is wide)."""
    rng = np.random.default_rng(44)
    fleet = random_fleet(rng, size=20, kinds=("random", "oc_gap"))
    result = _planned(fleet)
    start = Pose(0.0, 0.0, 0.3)  # and paths whose middle arc is the tightest, at speed 1 (joins at exact times)
    built = [_path(start, [(5.0, 2.0), (-1.0, 1.0), (4.0, 3.0)]), _path(start, [(None, 1.0), (1.0, 0.5), (None, 2.0)]),
             _path(start, [(3.0, 1.0), (-2.0, 1.0)])]
    for path in built:
        assert_valid_path(path, tuple(start), tuple(path.goal), path.length, 1.0)
    paths = list(result.paths) + built
    speeds = np.array(list(result.speeds) + [1.0] * len(built))
    ends = np.array(list(result.arrival_times) + [path.length for path in built])
    table = separation_module.path_table(paths)
    motion = separation_module.fleet_motion(table, speeds, ends, 0.01)
    count = 3000
    rows = rng.integers(0, len(paths), count)
    rows[:300] = len(fleet) + np.arange(300) % len(built)
    t_lo = rng.uniform(-0.5, 1.0, count) * ends[rows]
    t_hi = t_lo + rng.choice([0.0, 0.05, 0.5, 3.0], count) * rng.random(count)
    join = rows[:600]  # from the start to the first join or across every segment, from join to join
    t_lo[:600] = np.where(np.arange(600) < 300, 0.0, table.begin[join, 1]) / speeds[join]
    t_hi[:600] = np.where(np.arange(600) < 300, np.where(np.arange(600) % 2, table.length[join], table.begin[join, 1]),
                          table.begin[join, 2]) / speeds[join]
    got = separation_module.largest_acceleration(motion, rows, t_lo, t_hi)
    segment_ends = np.concatenate([table.begin, table.length[:, None]], axis=1)
    needed = np.zeros(count)
    for fraction in np.linspace(0.0, 1.0, 41):
        s = np.clip(speeds[rows] * (t_lo + fraction * (t_hi - t_lo)), 0.0, table.length[rows])
        for slot in range(3):  # every slot whose closed arc-length range holds s (a join: both)
            on = (segment_ends[rows, slot] <= s) & (s <= segment_ends[rows, slot + 1])
            accel = speeds[rows] ** 2 * np.abs(table.kappa[rows, slot])
            needed = np.where(on, np.maximum(needed, accel), needed)
    whole = speeds[rows] ** 2 * np.abs(table.kappa[rows]).max(axis=1)
    assert (got >= needed).all() and (got <= whole).all()
    assert np.count_nonzero(got < 0.5 * whole) > count // 4


@pytest.mark.parametrize("size, shared", [(6, [(3, 5)]), (60, [(7, 40), (2, 9, 51)]), (300, [tuple(range(300))])])
def test_vehicles_together_at_the_start_have_the_separation_of_the_scan(size, shared, monkeypatch):
    """Vehicles that start from one pose (a depot; here groups of them, or the whole fleet) are 0 apart at t = 0:
    the separation is that of the scan (the lowest such pair), small fleets and large, found at once (300 vehicles
    at one pose took seconds in the screens)."""
    fleet = random_fleet(np.random.default_rng(size), size=size, kinds=("random", "oc_gap"))
    for group in shared:
        for i in group[1:]:
            fleet[i]["start"] = list(fleet[group[0]]["start"])
    result = _planned(fleet)
    expected = _scan_result(result, 0.5) if size <= 60 else (0.0, 0, 1, 0.0, None)
    for got in _both_screenings(result.paths, result.speeds, result.arrival_times, 0.5, monkeypatch):
        assert got[:4] == expected[:4]
    assert expected[0] == 0.0 and expected[3] == 0.0
