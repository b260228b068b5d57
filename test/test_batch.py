"""plan_batch in worker processes: the same results as in this process, errors that survive the trip,
a fallback when the workers fail, and refused worker counts."""

from __future__ import annotations

import math
import pickle
import warnings
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest
from cases import N_UNIFORMS, PAIR_KINDS, pick_length
from hypothesis import given, settings
from hypothesis import strategies as st
from test_solver import EX1_A, ORIGIN, _random_request
from validator import assert_valid_path

from ccc_planner import batch
from ccc_planner.batch import plan_batch
from ccc_planner.ccc import FamilyGeometry, FamilyMember, completed_member, evaluate, family_geometry, member_arcs
from ccc_planner.choice import MemberChoice, build_choices
from ccc_planner.errors import InvalidInputError, PlanningFailure, UnreachableLengthError
from ccc_planner.geometry import Pose, Trajectory, coincident, coincident_np, identical_poses, identical_poses_np
from ccc_planner.reachability import (
    intervals_and_pieces_unchecked,
    intervals_contain,
    length_intervals,
    reachable_intervals,
    reachable_lengths,
    snap_length,
)
from ccc_planner.solver import with_desired_length


def _requests() -> list[dict]:
    """Random reachable requests (every fifth at l_m: a Dubins path) and the special slots."""
    rng = np.random.default_rng(13)
    requests = [_random_request(rng, at_l_m=i % 5 == 0) for i in range(40)]
    requests.insert(3, {"start": list(EX1_A), "goal": list(ORIGIN), "length": 5.0})  # in the gap
    requests.insert(9, {"start": [1.0, 2.0, 0.5], "goal": [1.0, 2.0, 0.5], "length": 0.0})  # A = B: empty path
    requests.insert(11, {"start": [0.0, 0.0, math.nan], "goal": [1.0, 1.0, 1.0], "length": 3.0})
    requests.insert(20, {"start": [-30.0, 10.0, 0.714], "goal": list(ORIGIN), "length": 44.5,
                         "objective": "smoothest"})
    return requests


def _assert_same(serial: list, other: list, requests: list[dict]) -> None:
    assert len(other) == len(serial)
    for request, a, b in zip(requests, serial, other):
        if isinstance(a, Exception):
            assert type(b) is type(a) and str(b) == str(a)
            continue
        assert isinstance(b, Trajectory) and b.to_dict() == a.to_dict()  # (k = nan: no == on the dataclass)
        assert_valid_path(b, request["start"], request["goal"], request["length"], request.get("r_min", 1.0))


def test_worker_processes_give_the_same_results(monkeypatch):
    monkeypatch.setattr(batch, "PROCESS_CHUNK", 8)  # 43 paper requests: 6 tasks for the workers
    requests = _requests()
    serial = plan_batch(requests)
    assert isinstance(serial[3], UnreachableLengthError) and isinstance(serial[11], InvalidInputError)
    assert serial[9].word == "" and serial[9].length == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a fallback to this process would warn
        parallel = plan_batch(requests, workers=2)
    assert 2 in batch._POOLS
    _assert_same(serial, parallel, requests)
    batch.shutdown_workers()  # stops them; the next batch starts them again
    assert not batch._POOLS
    _assert_same(serial[:30], plan_batch(requests[:30], workers=2), requests[:30])
    assert 2 in batch._POOLS


class _BrokenPool:
    def submit(self, *args, **kwargs):
        raise BrokenProcessPool("a worker died")


def test_failed_workers_fall_back_to_this_process(monkeypatch):
    monkeypatch.setattr(batch, "PROCESS_CHUNK", 8)
    monkeypatch.setattr(batch, "_process_pool", lambda workers: _BrokenPool())
    requests = _requests()
    with pytest.warns(RuntimeWarning, match="worker processes failed .*a worker died"):
        results = plan_batch(requests, workers=3)
    _assert_same(plan_batch(requests), results, requests)


@pytest.mark.parametrize("workers", [0, -2, 1.5, "2", True])
def test_bad_worker_counts_are_refused(workers):
    with pytest.raises(InvalidInputError, match="workers"):
        plan_batch([], workers=workers)


