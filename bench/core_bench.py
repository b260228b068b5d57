#!/usr/bin/env python3
"""Benchmarks of the planning core (no ROS): single-solve latency, batch throughput, Dubins shortest paths, profile.

All times are wall-clock (``time.perf_counter``) on one core of this machine; latencies in milliseconds,
throughputs in solves (or pairs) per second. Cases come from ``test/cases.py`` and are deterministic.
Every path the latency benchmark gets is also checked with ``test/validator.py`` (outside the timed region);
invalid paths and exceptions are counted and reported, never hidden.

    python bench/core_bench.py [--quick] [--profile]      # or through bench/run.py
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import pstats
import sys
import time
import warnings
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT / "test", ROOT):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402
from cases import Case, random_pose_arrays, reachable_cases  # noqa: E402
from validator import check_path  # noqa: E402

from ccc_planner import plan, shortest_path  # noqa: E402
from ccc_planner.dubins import shortest_lengths  # noqa: E402
from ccc_planner.reachability import reachable_intervals  # noqa: E402

#: Longest a batch benchmark may run (s); a larger batch is skipped and its time projected instead.
BATCH_TIME_BUDGET = 120.0


def _percentiles_ms(seconds: list[float]) -> dict[str, float]:
    a = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max()),
            "mean_ms": float(a.mean())}


def single_solve(cases: list[Case], objective: str) -> dict[str, Any]:
    """Latency of ``plan`` per case (ms): median, p99, max over ``cases``, plus per length mode.

    Each path is validated after its timed call; failures are counted under ``invalid`` / ``errors``.
    """
    times: list[float] = []
    by_mode: dict[str, list[float]] = {}
    invalid, errors = 0, 0
    examples: list[str] = []
    plan(cases[0].start, cases[0].goal, cases[0].length, cases[0].r_min, objective)  # warm-up (imports, caches)
    for c in cases:
        t0 = time.perf_counter()
        try:
            traj = plan(c.start, c.goal, c.length, c.r_min, objective)
        except Exception as exc:  # noqa: BLE001 - counted and reported
            dt = time.perf_counter() - t0
            errors += 1
            if len(examples) < 5:
                examples.append(f"{c.call_repr()[:-1]}, objective={objective!r}): {type(exc).__name__}")
        else:
            dt = time.perf_counter() - t0
            if check_path(traj, c.start, c.goal, c.length, c.r_min):
                invalid += 1
                if len(examples) < 5:
                    examples.append(f"{c.call_repr()}: invalid path")
        times.append(dt)
        by_mode.setdefault(c.mode, []).append(dt)
    out: dict[str, Any] = {"n": len(cases), "objective": objective, **_percentiles_ms(times),
                           "invalid": invalid, "errors": errors, "failure_examples": examples}
    out["by_mode"] = {m: {"n": len(v), **_percentiles_ms(v)} for m, v in sorted(by_mode.items())}
    return out


def batch_requests(n: int, seed: int = 3) -> list[dict[str, Any]]:
    """``n`` reachable requests for ``plan_batch``: lengths l_m + U(0, 4 pi r_min), moved out of any gap."""
    starts, goals, r = random_pose_arrays(n, seed)
    reach = reachable_intervals(starts, goals, r)
    rng = np.random.default_rng(seed + 1)
    length = reach.l_m + rng.uniform(0.0, 4.0 * math.pi * r)
    in_gap = reach.has_gap & (length > reach.l1) & (length < reach.l2)
    length = np.where(in_gap, reach.l2 + (length - reach.l1), length)
    return [{"start": a, "goal": b, "length": L, "r_min": radius, "objective": "paper"}  # plain floats, as from JSON
            for a, b, L, radius in zip(starts.tolist(), goals.tolist(), length.tolist(), r.tolist())]


def batch_throughput(sizes: list[int], budget: float = BATCH_TIME_BUDGET) -> dict[str, Any]:
    """Solves per second of ``plan_batch`` for each batch size, in this process (``workers=1``) and in one
    worker process per available CPU (after a warm-up batch that starts them; its time is reported as
    ``pool_start_s``); sizes projected past ``budget`` s are skipped."""
    try:
        from ccc_planner.batch import PROCESS_CHUNK, available_cpus, plan_batch
    except ImportError as exc:
        return {"available": False, "reason": f"ccc_planner.batch: {exc}"}
    out: dict[str, Any] = {"available": True, "runs": []}
    cpus = available_cpus()
    for workers in ([1, cpus] if cpus > 1 else [1]):
        if workers > 1:
            t0 = time.perf_counter()
            plan_batch(batch_requests(2 * PROCESS_CHUNK * workers, seed=4), workers=workers)  # two tasks each
            out["pool_start_s"] = time.perf_counter() - t0
        rate = None
        for n in sizes:
            if rate is not None and n / rate > budget:
                reason = f"projected {n / rate:.0f} s > budget {budget:.0f} s at the measured rate"
                out["runs"].append({"n": n, "workers": workers, "skipped": True, "projected_s": n / rate,
                                    "reason": reason})
                continue
            requests = batch_requests(n)
            t0 = time.perf_counter()
            results = plan_batch(requests, workers=workers)
            dt = time.perf_counter() - t0
            rate = n / dt
            failures = sum(isinstance(x, Exception) for x in results)
            sample = [i for i in range(0, n, max(1, n // 200))]
            invalid = sum(bool(check_path(results[i], *(requests[i][f] for f in ("start", "goal", "length", "r_min"))))
                          for i in sample if not isinstance(results[i], Exception))
            out["runs"].append({"n": n, "workers": workers, "seconds": dt, "solves_per_s": rate,
                                "exceptions": failures, "validated_sample": len(sample), "invalid_in_sample": invalid})
    return out


class _Ompl:
    """OMPL 2.0.1 DubinsStateSpace distances (m), one space per radius; per-pair Python calls."""

    def __init__(self) -> None:
        from ompl import base as ob

        self._ob = ob
        self._spaces: dict[float, tuple[Any, Any, Any]] = {}

    def length(self, p: np.ndarray, q: np.ndarray, r: float) -> float:
        if r not in self._spaces:
            space = self._ob.DubinsStateSpace(float(r))
            self._spaces[r] = (space, space.allocState(), space.allocState())
        space, s1, s2 = self._spaces[r]
        s1.setX(float(p[0]))
        s1.setY(float(p[1]))
        s1.setYaw(float(p[2]))
        s2.setX(float(q[0]))
        s2.setY(float(q[1]))
        s2.setYaw(float(q[2]))
        return space.distance(s1, s2)


def _median_time(run: Any, n: int, repeats: int = 5) -> tuple[Any, float]:
    """``run()``'s result and the median over ``repeats`` runs of its time per item (s; ``n`` items a run):
    one run of 0.1 s moved by +-30 % with what else the machine did."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        times.append((time.perf_counter() - t0) / n)
    return result, float(np.median(times))


