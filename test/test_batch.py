"""plan_batch in worker processes: the same results as in this process, errors that survive the trip,
a fallback when the workers fail, and refused worker counts."""

from __future__ import annotations

import math
import pickle
import warnings
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest
from test_solver import EX1_A, ORIGIN, _random_request
from validator import assert_valid_path

from ccc_planner import batch
from ccc_planner.batch import plan_batch
from ccc_planner.errors import InvalidInputError, PlanningFailure, UnreachableLengthError
from ccc_planner.geometry import Trajectory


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
