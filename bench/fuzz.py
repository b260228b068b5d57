#!/usr/bin/env python3
"""Long fuzz run of the planning core (what ``make fuzz`` runs): 10^5 random and adversarial cases by default.

Every case comes from ``test/cases.py`` (``build_case(kind, u)``, the same generators the hypothesis tests use)
and is judged by its oracle ``check_case``: a valid path (``test/validator.py``) exactly when
``reachable_lengths(...).contains(L)``, ``UnreachableLengthError`` exactly when not, ``InvalidInputError`` for
bad input (including a problem outside the supported range: lengths above 1e12 r_min, ints beyond the float
range); any other exception or an invalid path is a failure. The kinds cycle through ``cases.KINDS``: random and
adversarial pairs (extreme headings up to 1e300 rad and poses 3e-9 .. 5e-7 r_min apart among them), bad input,
huge lengths and huge integers. Case ``i`` of seed ``s`` depends only on
``(s, i)``, so a failure is reproduced with ``--only i`` whatever the number of workers.

Prints a progress line, then a summary (per kind: outcomes, failures grouped by problem, the exact inputs of the
first failures of each group, the slowest cases) and writes it to ``bench/fuzz_results.json``.
Exit status 1 if any case failed.

    python bench/fuzz.py                 # 10^5 cases on all cores
    python bench/fuzz.py --n 2000        # a quick run
    python bench/fuzz.py --only 4711     # one case, with its full problem list
"""

from __future__ import annotations

import argparse
import collections
import json
import multiprocessing as mp
import os
import re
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
from cases import KINDS, N_UNIFORMS, build_case, check_case  # noqa: E402

DEFAULT_OUT = ROOT / "bench" / "fuzz_results.json"


def make_case_spec(seed: int, index: int, smoothest_fraction: float) -> tuple[str, list[float], str]:
    """Kind, uniforms and objective of case ``index`` of run ``seed`` (independent of worker layout)."""
    rng = np.random.default_rng([seed, index])
    kind = KINDS[index % len(KINDS)]
    u = rng.random(N_UNIFORMS).tolist()
    objective = "smoothest" if rng.random() < smoothest_fraction else "paper"
    return kind, u, objective


def run_one(args: tuple[int, int, float]) -> dict[str, Any]:
    """Build and check one case; a dict with its outcome (and exact inputs if it failed)."""
    seed, index, frac = args
    kind, u, objective = make_case_spec(seed, index, frac)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            case = build_case(kind, u, objective)
        except Exception as exc:  # noqa: BLE001 - the builder calls reachable_lengths, which is under test
            return {"index": index, "kind": kind, "mode": "?", "objective": objective, "status": "error",
                    "expected": "?", "seconds": 0.0, "u": u,
                    "problems": [f"case construction (reachable_lengths) raised {type(exc).__name__}: {exc}"],
                    "call": f"build_case({kind!r}, {u!r})"}
        outcome = check_case(case)
    rec: dict[str, Any] = {"index": index, "kind": kind, "mode": case.mode, "objective": objective,
                           "status": outcome.status, "expected": outcome.expected, "seconds": outcome.seconds}
    if not outcome.ok:
        rec.update(problems=outcome.problems, call=case.call_repr(), u=u)
    return rec


_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|nan|inf")


def problem_class(problems: list[str]) -> str:
    """A failure's problems with numbers blanked, used to group failures."""
    first = problems[0] if problems else "?"
    first = re.sub(r"\(.*?\)", "(..)", first)
    return _NUMBER.sub("#", first)[:110]


