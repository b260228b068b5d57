"""Batch solving: many (start, goal, length, r_min) queries at once.

The reachable sets come from the vectorised Chen et al. computation
(:func:`ccc_planner.reachability.reachable_intervals`) and the paths from one
vectorised search over the four terminal-circle families of every query
(:func:`ccc_planner.solver.solve_queries`), which is the very code
:func:`ccc_planner.solver.plan` runs for a single query -- so a batch gives
the same paths as planning each query alone.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import Trajectory
from .reachability import intervals_contain, length_intervals, reachable_intervals_and_pieces, snap_length
from .solver import _as_desired, _validate, plan, problem_scale, solve_queries

BatchResult = Trajectory | CCCPlannerError
#: Queries solved together: every query is solved independently of the others, so this only trades numpy
#: call overhead (small chunks) against cache misses on large temporaries (large chunks).
CHUNK = 256


def _parse(request: Mapping) -> tuple:
    if not isinstance(request, Mapping):
        raise InvalidInputError("request", request, "must be a mapping with start, goal, length")
    missing = [key for key in ("start", "goal", "length") if key not in request]
    if missing:
        raise InvalidInputError("request", dict(request), f"missing {', '.join(missing)}")
    return _validate(request["start"], request["goal"], request["length"], request.get("r_min", 1.0),
                     request.get("objective", "paper"))


def plan_batch(requests: Iterable[Mapping]) -> list[BatchResult]:
    """Plan every request; each result is a Trajectory or the error for that request.

    A request is a mapping ``{"start": [x, y, th], "goal": [x, y, th],
    "length": L, "r_min": R (default 1), "objective": "paper" (default) |
    "smoothest"}`` in metres and radians.  Bad or unreachable requests give
    an :class:`InvalidInputError` / :class:`UnreachableLengthError` in their
    slot; the batch itself never raises for one bad request.
    """
    requests = list(requests)
    results: list[BatchResult | None] = [None] * len(requests)
    parsed = {}
    for i, request in enumerate(requests):
        try:
            parsed[i] = _parse(request)
        except CCCPlannerError as error:
            results[i] = error
    paper = [i for i, p in parsed.items() if requests[i].get("objective", "paper") == "paper"]
    for i in parsed.keys() - set(paper):
        results[i] = _plan_one(*parsed[i], objective=requests[i]["objective"])
    if paper:
        _plan_paper(paper, parsed, results)
    return results  # type: ignore[return-value]


def _plan_one(start, goal, length, r_min, objective: str) -> BatchResult:
    try:
        return plan(start, goal, length, r_min, objective)
    except CCCPlannerError as error:
        return error


def _plan_paper(indices: list[int], parsed: dict, results: list) -> None:
    starts = np.array([parsed[i][0] for i in indices], dtype=float)
    goals = np.array([parsed[i][1] for i in indices], dtype=float)
    lengths = np.array([parsed[i][2] for i in indices], dtype=float)
    r_mins = np.array([parsed[i][3] for i in indices], dtype=float)
    reach, pieces = reachable_intervals_and_pieces(starts, goals, r_mins)
    keep = []
    targets = lengths.copy()
    for j, i in enumerate(indices):
        intervals = length_intervals(float(reach.l_m[j]), float(reach.l1[j]), float(reach.l2[j]),
                                     bool(reach.has_gap[j]), bool(reach.class_code[j] == 0), float(r_mins[j]))
        if intervals_contain(intervals, lengths[j], r_mins[j]):
            keep.append(j)
            targets[j] = snap_length(intervals, lengths[j])
        else:
            results[i] = UnreachableLengthError(lengths[j], intervals)
    keep_arr = np.array(keep, dtype=int)
    paths: list = []
    for lo in range(0, keep_arr.size, CHUNK):  # per-query independent: chunks keep the arrays in cache
        part = keep_arr[lo:lo + CHUNK]
        paths += solve_queries(starts[part], goals[part], targets[part], r_mins[part], pieces[:, :, part])
    for j, path in zip(keep_arr, paths):
        i = indices[j]
        scale = problem_scale(parsed[i][0], parsed[i][1], lengths[j], r_mins[j])
        results[i] = _as_desired(path, float(lengths[j])) if path is not None else PlanningFailure(
            f"no CCC path of length {lengths[j]!r} found (scale {scale:.3g} m) although reachable")
