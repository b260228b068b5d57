#!/usr/bin/env python3
"""Fleet arrival benchmarks and the 10^4-fleet exactness run (issue 12).

    python bench/fleet_bench.py                 # speed: 10 and 1 000 vehicles, 10^4-vehicle intersection,
                                                # plan_batch of 10^5 queries on a 2-worker Dask LocalCluster
    python bench/fleet_bench.py --quick         # smaller runs
    python bench/fleet_bench.py --acceptance 10000 [--seed S]   # exactness against the independent oracle

Speed numbers are wall-clock medians in one process (other load on the machine shows up in them).  The
acceptance run plans random fleets of 2-20 vehicles (test/fleet_cases.py: mixed classes, Oc gaps, equal and
coincident poses, offsets, speeds, radii; windows, desired times, both objectives) and checks each against
the oracle: T and F as a pairwise interval intersection of ``reachable_lengths`` sets (1e-9 relative), no
earlier feasible time on a 1e-4 s grid, every path through test/validator.py with length v (T + d).
``bench/run.py`` adds the speed rows to ``make bench``.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT / "test", ROOT):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402
from fleet_cases import check_fleet, random_fleet  # noqa: E402

from ccc_planner import fleet as fleet_module  # noqa: E402
from ccc_planner import separation, time_sets  # noqa: E402
from ccc_planner.batch import plan_batch  # noqa: E402
from ccc_planner.fleet import plan_fleet  # noqa: E402

KINDS = ("random", "random", "oc_gap")


#: CPU-time medians (ms) of the last speed run, by metric: on a loaded machine they show what wall-clock
#: hides (this process waiting for a core).
CPU_MS: dict[str, float] = {}


def _median_ms(fn, runs: int, name: str | None = None) -> float:
    """Median wall-clock time of ``fn()`` in ms (and its CPU time into ``CPU_MS[name]``)."""
    wall, cpu = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    if name:
        CPU_MS[name] = 1e3 * statistics.median(cpu)
    return 1e3 * statistics.median(wall)


def _fleet(size: int, seed: int, box: float = 1.0) -> list[dict]:
    """A fleet of ``size`` vehicles; ``box`` spreads the poses (metres factor) so large fleets are not packed."""
    fleet = random_fleet(np.random.default_rng(seed), size=size, kinds=KINDS)
    for vehicle in fleet:
        vehicle.pop("offset", None)
        for key in ("start", "goal"):
            x, y, th = vehicle[key]
            vehicle[key] = [box * x, box * y, th]
    return fleet


def speed(quick: bool) -> dict[str, Any]:
    """Medians (ms) of plan_fleet on 10 and 1 000 vehicles (with and without the separation) and of the
    reachable-set intersection of 10^4 vehicles (sets and F from validated arrays)."""
    out: dict[str, Any] = {}
    small = [_fleet(10, seed) for seed in range(20)]
    for fleet in small:
        plan_fleet(fleet)  # first calls (imports, lazily built tables) are not timed
    runs = 3 if quick else 10
    for name, options in (("fleet10", {}), ("fleet10_no_separation", {"resolution": None})):
        wall, cpu = [], []
        for fleet in small:
            wall.append(_median_ms(lambda f=fleet, o=options: plan_fleet(f, **o), runs, name))
            cpu.append(CPU_MS[name])
        out[f"{name}_ms"], out[f"{name}_cpu_ms"] = statistics.median(wall), statistics.median(cpu)
    big = _fleet(1000, 1, box=3.0)
    runs = 2 if quick else 5
    out["fleet1000_ms"] = _median_ms(lambda: plan_fleet(big), runs, "fleet1000")
    out["fleet1000_no_separation_ms"] = _median_ms(lambda: plan_fleet(big, resolution=None), runs,
                                                   "fleet1000_no_separation")
    result = plan_fleet(big, resolution=None)
    out["fleet1000_separation_only_ms"] = _median_ms(
        lambda: separation.min_separation(result.paths, result.speeds, result.arrival_times), runs,
        "fleet1000_separation_only")
    out["fleet1000_separation_samples"] = int(max(result.arrival_times) / (separation.SEPARATION_RESOLUTION
                                                                           / max(result.speeds))) + 1
    vehicles = _fleet(10_000, 2, box=10.0)
    columns = fleet_module.FleetColumns(vehicles)  # validated arrays: the validation is timed apart

    def intersect() -> tuple:
        first, gap_lo, gap_hi, has_gap = fleet_module.vehicle_time_sets(
            columns.starts, columns.goals, columns.r_mins, columns.speeds, columns.offsets)
        return time_sets.common_times(first, gap_lo[has_gap], gap_hi[has_gap])

    out["intersection10k_ms"] = _median_ms(intersect, runs, "intersection10k")
    out["intersection10k_with_validation_ms"] = _median_ms(
        lambda: fleet_module.feasible_arrival_times(vehicles), 2 if quick else 3)
    out["cpu_ms"] = dict(CPU_MS)
    out["loadavg_after"] = list(os.getloadavg())
    return out


def dask_batch(quick: bool) -> dict[str, Any]:
    """10^5 (quick: 10^4) plan_batch queries in one process and on a 2-worker LocalCluster: solves/s and
    whether the results are identical (to_dict, error types and messages)."""
    try:
        import distributed
    except ImportError as exc:
        return {"available": False, "reason": f"distributed not installed ({exc})"}
    n = 10_000 if quick else 100_000
    rng = np.random.default_rng(3)
    starts, goals = rng.uniform(-10, 10, (n, 3)), rng.uniform(-10, 10, (n, 3))
    lengths = rng.uniform(0.0, 45.0, n)
    requests = [{"start": a, "goal": b, "length": length} for a, b, length in
                zip(starts.tolist(), goals.tolist(), lengths.tolist())]
    t0 = time.perf_counter()
    here = plan_batch(requests)
    one_process = time.perf_counter() - t0
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None)
    try:
        with distributed.Client(cluster) as client:
            plan_batch(requests[:2048], client=client)  # workers import ccc_planner once
            t0 = time.perf_counter()
            there = plan_batch(requests, client=client)
            on_cluster = time.perf_counter() - t0
    finally:
        cluster.close()
    differ = sum(1 for a, b in zip(here, there)
                 if (a.to_dict() != b.to_dict() if not isinstance(a, Exception)
                     else (type(a) is not type(b) or str(a) != str(b))))
    return {"available": True, "n": n, "one_process_solves_per_s": n / one_process,
            "cluster_solves_per_s": n / on_cluster, "one_process_s": one_process, "cluster_s": on_cluster,
            "different_results": differ, "errors": sum(isinstance(a, Exception) for a in here)}


def acceptance(count: int, seed: int) -> dict[str, Any]:
    """``count`` random fleets of 2-20 vehicles against the oracle (brute force on every fleet)."""
    rng = np.random.default_rng(seed)
    planner = functools.partial(plan_fleet, resolution=None)  # the separation is not part of exactness
    failures, modes, vehicles = [], {"plain": 0, "window": 0, "desired": 0, "smoothest": 0}, 0
    t0 = time.perf_counter()
    for number in range(count):
        fleet = random_fleet(rng)
        vehicles += len(fleet)
        mode = rng.random()
        options: dict[str, Any] = {}
        if mode < 0.15:
            earliest = float(rng.uniform(0.0, 30.0))
            options = {"earliest": earliest, "latest": earliest + float(rng.choice([0.0, rng.uniform(0.0, 3.0)]))}
            modes["window"] += 1
        elif mode < 0.35:
            options = {"desired": float(rng.uniform(0.0, 40.0))}
            modes["desired"] += 1
        elif mode < 0.45:
            options = {"objective": "smoothest"}
            modes["smoothest"] += 1
        else:
            modes["plain"] += 1
        problems = check_fleet(fleet, **options, planner=planner)
        if problems:
            failures.append({"fleet": number, "options": options, "problems": problems[:5], "vehicles": fleet})
        if (number + 1) % 1000 == 0:
            print(f"{number + 1} fleets, {len(failures)} failing, {time.perf_counter() - t0:.0f} s", file=sys.stderr,
                  flush=True)
    return {"fleets": count, "vehicles": vehicles, "seed": seed, "modes": modes, "failures": len(failures),
            "first_failures": failures[:5], "seconds": time.perf_counter() - t0}


def rows(result: dict[str, Any], row) -> list[dict]:
    """``make bench`` table rows (``row`` is bench/run.py's row constructor)."""
    s = result["speed"]
    cpu = s["cpu_ms"]
    out = [row("fleet of 10, plan_fleet median", "<= 5", s["fleet10_ms"], "ms", s["fleet10_ms"] <= 5.0,
               f"end to end with separation (CPU {s['fleet10_cpu_ms']:.2f} ms); "
               f"{s['fleet10_no_separation_ms']:.2f} ms without (CPU {s['fleet10_no_separation_cpu_ms']:.2f} ms)"),
           row("fleet of 1 000, plan_fleet median", "<= 150", s["fleet1000_ms"], "ms", s["fleet1000_ms"] <= 150.0,
               f"CPU {cpu['fleet1000']:.0f} ms; {s['fleet1000_no_separation_ms']:.0f} ms without separation "
               f"(CPU {cpu['fleet1000_no_separation']:.0f} ms); "
               f"separation alone {s['fleet1000_separation_only_ms']:.0f} ms over "
               f"{s['fleet1000_separation_samples']} sample times"),
           row("intersection of 10^4 vehicles' sets", "<= 100", s["intersection10k_ms"], "ms",
               s["intersection10k_ms"] <= 100.0,
               f"vectorised sets + F (CPU {cpu['intersection10k']:.0f} ms); "
               f"{s['intersection10k_with_validation_ms']:.0f} ms with input validation")]
    d = result["dask"]
    if not d.get("available"):
        out.append(row("plan_batch on Dask, 2 workers", "-", None, "solves/s", None, d.get("reason", "")))
    else:
        out.append(row(f"plan_batch {d['n']:.0e} queries, 1 process".replace("+0", ""), "-",
                       d["one_process_solves_per_s"], "solves/s", None, f"{d['one_process_s']:.1f} s"))
        out.append(row(f"plan_batch {d['n']:.0e} queries, Dask 2 workers".replace("+0", ""), "identical",
                       d["cluster_solves_per_s"], "solves/s", d["different_results"] == 0,
                       f"{d['cluster_s']:.1f} s; {d['different_results']} results differ; LocalCluster on loopback"))
    return out


def run(quick: bool) -> dict[str, Any]:
    """Speed and Dask results (what bench/run.py calls)."""
    return {"speed": speed(quick), "dask": dask_batch(quick)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--acceptance", type=int, metavar="N", help="check N random fleets against the oracle")
    ap.add_argument("--seed", type=int, default=20261216)
    ap.add_argument("--out", type=Path, help="write the results as JSON")
    args = ap.parse_args(argv)
    result = acceptance(args.acceptance, args.seed) if args.acceptance else run(args.quick)
    text = json.dumps(result, indent=1, default=str)
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0 if not result.get("failures") else 1


if __name__ == "__main__":
    sys.exit(main())