def fuzz_cli_lines(n: int, seed: int) -> list[str]:
    """Hostile ``ccc-plan path --batch`` lines (``--cli-lines N``): ``n`` good requests and ``n`` hostile lines
    (JSON nested up to 5 000 deep, integers of 310 to 6 000 digits, random bytes, invalid UTF-8, strings /
    booleans / null / arrays where numbers belong, NaN / Infinity / 1e400, poses of 2 or 4 numbers, unknown
    fields, truncated JSON, lines over 1 MiB) shuffled into one batch, run in this process.  Problems: a
    hostile line not answered ``invalid_input`` on its own line, a good line whose result differs from the
    batch of good lines alone, a path the validator refuses, output that is not strict JSON."""
    import io

    from test_cli import check_path_json

    from ccc_planner import cli

    rng = np.random.default_rng([seed, 14])

    def good(i: int) -> dict:
        pose = lambda: [*rng.uniform(-10, 10, 2).tolist(), float(rng.uniform(-np.pi, np.pi))]  # noqa: E731
        return {"id": i, "start": pose(), "goal": pose(), "r_min": float(rng.uniform(0.5, 3)),
                "length": float(rng.uniform(0, 40))}

    def hostile(i: int) -> bytes:
        base, field = good(i), str(rng.choice(["start", "goal", "length", "r_min"]))
        text = json.dumps(base)
        kind = int(rng.integers(10))

        if kind == 0:
            depth = int(rng.integers(65, 5000))
            return f'{{"id": {i}, "x": {"[" * depth}{"]" * depth}}}'.encode()
        def with_literal(literal: str) -> bytes:  # the JSON number text ``literal`` as ``field`` (in a pose: y)
            value = f"[0, {literal}, 0]" if field in ("start", "goal") else literal
            return json.dumps({**base, field: 0}).replace(f'"{field}": 0', f'"{field}": {value}').encode()

        if kind == 1:
            return with_literal("1" + "0" * int(rng.integers(310, 6000)))
        if kind == 2:
            return rng.integers(0, 256, int(rng.integers(1, 200)), dtype=np.uint8).tobytes().replace(b"\n", b"{")
        if kind == 3:
            return json.dumps({**base, field: ["20", True, None, [], {}, "000"][int(rng.integers(6))]}).encode()
        if kind == 4:
            return with_literal(["NaN", "Infinity", "-Infinity", "1e400", "-2e308"][int(rng.integers(5))])
        if kind == 5:
            return json.dumps({**base, "start": [0.0] * int(rng.choice([0, 1, 2, 4, 5]))}).encode()
        if kind == 6:
            return json.dumps({**base, "r-min": 2.0}).encode()
        if kind == 7:
            return text[: int(rng.integers(1, len(text) - 1))].encode()
        if kind == 8:
            return text.replace('"id": ', '"id": "\xff\xfe", "x": ').encode("latin-1")
        if i % 20:  # one line over 1 MiB in twenty of this kind
            return json.dumps({**base, "length": {"m": 7}}).encode()
        return json.dumps({**base, "pad": "x" * cli.MAX_LINE_BYTES}).encode()

    goods = [good(i) for i in range(n)]
    bad = [hostile(n + i) for i in range(n)]
    order = rng.permutation(2 * n).tolist()
    lines = [json.dumps(goods[j]).encode() if j < n else bad[j - n] for j in order]

    def run(batch: list[bytes]) -> list[dict]:
        out = io.StringIO()
        cli.main(["path", "--batch"], stdin=io.BytesIO(b"".join(line + b"\n" for line in batch)), stdout=out)
        strict = {"parse_constant": lambda token: {"non-standard JSON token": token}}
        return [json.loads(line, **strict) for line in out.getvalue().splitlines()]

    alone = run([json.dumps(g).encode() for g in goods])
    mixed = run(lines)
    problems = []
    if len(mixed) != 2 * n or len(alone) != n:
        return [f"{len(mixed)} result lines for {2 * n} lines ({len(alone)} for the {n} good ones alone)"]
    for j, result in zip(order, mixed):
        if j >= n:
            if result.get("error") != "invalid_input":
                problems.append(f"hostile line {bad[j - n][:80]!r}: {json.dumps(result)[:200]}")
        elif result != alone[j]:
            problems.append(f"good line {j} changed by its neighbours: {json.dumps(result)[:200]}")
        elif result["ok"]:
            try:
                check_path_json({k: v for k, v in result.items() if k != "id"}, goods[j]["start"], goods[j]["goal"],
                                goods[j]["length"], goods[j]["r_min"])
            except AssertionError as exc:
                problems.append(f"good line {j}: invalid path ({exc})")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Run the fuzz campaign; returns the exit status (0 when every case behaved)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000, help="number of cases (default 10^5)")
    ap.add_argument("--seed", type=int, default=20240601)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--smoothest-fraction", type=float, default=0.01,
                    help="fraction of cases planned with objective='smoothest' (slow: ~0.2 s each)")
    ap.add_argument("--only", type=int, default=None, help="run only case INDEX and print it in full")
    ap.add_argument("--show", type=int, default=3, help="failures printed in full per group")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--cli-lines", type=int, default=5000, metavar="N",
                    help="then N good and N hostile lines through ccc-plan path --batch (fuzz_cli_lines; default "
                         "%(default)s, 0: none; with --n 0 only these)")
    args = ap.parse_args(argv)
    status = run_core(args) if args.n else 0
    if args.cli_lines and args.only is None:
        problems = fuzz_cli_lines(args.cli_lines, args.seed)
        print(f"ccc-plan hostile lines: {args.cli_lines} good + {args.cli_lines} hostile, {len(problems)} problems")
        print("\n".join(problems[: args.show * 10]))
        status = status or (1 if problems else 0)
    return status