def shortest_path_times(n_vec: int, n_single: int) -> dict[str, Any]:
    """Time per Dubins shortest path (us, the median of 5 runs each): ours vectorised, ours single, OMPL
    (same pairs, same run).

    OMPL pairs all share one radius (one state space), as OMPL users would; ours get the same radius too.
    """
    starts, goals, _ = random_pose_arrays(n_vec, seed=5)
    r = 1.0
    shortest_lengths(starts[:100], goals[:100], r)  # warm-up
    vec, t_vec = _median_time(lambda: shortest_lengths(starts, goals, r), n_vec)
    single, t_single = _median_time(
        lambda: [shortest_path(tuple(starts[i]), tuple(goals[i]), r).length for i in range(n_single)], n_single)
    out: dict[str, Any] = {"n_vectorised": n_vec, "n_single": n_single, "r_min": r,
                           "ours_vectorised_us": t_vec * 1e6, "ours_single_us": t_single * 1e6,
                           "max_abs_diff_single_vs_vectorised_m":
                               float(np.max(np.abs(np.array(single) - vec[:n_single])))}
    try:
        ompl = _Ompl()
    except ImportError as exc:
        out["ompl"] = f"unavailable: {exc}"
        return out
    ompl.length(starts[0], goals[0], r)
    ref, t_ompl = _median_time(lambda: [ompl.length(starts[i], goals[i], r) for i in range(n_single)], n_single)
    out.update(ompl_us=t_ompl * 1e6, ratio_vectorised_over_ompl=t_vec / t_ompl,
               ratio_single_over_ompl=t_single / t_ompl,
               max_abs_diff_vs_ompl_m=float(np.max(np.abs(np.array(ref) - vec[:n_single]))))
    return out


