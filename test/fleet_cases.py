"""Random fleets and an independent oracle for fleet arrival (issue 12), shared by test/test_fleet.py and
bench/fleet_bench.py.

Units: metres, radians, seconds, m/s.  The oracle does not use ccc_planner.fleet or ccc_planner.time_sets:
each vehicle's arrival-time set comes from ``reachable_lengths(...).intervals`` (lengths / speed - offset),
the sets are intersected pairwise as closed intervals, and a brute-force scan of a time grid checks that no
feasible time lies before the answer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from cases import N_UNIFORMS, PAIR_KINDS

from ccc_planner import reachable_lengths

EX1_START, EX1_GOAL = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0)  # the paper's Example 1: class Oc, a gap
#: Pair kinds of random fleets: cases.py's generators plus "oc_gap" (Example 1 moved, turned and scaled).
FLEET_PAIR_KINDS = ("random", "random", "random", "oc_gap", "oc_gap", "coincident", "on_start_circle",
                    "straight_ahead", "centre_4r", "word_endpoint", "heading_wrap", "close_pair", "equal")


def _oc_gap_pair(rng: np.random.Generator) -> tuple[tuple, tuple, float]:
    r = float(rng.uniform(0.5, 2.0))
    angle, dx, dy = float(rng.uniform(-math.pi, math.pi)), *rng.uniform(-10.0, 10.0, 2).tolist()
    c, s = math.cos(angle), math.sin(angle)

    def moved(p: Sequence[float]) -> tuple[float, float, float]:
        x, y = r * p[0], r * p[1]
        return (c * x - s * y + dx, s * x + c * y + dy, p[2] + angle)

    return moved(EX1_START), moved(EX1_GOAL), r


def random_fleet(rng: np.random.Generator, size: int | None = None, kinds: Sequence[str] = FLEET_PAIR_KINDS
                 ) -> list[dict]:
    """A fleet of ``size`` (default 2-20) vehicles as plan_fleet mappings: mixed pair kinds, offsets (half of
    the fleets), different speeds and radii, repeated vehicles (kind "equal")."""
    n = int(rng.integers(2, 21)) if size is None else size
    with_offsets = rng.random() < 0.5
    fleet: list[dict] = []
    for i in range(n):
        kind = str(rng.choice(kinds))
        if kind == "equal" and fleet:
            vehicle = dict(fleet[int(rng.integers(0, len(fleet)))])
        else:
            if kind == "oc_gap":
                start, goal, r = _oc_gap_pair(rng)
            else:
                start, goal, r = PAIR_KINDS["random" if kind == "equal" else kind](rng.random(N_UNIFORMS).tolist())
            vehicle = {"start": list(start), "goal": list(goal), "r_min": float(r),
                       "speed": float(rng.choice([1.0, rng.uniform(0.5, 4.0)]))}
            if with_offsets:
                vehicle["offset"] = float(rng.choice([0.0, rng.uniform(-3.0, 3.0)]))
        vehicle["id"] = f"v{i}"
        fleet.append(vehicle)
    return fleet


def vehicle_times(vehicle: dict) -> list[tuple[float, float]]:
    """The vehicle's feasible common times T (seconds): its reachable lengths / speed - offset."""
    v, d = vehicle.get("speed", 1.0), vehicle.get("offset", 0.0)
    reach = reachable_lengths(vehicle["start"], vehicle["goal"], vehicle.get("r_min", 1.0))
    return [(lo / v - d, hi / v - d if math.isfinite(hi) else math.inf) for lo, hi in reach.intervals]


