#!/usr/bin/env python3
"""``make bench``: core and node benchmarks, a table of target / measured / PASS-MISS, and ``bench/results.json``.

    python bench/run.py              # everything (core ~2 min, node ~5 min on a 2-core machine)
    python bench/run.py --quick      # smoke run: few cases, small batches, 500 node requests
    python bench/run.py --only core  # or --only fleet (bench/fleet_bench.py), --only node
    python bench/run.py --full-batch # also run 10^5 batch queries when projected over the time budget

Core numbers: single-threaded wall-clock on this machine (other load on the machine shows up in them: the
``cpu`` line records the load average at the start). Node numbers: a separate ``ccc_planner_node`` process,
real DDS on loopback (see ``bench/node_bench.py``), in the ROS default configuration (rosidl's Python field
checks off), and once more with ``ROS_PYTHON_CHECK_FIELDS=1`` as the tests run. Targets are from the
benchmarks issue.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ccc_planner import native

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

DEFAULT_OUT = HERE / "results.json"


def _row(name: str, target: str, measured: float | None, unit: str, ok: bool | None, note: str = "") -> dict:
    return {"metric": name, "target": target, "measured": measured, "unit": unit,
            "status": "n/a" if ok is None else ("PASS" if ok else "MISS"), "note": note}


def core_rows(core: dict[str, Any]) -> list[dict]:
    """Table rows of the core benchmark results."""
    rows = []
    sp = core["single_paper"]
    note = f"{sp['n']} cases; {sp['invalid']} invalid, {sp['errors']} exceptions"
    rows.append(_row("solve paper median", "<= 0.5", sp["median_ms"], "ms", sp["median_ms"] <= 0.5, note))
    rows.append(_row("solve paper p99", "<= 2", sp["p99_ms"], "ms", sp["p99_ms"] <= 2.0))
    rows.append(_row("solve paper max", "-", sp["max_ms"], "ms", None))
    ss = core["single_smoothest"]
    note = f"{ss['n']} cases; {ss['invalid']} invalid, {ss['errors']} exceptions"
    rows.append(_row("solve smoothest median", "<= 0.5", ss["median_ms"], "ms", ss["median_ms"] <= 0.5, note))
    rows.append(_row("solve smoothest p99", "<= 2", ss["p99_ms"], "ms", ss["p99_ms"] <= 2.0))
    rows.append(_row("solve smoothest max", "-", ss["max_ms"], "ms", None))
    batch = core["batch"]
    if not batch.get("available"):
        rows.append(_row("plan_batch throughput", ">= 20000", None, "solves/s", None, batch.get("reason", "")))
    else:
        for run in batch["runs"]:
            workers = run.get("workers", 1)
            name = f"plan_batch {run['n']:.0e} queries".replace("+0", "") + (
                ", 1 process" if workers == 1 else f", {workers} worker processes")
            if run.get("skipped"):
                rows.append(_row(name, ">= 20000", None, "solves/s", None, run["reason"]))
            else:
                start = f"; pool start-up {batch['pool_start_s']:.2f} s before" if workers > 1 else ""
                rows.append(_row(name, ">= 20000", run["solves_per_s"], "solves/s", run["solves_per_s"] >= 20000,
                                 f"{run['seconds']:.1f} s, {run['exceptions']} exceptions, "
                                 f"{run['invalid_in_sample']}/{run['validated_sample']} sampled paths invalid{start}"))
    sh = core["shortest"]
    rows.append(_row("Dubins shortest, ours vectorised", "-", sh["ours_vectorised_us"], "us/pair", None,
                     f"{sh['n_vectorised']} pairs"))
    rows.append(_row("Dubins shortest, ours single", "-", sh["ours_single_us"], "us/pair", None,
                     f"{sh['n_single']} pairs"))
    if "ompl_us" in sh:
        rows.append(_row("Dubins shortest, OMPL 2.0.1", "-", sh["ompl_us"], "us/pair", None,
                         f"per-pair Python calls; max |ours - OMPL| {sh['max_abs_diff_vs_ompl_m']:.1e} m"))
        rows.append(_row("  ratio ours vectorised / OMPL", "-", sh["ratio_vectorised_over_ompl"], "x", None))
        rows.append(_row("  ratio ours single / OMPL", "-", sh["ratio_single_over_ompl"], "x", None))
    return rows


def node_bench_process(quick: bool, field_checks: bool, requests: int | None = None) -> dict[str, Any]:
    """``bench/node_bench.py`` in its own process (node and subscriber), with rosidl's Python field checks
    on (``ROS_PYTHON_CHECK_FIELDS=1``, as the tests run) or off (unset: the ROS default). The setting is
    read when message modules are imported, so each configuration needs a fresh process."""
    env = dict(os.environ)
    if field_checks:
        env["ROS_PYTHON_CHECK_FIELDS"] = "1"
    else:
        env.pop("ROS_PYTHON_CHECK_FIELDS", None)
    cmd = [sys.executable, str(HERE / "node_bench.py")] + (["--quick"] if quick else [])
    cmd += ["--requests", str(requests)] if requests else []
    done = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, text=True, check=True)
    return json.loads(done.stdout)


def node_rows(node: dict[str, Any], checked: dict[str, Any] | None = None) -> list[dict]:
    """Table rows of the node benchmark results (``checked``: the run with rosidl field checks on)."""
    lat = node["latency"]
    rows = [
        _row("node latency median", "<= 5", lat["median_ms"], "ms", lat["median_ms"] <= 5.0,
             f"{lat['n']} requests, {lat['timeouts']} timeouts; ROS default (no Python field checks)"),
        _row("node latency p99", "<= 20", lat["p99_ms"], "ms", lat["p99_ms"] <= 20.0),
    ]
    raw = node.get("latency_serialized")
    if raw:
        rows += [
            _row("node latency median, serialized path", "<= 5", raw["median_ms"], "ms", raw["median_ms"] <= 5.0,
                 "the same requests: arrival of the path's bytes, before the Python subscriber deserializes them"),
            _row("node latency p99, serialized path", "<= 20", raw["p99_ms"], "ms", raw["p99_ms"] <= 20.0),
        ]
    if checked:
        lat, raw = checked["latency"], checked["latency_serialized"]
        note = f"{lat['n']} requests with ROS_PYTHON_CHECK_FIELDS=1 (as in the tests), node and subscriber"
        rows += [
            _row("node latency median, field checks on", "<= 5", lat["median_ms"], "ms", lat["median_ms"] <= 5.0,
                 note),
            _row("node latency p99, field checks on", "<= 20", lat["p99_ms"], "ms", lat["p99_ms"] <= 20.0),
            _row("node latency median, field checks on, serialized", "<= 5", raw["median_ms"], "ms",
                 raw["median_ms"] <= 5.0),
        ]
    for t in node["throughput"]:
        rows.append(_row(f"node at {t['rate_per_s']} req/s: answered", "-", t["answered"], f"of {t['sent']}", None,
                         f"superseded {t['superseded']}, {t['answered_per_s']:.0f} answers/s, "
                         f"last request answered: {t['last_answered']}"))
    mem = node["memory"]
    rows.append(_row(f"node RSS growth over {mem['requests']} requests", "< 5", mem["growth_mb"], "MB",
                     mem["growth_mb"] < 5.0, f"{mem['rss_before_mb']:.1f} -> {mem['rss_after_mb']:.1f} MB"))
    rows += arrival_rows(node.get("arrival", {}))
    memory = node.get("arrive_memory", {})
    if "growth_mb" in memory:
        rows.append(_row(f"node RSS growth over {memory['goals']} ~/arrive goals", "< 5", memory["growth_mb"], "MB",
                         memory["growth_mb"] < 5.0 and memory["node_alive"],
                         f"after {memory['warmup']} warm-up goals: {memory['rss_after_warmup_mb']:.1f} -> "
                         f"{memory['rss_after_mb']:.1f} MB; {memory['answered']} results {memory['results']} "
                         "(0 NONE, 8 CANCELED, 9 PREEMPTED)"))
    return rows


def arrival_rows(arrival: dict[str, Any]) -> list[dict]:
    """Rows of ``node_bench.run_arrival`` (issue 13 asks to report them; no target): odometry -> replanned
    Path latency and the ``~/arrive`` feedback rate."""
    latency, feedback = arrival.get("replan_latency"), arrival.get("feedback")
    if not latency or not feedback:
        return [_row("odometry -> replanned Path", "-", None, "", None, str(arrival.get("error", "not run")))]
    note = (f"{latency['n']} replans at {arrival['odometry_hz']:g} Hz odometry, replan_period "
            f"{arrival['replan_period_s']:g} s; {latency.get('unmatched', 0)} unmatched")
    return [
        _row("odometry -> replanned Path median", "-", latency["median_ms"], "ms", None, note),
        _row("odometry -> replanned Path p99", "-", latency["p99_ms"], "ms", None),
        _row("~/arrive feedback rate", "<= 10", feedback["rate_hz"], "Hz", feedback["rate_hz"] <= 10.0 * 1.01,
             f"feedback_rate 10 Hz; {feedback['messages']} messages in {feedback['seconds']:.1f} s"),
    ]


def _fmt(v: float | None) -> str:
    if v is None:
        return "-"
    if isinstance(v, int):
        return str(v)
    return f"{v:.3g}" if abs(v) < 1e4 else f"{v:,.0f}"


def print_table(rows: list[dict]) -> None:
    """Print the rows as a fixed-width table."""
    print(f"\n{'metric':<40} {'target':>10} {'measured':>10} {'unit':<10} {'':<5} note")
    print("-" * 118)
    for r in rows:
        print(f"{r['metric']:<40} {r['target']:>10} {_fmt(r['measured']):>10} {r['unit']:<10} {r['status']:<5} "
              f"{r['note']}")


def main(argv: list[str] | None = None) -> int:
    """Run the selected benchmarks; exit status 0 (a MISS is reported, not an error)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fast smoke run")
    ap.add_argument("--only", choices=("core", "fleet", "node"), default=None)
    ap.add_argument("--no-profile", action="store_true", help="skip the cProfile of the core solve")
    ap.add_argument("--full-batch", action="store_true")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args(argv)

    results: dict[str, Any] = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "quick": args.quick,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "loadavg_at_start": os.getloadavg(),
                    "platform": platform.platform()},
        "native_kernels": native.kernels is not None,  # CCC_PLANNER_NATIVE=0 measures the numpy twins
    }
    rows: list[dict] = []
    if args.only in (None, "core"):
        import core_bench

        results["core"] = core_bench.run(args.quick, not args.no_profile, args.full_batch)
        rows += core_rows(results["core"])
    if args.only in (None, "fleet"):
        import fleet_bench

        results["fleet"] = fleet_bench.run(args.quick)
        rows += fleet_bench.rows(results["fleet"], _row)
    if args.only in (None, "node"):
        try:
            import rclpy  # noqa: F401 - only to tell whether ROS is importable here

            results["node"] = node_bench_process(args.quick, field_checks=False)
            results["node_field_checks"] = node_bench_process(args.quick, field_checks=True,
                                                              requests=300 if args.quick else 2000)
            rows += node_rows(results["node"], results["node_field_checks"])
        except ImportError as exc:
            results["node"] = {"error": f"ROS not importable ({exc}): run under scripts/env.sh / make bench"}
            rows.append(_row("node benchmarks", "-", None, "", None, results["node"]["error"]))
    results["table"] = rows
    print(f"\nccc_planner benchmarks ({'quick' if args.quick else 'full'}), load average at start "
          f"{results['machine']['loadavg_at_start'][0]:.2f} on {os.cpu_count()} cpus, native kernels "
          f"{'on' if results['native_kernels'] else 'off'}")
    print_table(rows)
    prof = results.get("core", {}).get("profile")
    if prof:
        print(f"\ncProfile of plan(), {prof['n']} paper solves, {prof['per_solve_ms']:.2f} ms/solve under the "
              "profiler; top by own time:")
        for e in prof["by_tottime"][:10]:
            print(f"  {e['tottime_pct']:5.1f}% own {e['cumtime_pct']:5.1f}% cum {e['calls']:>7} calls  {e['function']}")
        prof.pop("text", None)
    args.out.write_text(json.dumps(results, indent=1, default=lambda o: None if isinstance(o, float)
                                   and not math.isfinite(o) else str(o)))
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