def profile_solve(cases: list[Case], top: int = 15) -> dict[str, Any]:
    """cProfile of ``plan`` over ``cases``: the ``top`` functions by own time and by cumulative time."""
    prof = cProfile.Profile()
    prof.enable()
    for c in cases:
        try:
            plan(c.start, c.goal, c.length, c.r_min)
        except Exception:  # noqa: BLE001,S110 - failures are reported by the latency benchmark
            pass
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt  # type: ignore[attr-defined]

    def rows(key: str) -> list[dict[str, Any]]:
        entries = []
        for (file, line, func), (_cc, nc, tt, ct, _) in stats.stats.items():  # type: ignore[attr-defined]
            entries.append({"function": f"{Path(file).name}:{line}({func})", "calls": nc, "tottime_s": tt,
                            "cumtime_s": ct, "tottime_pct": 100 * tt / total, "cumtime_pct": 100 * ct / total})
        return sorted(entries, key=lambda e: -e[key])[:top]

    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    return {"n": len(cases), "total_s": total, "per_solve_ms": 1e3 * total / max(1, len(cases)),
            "by_tottime": rows("tottime_s"), "by_cumtime": rows("cumtime_s"), "text": buf.getvalue()}


def run(quick: bool = False, profile: bool = True, full_batch: bool = False) -> dict[str, Any]:
    """All core benchmarks; returns a JSON-ready dict (see ``bench/run.py`` for the table)."""
    warnings.simplefilter("ignore", RuntimeWarning)
    n_paper, n_smooth = (300, 300) if quick else (2000, 2000)
    out: dict[str, Any] = {"quick": quick}
    t0 = time.perf_counter()
    paper_cases = reachable_cases(n_paper, seed=101)
    smooth_cases = reachable_cases(n_smooth, seed=202)
    out["case_generation_s"] = time.perf_counter() - t0
    print(f"[core] single solve, objective paper, {n_paper} cases ...", file=sys.stderr, flush=True)
    out["single_paper"] = single_solve(paper_cases, "paper")
    print(f"[core] single solve, objective smoothest, {n_smooth} cases ...", file=sys.stderr, flush=True)
    out["single_smoothest"] = single_solve(smooth_cases, "smoothest")
    sizes = [1000, 10_000] if quick else [10_000, 100_000]
    print(f"[core] plan_batch throughput, sizes {sizes} ...", file=sys.stderr, flush=True)
    out["batch"] = batch_throughput(sizes, budget=math.inf if full_batch else BATCH_TIME_BUDGET)
    print("[core] Dubins shortest paths vs OMPL ...", file=sys.stderr, flush=True)
    out["shortest"] = shortest_path_times(20_000 if quick else 100_000, 2000 if quick else 10_000)
    if profile:
        print("[core] cProfile of plan() ...", file=sys.stderr, flush=True)
        out["profile"] = profile_solve(paper_cases[: 100 if quick else 400])
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--full-batch", action="store_true", help="run every batch size whatever its projected time")
    a = ap.parse_args()
    res = run(a.quick, not a.no_profile, a.full_batch)
    if "profile" in res:
        print(res["profile"]["text"])
    print(json.dumps({k: v for k, v in res.items() if k != "profile"}, indent=1, default=str))
