"""Stability statistics of the ``nearest`` replans and the ``continuous`` elongation (issue 13).

``python bench/replan_bench.py [--replans N] [--pairs N] [--step S] [--json FILE]``;
``python bench/replan_bench.py --plot docs/images/continuous_sweep.png`` draws the sweep figure of docs/objectives.md;
``python bench/replan_bench.py --arrival [--missions N] [--json FILE]`` times the arrival controller alone.

* **replans**: N random replans (seeded ``cases.reachable_cases``): the old path is ``plan``'s, the new start a
  uniformly drawn point on it (with the path's heading), the new length the old remainder's length changed by
  dL, |dL| <= 1 %.  Counts: replans whose family (signs of r1, r3, branch of k) still reaches the new length
  with |r2| >= r_min (found independently, on a grid of 4 000 k per branch) but was not kept; replans with
  dL = 0 that are not the remainder within 1e-9 of the scale; new lengths that are not reachable (skipped).
  Statistics: Hausdorff distance (``replanning.hausdorff_distance``) between old remainder and new path
  divided by |dL|: median and p99.
* **continuous**: Example 1, Example 2 and N random pairs (about 40 % class O, 30 % Oc, 30 % CCC): every
  reachable interval swept in steps of ``--step`` r_min (1e-3; the examples always 1e-3) over its first
  ``SPAN`` r_min, and ``WINDOW`` r_min either side of every join of its chain beyond that; every path checked
  by ``test/validator.py`` and for <= 2 changeovers; at 20 points of each sweep the Hausdorff distance to the
  path at L + 1e-5 r_min must be at most 1/5 of that to the path at L + 1e-3 r_min; the largest distance
  between consecutive paths of a sweep (the largest over 33 points at equal fractions of arc length: an upper
  bound of their Hausdorff distance), apart from the restarts of a chain (``Chain.jumps``), listed apart.
* **arrival** (``--arrival``): ``ccc_planner.arrival.ArrivalController`` in closed loop with
  ``tracking.Follower`` (the simulator's kinematics) at 50 Hz odometry, each plan reaching the vehicle one
  odometry period late: the issue's acceptance missions (30 s at 1 m/s, r_min 1 m: a 2 s stall at t = 5 s; a
  3 % slow vehicle; a 3 s stall that makes a 21.5 s deadline unreachable) and N seeded random missions (goal in
  a 24 m square, L = l_m + 1..15 m, a 2 s stall at a random time). The wall time of every ``update()`` call:
  those that returned no plan (the cost per odometry) and those that replanned (the replan's cost), median
  and p99, in wall time and in the thread's CPU time (on a shared machine the wall time's tail is the
  scheduler's); the arrival errors of the acceptance missions. Every plan is checked by ``test/validator.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT / "test", ROOT):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402
from cases import random_pose_arrays, reachable_cases  # noqa: E402
from replan_cases import family_reaches, point_on  # noqa: E402
from validator import check_path  # noqa: E402

from ccc_planner import plan, reachable_lengths  # noqa: E402
from ccc_planner.continuation import continuous_chain, path_on_chain  # noqa: E402
from ccc_planner.errors import UnreachableLengthError  # noqa: E402
from ccc_planner.geometry import as_pose  # noqa: E402
from ccc_planner.replanning import family_of, hausdorff_distance, plan_nearest, remainder  # noqa: E402

EXAMPLES = {"example1": ((-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0), 1.0),
            "example2": ((-30.0, 10.0, 0.714), (0.0, 0.0, 0.0), 1.0)}
SWEEP_STEP = 1e-3
SMALL_STEP = 1e-5
CHECK_POINTS = 20
SHRINK = 5.0
SPAN = 4.0
WINDOW = 0.25
CLASS_SHARES = {"O": 0.4, "Oc": 0.3, "CCC": 0.3}


def replan_stats(n: int, seed: int = 13) -> dict:
    rng = np.random.default_rng(seed)
    ratios, not_kept, not_remainder, unreachable, kept, reaches, done = [], 0, 0, 0, 0, 0, 0
    for case in reachable_cases(n, seed=seed, modes=("interior", "long")):
        old = plan(case.start, case.goal, case.length, case.r_min)
        s = rng.uniform(0.0, old.length)
        start = point_on(old, s)
        rest = remainder(old, start[:2])
        scale = max(1.0, math.dist(start[:2], case.goal[:2]), rest.length, case.r_min)
        same = plan_nearest(start, case.goal, rest.length, case.r_min, reference=old)
        if hausdorff_distance(same, rest) > 1e-9 * scale or abs(same.length - rest.length) > 1e-9 * scale:
            not_remainder += 1
            print("dL = 0 not the remainder:", case.call_repr(), s, same.word, rest.word,
                  hausdorff_distance(same, rest), file=sys.stderr)
        d_length = rest.length * rng.uniform(-0.01, 0.01)
        new_length = rest.length + d_length
        try:
            new = plan_nearest(start, case.goal, new_length, case.r_min, reference=old)
        except UnreachableLengthError:
            unreachable += 1
            continue
        assert not check_path(new, start, case.goal, new_length, case.r_min), check_path(new, start, case.goal,
                                                                                          new_length, case.r_min)
        done += 1
        reach = family_reaches(start, case.goal, new_length, case.r_min, old)
        same_family = family_of(new) == family_of(old) and family_of(old) is not None
        reaches += reach
        kept += same_family
        not_kept += reach and not same_family
        ratios.append(hausdorff_distance(new, rest) / abs(d_length))
    return {"replans": n, "planned": done, "unreachable_new_length": unreachable,
            "family_reaches": reaches, "family_kept": kept, "reaches_but_not_kept": not_kept,
            "dL0_not_remainder": not_remainder,
            "hausdorff_over_dL_median": float(np.median(ratios)), "hausdorff_over_dL_p99":
            float(np.percentile(ratios, 99)), "hausdorff_over_dL_max": float(np.max(ratios))}


def points_along(path, fractions: np.ndarray) -> np.ndarray:
    """The points (m) at ``fractions`` of the arc length of ``path`` (vectorised per piece)."""
    s = fractions * path.length
    x, y = np.full(s.shape, path.start.x), np.full(s.shape, path.start.y)
    offset = 0.0
    for seg in path.segments:
        inside = s >= offset
        ds = np.clip(s[inside] - offset, 0.0, seg.length)
        th0 = seg.start.theta
        if seg.signed_radius is None:
            x[inside], y[inside] = seg.start.x + ds * math.cos(th0), seg.start.y + ds * math.sin(th0)
        else:
            r, (cx, cy) = seg.signed_radius, seg.center
            th = th0 + ds / r
            x[inside], y[inside] = cx + r * np.sin(th), cy - r * np.cos(th)
        offset += seg.length
    return np.column_stack([x, y])


MATCHED = np.linspace(0.0, 1.0, 33)


def matched_distance(a, b) -> float:
    """Largest distance between the points at equal fractions (33) of arc length of two paths: an upper bound
    of their Hausdorff distance up to the sampling."""
    pa, pb = points_along(a, MATCHED), points_along(b, MATCHED)
    return float(np.max(np.hypot(pa[:, 0] - pb[:, 0], pa[:, 1] - pb[:, 1])))


def random_pairs(n: int, seed: int = 7) -> list[tuple]:
    """``n`` random pairs, about ``CLASS_SHARES`` of each class (positions in a 20 m square, r_min 0.5-3 m)."""
    want = {c: int(round(share * n)) for c, share in CLASS_SHARES.items()}
    want["O"] += n - sum(want.values())
    got = {c: 0 for c in want}
    pairs = []
    batch = 0
    while len(pairs) < n:
        starts, goals, radii = random_pose_arrays(4000, seed=seed + batch)
        batch += 1
        for s, g, r in zip(starts, goals, radii):
            s, g, r = tuple(map(float, s)), tuple(map(float, g)), float(r)
            if min(want[c] - got[c] for c in want) < 0:
                break
            cls = reachable_lengths(s, g, r).reachability_class
            if cls in want and got[cls] < want[cls]:
                got[cls] += 1
                pairs.append((s, g, r))
            if len(pairs) == n:
                break
    return pairs


def sweep(start, goal, r_min: float, step: float = SWEEP_STEP) -> dict:
    """Every reachable interval of one pair swept (see the module docstring)."""
    reach = reachable_lengths(start, goal, r_min)
    worst_gap, failures, invalid, paths_checked, jumps, jump_sizes, checked = 0.0, [], 0, 0, [], [], 0
    for lo, hi in reach.intervals:
        if lo == hi:
            continue
        chain = continuous_chain(as_pose(start, "start"), as_pose(goal, "goal"), r_min, lo, hi)
        jumps += list(chain.jumps)
        top = min(hi, lo + SPAN * r_min)
        lengths = np.arange(lo, top, step * r_min).tolist() + [top]
        for join in (p.len_to for p in chain.pieces[:-1]):  # every switch of the chain, also beyond the span
            if join > top:
                lengths += np.arange(join - WINDOW * r_min, min(hi, join + WINDOW * r_min), step * r_min).tolist()
        top = max(lengths)
        checks = set(np.linspace(0, len(lengths) - 1, CHECK_POINTS).astype(int).tolist())
        previous, previous_length = None, -math.inf
        for i, length in enumerate(lengths):
            path = path_on_chain(chain, length)
            paths_checked += 1
            if check_path(path, start, goal, length, r_min) or len(path.changeover_points) > 2:
                invalid += 1
            if previous is not None and length - previous_length <= 1.5 * step * r_min:
                gap = matched_distance(previous, path)
                if any(previous_length < jump <= length for jump in chain.jumps):
                    jump_sizes.append(gap)  # a restart of the chain: the path jumps there
                else:
                    worst_gap = max(worst_gap, gap)
            previous, previous_length = path, length
            if i in checks and length + SWEEP_STEP * r_min <= top:
                checked += 1
                near = hausdorff_distance(path, path_on_chain(chain, length + SMALL_STEP * r_min))
                far = hausdorff_distance(path, path_on_chain(chain, length + SWEEP_STEP * r_min))
                if not near * SHRINK <= far:
                    failures.append((length, near, far))
    return {"class": reach.reachability_class, "paths": paths_checked, "invalid": invalid, "chain_jumps": jumps,
            "jump_sizes": jump_sizes,
            "jump_checks": checked, "jump_checks_failed": failures, "largest_consecutive_distance": worst_gap}


def continuous_stats(n: int, step: float = SWEEP_STEP) -> dict:
    results = {name: sweep(*pair) for name, pair in EXAMPLES.items()}
    pairs = random_pairs(n)
    worst = {"distance": 0.0}
    totals = {"pairs": len(pairs), "paths": 0, "invalid": 0, "jump_checks_failed": 0, "no_chain": 0,
              "pairs_with_chain_jumps": 0, "classes": {}}
    for count, (s, g, r) in enumerate(pairs):
        if count % 100 == 0:
            print(f"pair {count} of {len(pairs)}", file=sys.stderr)
        try:
            res = sweep(s, g, r, step)
        except Exception as error:  # noqa: BLE001 -- a statistics script: count the pair and name the error
            totals["no_chain"] += 1
            print("no chain:", s, g, r, type(error).__name__, error, file=sys.stderr)
            continue
        totals["paths"] += res["paths"]
        totals["classes"][res["class"]] = totals["classes"].get(res["class"], 0) + 1
        if res["chain_jumps"]:
            totals["pairs_with_chain_jumps"] += 1
            totals["restart_jump_sizes"] = totals.get("restart_jump_sizes", []) + res["jump_sizes"]
            print("chain jumps:", s, g, r, res["class"], res["chain_jumps"], res["jump_sizes"], file=sys.stderr)
        totals["invalid"] += res["invalid"]
        totals["jump_checks_failed"] += len(res["jump_checks_failed"])
        totals["jump_checks"] = totals.get("jump_checks", 0) + res["jump_checks"]
        if res["jump_checks_failed"]:
            print("jump:", s, g, r, res["jump_checks_failed"][:3], file=sys.stderr)
        if res["largest_consecutive_distance"] > worst["distance"]:
            worst = {"distance": res["largest_consecutive_distance"], "pair": [s, g, r]}
    return {"examples": results, "random": totals, "largest_consecutive_distance": worst}


def plot_example1_sweep(out: Path) -> Path:
    """docs/images/continuous_sweep.png: Example 1 over [l2, 12 m], ``continuous`` against ``paper``."""
    from ccc_planner.continuation import plan_continuous
    from ccc_planner.plotting import plot_sweep

    start, goal, r_min = EXAMPLES["example1"]
    lengths = np.linspace(6.85, 12.0, 40).tolist()
    return plot_sweep([("continuous: one LRL family, a continuous function of L",
                        [plan_continuous(start, goal, length, r_min) for length in lengths]),
                       ("paper: the best path per length (LRL, LLR, RRR, LRR, ...)",
                        [plan(start, goal, length, r_min) for length in lengths])], out,
                      "Example 1, L from 6.85 to 12 m (the reachable interval [l2, inf)), 40 lengths")


ARRIVAL_HZ = 50


def _arrival_mission(start, goal, deadline_s: float, r_min: float = 1.0, **disturbance) -> dict:
    """One closed-loop mission (see the module docstring): update() times (s) without / with a replan, result."""
    from ccc_planner.arrival import ArrivalController, ArrivalSettings
    from ccc_planner.sampling import sample_trajectory
    from ccc_planner.tracking import NS_PER_S, Curve, Follower, curve_from_trajectory

    t0, odom_ns = 1000 * NS_PER_S, NS_PER_S // ARRIVAL_HZ
    controller = ArrivalController(goal, t0 + round(deadline_s * NS_PER_S), ArrivalSettings(r_min, 1.0))
    vehicle = Follower(initial_pose=start, speed=1.0, **disturbance)

    def publish(p, now_ns):
        assert not check_path(p.path, p.path.start, goal, p.path.length, r_min), check_path(
            p.path, p.path.start, goal, p.path.length, r_min)
        samples = sample_trajectory(p.path, 0.05)
        sampled = Curve.from_poses(samples.x, samples.y, samples.theta)
        vehicle.follow(curve_from_trajectory(p.path), sampled.offsets, p.stamps_ns(sampled.offsets), now_ns)

    pending = [controller.start(start, t0)]
    steady, replans, t_ns = [], [], t0
    while t_ns < t0 + round((deadline_s + 30.0) * NS_PER_S):
        t_ns += odom_ns
        for p in pending:  # one odometry period late
            publish(p, t_ns)
        pending = []
        pose = vehicle.state_at(t_ns).pose
        tic, cpu = time.perf_counter(), time.thread_time()
        status = controller.update(pose, t_ns)
        toc = (time.perf_counter() - tic, time.thread_time() - cpu)
        (steady if status.plan is None else replans).append(toc)
        if status.plan is not None:
            pending.append(status.plan)
        if status.outcome is not None:
            break
    return {"steady": steady, "replans": replans, "outcome": None if status.outcome is None else status.outcome.name,
            "arrival_lateness_s": status.arrival_lateness, "position_error_m": status.position_error,
            "heading_error_rad": status.heading_error, "replan_count": status.replans,
            "predicted_lateness_of_last_plan_s": controller.plan.lateness}


def arrival_stats(missions: int, seed: int = 13) -> dict:
    """The ``--arrival`` rows (see the module docstring)."""
    start, goal = (0.0, 0.0, 0.0), (20.0, 5.0, 0.0)
    acceptance = {"stall_2s_at_5s": _arrival_mission(start, goal, 30.0, stall_at=5.0, stall_duration=2.0),
                  "speed_scale_0.97": _arrival_mission(start, goal, 30.0, speed_scale=0.97),
                  "unreachable_stall_3s": _arrival_mission(start, goal, 21.5, stall_at=5.0, stall_duration=3.0)}
    steady = [t for m in acceptance.values() for t in m.pop("steady")]
    replans = [t for m in acceptance.values() for t in m.pop("replans")]
    rng = np.random.default_rng(seed)
    not_arrived = 0
    for _ in range(missions):
        g = (float(rng.uniform(-12, 12)), float(rng.uniform(-12, 12)), float(rng.uniform(-math.pi, math.pi)))
        length = reachable_lengths(start, g, 1.0).l_m + float(rng.uniform(1.0, 15.0))
        m = _arrival_mission(start, g, length, stall_at=float(rng.uniform(0.0, 0.8 * length)), stall_duration=2.0)
        steady += m["steady"]
        replans += m["replans"]
        not_arrived += m["outcome"] != "ARRIVED"

    def ms(values: list[tuple[float, float]]) -> dict:
        wall, cpu = np.array(values).T * 1e3
        return {"calls": len(values), "median": float(np.median(wall)), "p99": float(np.percentile(wall, 99)),
                "cpu_median": float(np.median(cpu)), "cpu_p99": float(np.percentile(cpu, 99))}

    return {"odometry_hz": ARRIVAL_HZ, "acceptance": acceptance, "random_missions": missions,
            "random_missions_not_arrived": not_arrived, "update_ms": ms(steady), "replan_update_ms": ms(replans)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replans", type=int, default=1000)
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--step", type=float, default=SWEEP_STEP, help="sweep step of the random pairs / r_min")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--plot", type=Path, default=None, help="write the Example 1 sweep figure there and stop")
    parser.add_argument("--arrival", action="store_true", help="time the arrival controller (only that)")
    parser.add_argument("--missions", type=int, default=20, help="random missions of --arrival")
    args = parser.parse_args(argv)
    if args.plot:
        print(plot_example1_sweep(args.plot))
        return 0
    if args.arrival:
        start, goal, r_min = EXAMPLES["example1"]
        plan(start, goal, 11.0, r_min, objective="nearest", reference=plan(start, goal, 11.152, r_min))  # warm-up
        text = json.dumps({"arrival": arrival_stats(args.missions)}, indent=1)
        print(text)
        if args.json:
            args.json.write_text(text + "\n")
        return 0
    t0 = time.perf_counter()
    out = {"replan": replan_stats(args.replans)} if args.replans else {}
    t1 = time.perf_counter()
    out["continuous"] = continuous_stats(args.pairs, args.step)
    out["continuous"]["random"]["step_over_r_min"] = args.step
    out["seconds"] = {"replan": t1 - t0, "continuous": time.perf_counter() - t1}
    text = json.dumps(out, indent=1, default=str)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