def run_core(args: argparse.Namespace) -> int:
    """The core campaign of ``args.n`` cases; returns 0 when every case behaved."""
    if args.only is not None:
        rec = run_one((args.seed, args.only, args.smoothest_fraction))
        print(json.dumps(rec, indent=2))
        return 0 if "problems" not in rec else 1

    jobs = [(args.seed, i, args.smoothest_fraction) for i in range(args.n)]
    counts: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    failures: list[dict[str, Any]] = []
    slowest: list[tuple[float, int, str, str]] = []
    t0 = time.monotonic()
    last = 0.0
    done = 0
    ctx = mp.get_context("fork")
    with ctx.Pool(max(1, args.workers)) as pool:
        for rec in pool.imap_unordered(run_one, jobs, chunksize=64):
            done += 1
            counts[rec["kind"]][rec["status"]] += 1
            if "problems" in rec:
                failures.append(rec)
            slowest.append((rec["seconds"], rec["index"], rec["kind"], rec["objective"]))
            if len(slowest) > 400:
                slowest = sorted(slowest, reverse=True)[:20]
            now = time.monotonic()
            if now - last > 1.0 or done == args.n:
                last = now
                rate = done / max(now - t0, 1e-9)
                eta = (args.n - done) / max(rate, 1e-9)
                sys.stderr.write(f"\r{done}/{args.n} cases  {len(failures)} failures  {rate:.0f} cases/s  "
                                 f"ETA {eta:.0f} s   ")
                sys.stderr.flush()
    sys.stderr.write("\n")
    elapsed = time.monotonic() - t0
    slowest = sorted(slowest, reverse=True)[:10]

    groups: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    for f in sorted(failures, key=lambda r: r["index"]):
        groups[f"{f['kind']}: {problem_class(f['problems'])}"].append(f)

    print(f"\nccc_planner core fuzz: {done} cases, seed {args.seed}, {args.workers} workers, {elapsed:.1f} s "
          f"({done / elapsed:.0f} cases/s); objective 'smoothest' on {args.smoothest_fraction:.1%} of cases")
    print(f"{'kind':<16} {'cases':>7} {'path':>7} {'unreach':>7} {'invalid':>7} {'FAILED':>7}")
    fail_by_kind = collections.Counter(f["kind"] for f in failures)
    for kind in KINDS:
        c = counts[kind]
        print(f"{kind:<16} {sum(c.values()):>7} {c['path']:>7} {c['unreachable']:>7} {c['invalid']:>7} "
              f"{fail_by_kind[kind]:>7}")
    print(f"\n{len(failures)} failures ({len(failures) / max(done, 1):.3%}) in {len(groups)} groups")
    for name, recs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        modes = collections.Counter(r["mode"] for r in recs)
        print(f"\n[{len(recs)}] {name}\n     length modes: {dict(modes.most_common())}")
        for r in recs[: args.show]:
            print(f"     case {r['index']}: {r['call']}")
            for p in r["problems"][:3]:
                print(f"         {p[:200]}")
    print("\nslowest cases: " + ", ".join(f"#{i} {k}/{o} {s * 1e3:.0f} ms" for s, i, k, o in slowest))

    summary = {
        "n": done, "seed": args.seed, "workers": args.workers, "seconds": elapsed,
        "smoothest_fraction": args.smoothest_fraction,
        "counts": {k: dict(v) for k, v in counts.items()},
        "failures": len(failures),
        "groups": {name: {"count": len(recs), "cases": recs[:20]} for name, recs in groups.items()},
        "slowest": [{"index": i, "kind": k, "objective": o, "seconds": s} for s, i, k, o in slowest],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1, default=str))
    print(f"wrote {args.out}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