def test_small_batches_stay_in_this_process(monkeypatch):
    monkeypatch.setattr(batch, "_process_pool", lambda workers: pytest.fail("no pool for a small batch"))
    requests = _requests()[:10]
    _assert_same(plan_batch(requests), plan_batch(requests, workers=None), requests)


@pytest.mark.parametrize("error", [
    InvalidInputError("r_min", -1.0, "must be finite and > 0"),
    UnreachableLengthError(5.0, [(3.48, 4.14), (6.86, math.inf)]),
    UnreachableLengthError(2.5, [(1.74, 2.07), (3.43, math.inf)], what="arrival time", unit="s", scale=2.0),
    PlanningFailure("no CCC path"),
])
def test_errors_survive_pickling(error):
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error) and vars(back) == vars(error)


LENGTH_MODES = ("l_m", "l_m_m", "l_m_p", "interior", "l1_m", "l1", "l1_p", "gap", "l2_m", "l2", "l2_p", "below",
                "zero", "huge")


@settings(derandomize=True, deadline=None, max_examples=60, database=None)
@given(kind=st.sampled_from(tuple(PAIR_KINDS)), u=st.lists(st.floats(0.0, 1.0), min_size=N_UNIFORMS,
                                                            max_size=N_UNIFORMS))
def test_vectorised_length_checks_are_the_scalar_ones(kind, u):
    """The batch's vectorised reachable-length test and snapping give exactly what ``length_intervals``,
    ``intervals_contain`` and ``snap_length`` give, at every boundary of the set (within and beyond the
    acceptance tolerance); its coincidence prefilter keeps every pair ``identical_poses`` accepts."""
    start, goal, r = PAIR_KINDS[kind](list(u))
    reach = reachable_lengths(start, goal, r)
    lengths = [pick_length(reach, mode, u[7]) for mode in LENGTH_MODES]
    lengths += [reach.l_m + f * 1e-9 * max(1.0, reach.l_m, r) for f in (-1.5, -1.0, -0.5, 0.5)]
    n = len(lengths)
    starts, goals, r_mins = np.array([start] * n, dtype=float), np.array([goal] * n, dtype=float), np.full(n, r)
    vec = reachable_intervals(starts, goals, r_mins)
    inside, targets = batch.contained_and_snapped(vec, np.array(lengths), r_mins)
    for j, length in enumerate(lengths):
        intervals = length_intervals(float(vec.l_m[j]), float(vec.l1[j]), float(vec.l2[j]), bool(vec.has_gap[j]),
                                     bool(vec.class_code[j] == 0), r)
        assert bool(inside[j]) == intervals_contain(intervals, length, r), (length, intervals)
        if inside[j]:
            assert float(targets[j]) == snap_length(intervals, length), (length, intervals)
    if identical_poses(Pose(*start), Pose(*goal), r):
        assert identical_poses_np(starts[:1], goals[:1], r_mins[:1]).tolist() == [0]


@pytest.mark.parametrize(("turns", "offset"), [(0, 0.0), (0, 3e-13), (1, -9e-13), (-3, 3e-13), (1000, 0.0),
                                               (-1000, 0.0)])
def test_coincidence_prefilter_keeps_coincident_pairs(turns, offset):
    start = Pose(2.5, -1.0, 0.3)
    goal = Pose(2.5 + offset, -1.0, 0.3 + 2 * math.pi * turns + offset)
    assert identical_poses(start, goal, 1.0)
    starts, goals = np.array([start, start]), np.array([goal, (9.0, 9.0, 0.3)])
    assert identical_poses_np(starts, goals, np.ones(2)).tolist() == [0]


@settings(derandomize=True, deadline=None, max_examples=200, database=None)
@given(kind=st.sampled_from(("coincident", "near_coincident", "close_pair", "heading_wrap")),
       u=st.lists(st.floats(0.0, 1.0), min_size=N_UNIFORMS, max_size=N_UNIFORMS))