def intersect(a: Sequence[tuple[float, float]], b: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Intersection of two unions of closed intervals."""
    out = [(max(lo1, lo2), min(hi1, hi2)) for lo1, hi1 in a for lo2, hi2 in b]
    return sorted((lo, hi) for lo, hi in out if lo <= hi)


def oracle_feasible(fleet: Sequence[dict], earliest: float = -math.inf, latest: float = math.inf
                    ) -> list[tuple[float, float]]:
    """F within [earliest, latest], by pairwise intersection."""
    feasible = [(earliest, latest)]
    for vehicle in fleet:
        feasible = intersect(feasible, vehicle_times(vehicle))
    return feasible


def oracle_time(feasible: Sequence[tuple[float, float]], desired: float | None) -> float | None:
    """The expected T: the earliest feasible time, or the feasible time nearest to ``desired`` (ties: later)."""
    if not feasible:
        return None
    if desired is None:
        return feasible[0][0]
    points = [min(max(desired, lo), hi) for lo, hi in feasible]
    return min(points, key=lambda t: (abs(t - desired), -t))


def brute_force_earlier(fleet: Sequence[dict], earliest: float, arrival: float, step: float = 1e-4) -> float | None:
    """A grid time in ``[earliest, arrival)`` (step ``step`` s) where every vehicle's length ``v (t + d)`` lies
    in its reachable set (exact membership), ignoring times within 1e-9 (relative) of ``arrival``; or None.
    The grid starts where the latest vehicle can first arrive (before that it fails that vehicle's set)."""
    stop = arrival - 1e-9 * max(1.0, abs(arrival))
    earliest = max([earliest, *(vehicle_times(vehicle)[0][0] for vehicle in fleet)])
    times = earliest + step * np.arange(max(0, int(math.ceil((stop - earliest) / step))))
    times = times[times < stop]
    for vehicle in fleet:
        if times.size == 0:
            return None
        v, d = vehicle.get("speed", 1.0), vehicle.get("offset", 0.0)
        lengths = v * (times + d)
        reach = reachable_lengths(vehicle["start"], vehicle["goal"], vehicle.get("r_min", 1.0))
        inside = np.zeros(times.size, dtype=bool)
        for lo, hi in reach.intervals:
            inside |= (lengths >= lo) & (lengths <= hi)
        times = times[inside]
    return float(times[0]) if times.size else None


def close(a: float, b: float, rel: float = 1e-9) -> bool:
    """``a`` and ``b`` equal within ``rel`` relative to max(1, |a|, |b|) (both inf counts as equal)."""
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def same_intervals(a: Sequence[tuple[float, float]], b: Sequence[tuple[float, float]], rel: float = 1e-9) -> bool:
    """Two interval lists equal end by end within ``rel``."""
    return len(a) == len(b) and all(close(x[0], y[0], rel) and close(x[1], y[1], rel) for x, y in zip(a, b))


def check_fleet(fleet: Sequence[dict], earliest: float = 0.0, latest: float | None = None,
                desired: float | None = None, objective: str = "paper", brute_force: bool = True,
                planner=None) -> list[str]:
    """Problems of ``plan_fleet`` (or ``planner``, same signature) on one fleet against the oracle (empty: ok)."""
    from validator import check_path

    from ccc_planner.fleet import InfeasibleArrivalError, plan_fleet

    planner = planner or plan_fleet
    hi = math.inf if latest is None else latest
    everywhere = oracle_feasible(fleet)
    expected_set = oracle_feasible(fleet, earliest, hi)
    expected = oracle_time(expected_set, desired)
    try:
        result = planner(fleet, earliest=earliest, latest=latest, desired_time=desired, objective=objective)
    except InfeasibleArrivalError as exc:
        problems = [] if expected is None else [f"refused, but the oracle has T = {expected!r}"]
        if not same_intervals(exc.feasible_times, everywhere):
            problems.append(f"refusal carries F = {exc.feasible_times}, oracle {everywhere}")
        return problems
    if expected is None:
        return [f"planned T = {result.arrival_time!r}, but the oracle finds no feasible time in the window"]
    problems = []
    if not close(result.arrival_time, expected):
        problems.append(f"T = {result.arrival_time!r}, oracle {expected!r}")
    if not same_intervals(result.feasible_times, expected_set):
        problems.append(f"F = {result.feasible_times}, oracle {expected_set}")
    if desired is not None and result.desired_time_met != (result.arrival_time == desired):
        problems.append(f"desired_time_met = {result.desired_time_met} for T = {result.arrival_time!r}")
    if brute_force and desired is None:
        earlier = brute_force_earlier(fleet, earliest, result.arrival_time)
        if earlier is not None:
            problems.append(f"brute force finds the earlier feasible time {earlier!r} < T = {result.arrival_time!r}")
    for vehicle, path, when in zip(fleet, result.paths, result.arrival_times):
        v, d = vehicle.get("speed", 1.0), vehicle.get("offset", 0.0)
        length = v * (result.arrival_time + d)
        if not close(when, result.arrival_time + d, 1e-12):
            problems.append(f"{vehicle['id']}: arrival time {when!r} != T + offset")
        if not close(path.desired_length, length) or not close(path.length, length):
            problems.append(f"{vehicle['id']}: length {path.length!r} (desired {path.desired_length!r}), "
                            f"v (T + d) = {length!r}")
        problems += [f"{vehicle['id']}: {p}" for p in check_path(path, vehicle["start"], vehicle["goal"], length,
                                                                   vehicle.get("r_min", 1.0))]
    return problems