def test_one_coincidence_decision_for_the_class_scalar_and_vectorised(kind, u):
    """``geometry.coincident`` (scalar), ``coincident_np`` and the reachability class "coincident" agree, and
    the solver's tighter ``identical_poses`` implies them (IDENTICAL_POSE_TOL < COINCIDENT_TOL)."""
    start, goal, r = PAIR_KINDS[kind](list(u))
    a, b = Pose(*start), Pose(*goal)
    scalar_says = coincident(a, b, r)
    assert bool(coincident_np(np.array([start]), np.array([goal]), np.array([r]))[0]) == scalar_says
    assert (reachable_lengths(start, goal, r).reachability_class == "coincident") == scalar_says
    if identical_poses(a, b, r):
        assert scalar_says


@pytest.mark.parametrize("chunk", [1, 5, 256])
def test_solve_reachable_from_computed_sets_is_plan_batch(chunk):
    """batch.solve_reachable (what fleet.plan_reachable calls with sets it computed once) gives plan_batch's paths
    and errors, object for object, whatever its chunks; its MemberChoices build into the same paths."""
    requests = [r for r in _requests() if r.get("objective", "paper") == "paper" and not math.isnan(r["start"][2])]
    starts, goals = (np.array([r[key] for r in requests], dtype=float) for key in ("start", "goal"))
    lengths = np.array([r["length"] for r in requests], dtype=float)
    r_mins = np.array([r.get("r_min", 1.0) for r in requests], dtype=float)
    reach, pieces = intervals_and_pieces_unchecked(starts, goals, r_mins)
    here = batch.solve_reachable(starts, goals, lengths, r_mins, reach, pieces, chunk=chunk)
    kinds = {type(result).__name__ for result in here}
    assert {"Trajectory", "UnreachableLengthError"} <= kinds
    _assert_same(plan_batch(requests), here, requests)
    chosen = batch.solve_reachable(starts, goals, lengths, r_mins, reach, pieces, build=False, chunk=chunk)
    picks = [i for i, result in enumerate(chosen) if isinstance(result, MemberChoice)]
    assert picks
    built = build_choices(starts[picks], goals[picks], lengths[picks], r_mins[picks], [chosen[i] for i in picks])
    _assert_same([here[i] for i in picks], [with_desired_length(p, float(lengths[i])) for p, i in zip(built, picks)],
                 [requests[i] for i in picks])


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_the_search_steps_give_evaluate_and_take_bit_for_bit():
    """The pieces the vectorised search is built from: member_arcs then completed_member is evaluate, and
    FamilyGeometry.concatenate of taken families is taking them at once, bit for bit (with and without an
    offset from the straight-line limits, through non-existent families and loop flags)."""
    rng = np.random.default_rng(8)
    n = 64
    starts, goals = rng.uniform(-3, 3, (n, 3)), rng.uniform(-3, 3, (n, 3))
    goals[:4] = starts[:4]  # coincident poses: families that do not exist
    r1, r3 = rng.choice([-1.0, 1.0, 0.5], n), rng.choice([-1.0, 1.0, -2.0], n)
    g = family_geometry(starts, goals, r1, r3)
    pole = rng.choice([-math.pi / 2, math.pi / 2, 1.5 * math.pi], n)
    loop1, loop3 = rng.random(n) < 0.5, rng.random(n) < 0.5
    for k, offset in ((rng.uniform(-math.pi / 2, 1.5 * math.pi, n), None), (pole, rng.uniform(-0.4, 0.4, n))):
        expected = evaluate(g, k, loop1, loop3, offset)
        got = completed_member(g, *member_arcs(g, k, loop1, loop3, offset))
        for name in FamilyMember.__dataclass_fields__:
            assert _same_bits(getattr(got, name), getattr(expected, name)), name
    first, second = rng.integers(0, n, 10), rng.integers(0, n, 7)
    joined, taken = FamilyGeometry.concatenate([g.take(first), g.take(second)]), g.take(np.r_[first, second])
    for name in FamilyGeometry.__dataclass_fields__:
        assert _same_bits(getattr(joined, name), getattr(taken, name)), name
