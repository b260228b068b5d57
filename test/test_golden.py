"""Golden results: the planner's output for a fixed set of queries, recomputed and compared bit for bit.

``test/data/golden_results.json.gz`` holds the inputs and the outputs recorded on the code before a
behaviour-preserving refactor (tolerances moved to one module, one coincidence decision, dead code removed).
The planner is deterministic, so every output must be equal: every float exactly, every error type and message.

The queries: seeded random reachable cases (``cases.reachable_cases``), cases of every pair kind of
``cases.PAIR_KINDS`` (coincident, near-coincident, goal on the start circle, straight ahead, centres 4 r apart,
word end points, extreme radii and headings, close pairs) with every length mode (reachable and not), the
paper's Examples 1 and 2; ``plan_batch`` with the paper objective for all of them, ``plan`` with the smoothest
objective for a subset, and ``reachable_lengths(...).to_dict()`` (class, sets, intervals) for every pair.
The inputs are stored (not regenerated), so a change in the generators cannot hide a change in the planner.

Regenerate (only when a behaviour change is intended): ``python test/test_golden.py`` from the repository root.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from cases import canonical_pose
from validator import check_path

from ccc_planner import plan, reachable_lengths
from ccc_planner.batch import plan_batch
from ccc_planner.errors import CCCPlannerError

GOLDEN_FILE = Path(__file__).parent / "data" / "golden_results.json.gz"
#: Random reachable paper-objective queries, and cases per pair kind (each kind's length modes cycle).
N_REACHABLE, N_PER_KIND = 4000, 300
#: Every this-many-th query is also planned with the smoothest objective (it is ~20x slower).
SMOOTHEST_EVERY = 12
#: Every this-many-th returned path is also checked by the independent validator.
VALIDATE_EVERY = 5
#: Every this-many-th record is stored in full (the others as digests), to show what differs.
FULL_EVERY = 10
#: Hex characters of a record's SHA-256 kept (64 bits: a collision by chance is out of the question).
DIGEST_CHARS = 16
EX1_A, EX2_A, ORIGIN = (-3.0, 1.0, math.pi / 4), (-30.0, 10.0, 0.714), (0.0, 0.0, 0.0)
EX1_LENGTHS = (3.60, 4.05, 5.0, 7.00, 11.15, 12.45, 14.90)
EX2_LENGTHS = (44.5, 60.0, 100.0)
#: The paper's examples' queries, the last of the golden queries (Example 1 has a gap: l1, l2 added).
N_EXAMPLE_QUERIES = len(EX1_LENGTHS) + 4 + len(EX2_LENGTHS) + 2


def result_record(result: object) -> dict:
    """A plan/plan_batch result as JSON: the path's ``to_dict()`` or the error's type and message."""
    if isinstance(result, CCCPlannerError):
        return {"error": type(result).__name__, "message": str(result)}
    return result.to_dict()  # type: ignore[attr-defined]


def reach_record(start, goal, r_min: float) -> dict:
    """``reachable_lengths(...).to_dict()`` plus ``l_m`` and ``has_gap``, or the error."""
    try:
        reach = reachable_lengths(start, goal, r_min)
    except CCCPlannerError as error:
        return result_record(error)
    return {**reach.to_dict(), "l_m": reach.l_m, "has_gap": reach.has_gap}


def golden_queries() -> list[dict]:
    """The recorded queries (generated with the current ``test/cases.py``; used only to regenerate)."""
    from cases import PAIR_KINDS, build_case, reachable_cases  # noqa: PLC0415 (regeneration only)

    queries = [{"start": list(c.start), "goal": list(c.goal), "length": c.length, "r_min": c.r_min}
               for c in reachable_cases(N_REACHABLE, seed=11)]
    rng = np.random.default_rng(1111)
    for kind in PAIR_KINDS:
        for _ in range(N_PER_KIND):
            c = build_case(kind, rng.random(12))
            queries.append({"start": list(c.start), "goal": list(c.goal), "length": float(c.length),
                            "r_min": c.r_min})
    for start, lengths in ((EX1_A, EX1_LENGTHS), (EX2_A, EX2_LENGTHS)):
        reach = reachable_lengths(start, ORIGIN, 1.0)
        extra = [reach.l_m, reach.l_m * (1 + 1e-12)] + ([reach.l1, reach.l2] if reach.has_gap else [])
        queries += [{"start": list(start), "goal": list(ORIGIN), "length": L, "r_min": 1.0}
                    for L in (*lengths, *extra)]
    return queries


def compute(queries: list[dict]) -> tuple[dict, list]:
    """Every recorded output of ``queries`` (paper by plan_batch, smoothest by plan, reachability), and the
    plan_batch results themselves."""
    batch = plan_batch(queries)
    paper = [result_record(r) for r in batch]
    smoothest = {}
    for i in range(0, len(queries), SMOOTHEST_EVERY):
        q = queries[i]
        try:
            smoothest[str(i)] = result_record(plan(q["start"], q["goal"], q["length"], q["r_min"], "smoothest"))
        except CCCPlannerError as error:
            smoothest[str(i)] = result_record(error)
    reach = [reach_record(q["start"], q["goal"], q["r_min"]) for q in queries]
    return {"paper": paper, "smoothest": smoothest, "reach": reach}, batch


def digest(record: dict) -> str:
    """A short SHA-256 of the record's exact JSON (floats as ``repr``, so equal digests mean equal bits)."""
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode("utf-8")).hexdigest()[:DIGEST_CHARS]


def stored(outputs: dict) -> dict:
    """What the golden file keeps of ``outputs``: per part and query, a digest; in full every
    ``FULL_EVERY``-th record, and all of the paper's examples (the last queries), to show differences."""
    n = len(outputs["reach"])
    kept = {}
    for part, records in outputs.items():
        by_index = records if isinstance(records, dict) else {str(i): r for i, r in enumerate(records)}
        kept[part] = {"digest": {i: digest(r) for i, r in by_index.items()},
                      "full": {i: r for i, r in by_index.items()
                               if int(i) % FULL_EVERY == 0 or int(i) >= n - N_EXAMPLE_QUERIES}}
    return kept


def load_golden() -> dict:
    """The stored queries and outputs."""
    with gzip.open(GOLDEN_FILE, "rt", encoding="utf-8") as fh:
        return json.load(fh)


def first_difference(a: object, b: object, where: str = "") -> str | None:
    """Where ``a`` and ``b`` first differ (floats compared exactly, NaN equal to NaN), else None."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return f"{where}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            d = first_difference(a[k], b[k], f"{where}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return None
    if type(a) is not type(b) or a != b:
        return f"{where}: {a!r} != {b!r}"
    return None


@pytest.fixture(scope="module")
def golden() -> dict:
    return load_golden()


@pytest.fixture(scope="module")
def recomputed(golden) -> tuple[dict, list]:
    return compute(golden["queries"])


def test_golden_set_is_large_and_covers_paths_errors_and_gaps(golden):
    full = golden["outputs"]["paper"]["full"]
    assert len(golden["queries"]) >= 7000 and len(golden["outputs"]["paper"]["digest"]) == len(golden["queries"])
    assert sum("word" in r for r in full.values()) >= 600
    assert sum(r.get("error") == "UnreachableLengthError" for r in full.values()) >= 30
    reach = golden["outputs"]["reach"]["full"].values()
    assert sum(r.get("has_gap", False) for r in reach) >= 100
    assert {r.get("class") for r in reach} == {"O", "Oc", "CCC", "coincident"}


@pytest.mark.parametrize("part", ["paper", "smoothest", "reach"])
def test_outputs_are_bit_identical_to_the_golden_record(golden, recomputed, part):
    expected, got = golden["outputs"][part], recomputed[0][part]
    items = got.items() if isinstance(got, dict) else enumerate(got)
    got_digests = {str(i): digest(r) for i, r in items}
    assert got_digests.keys() == expected["digest"].keys()
    for i, record in expected["full"].items():  # a readable first difference where one is stored in full
        got_record = got[i] if isinstance(got, dict) else got[int(i)]
        difference = first_difference(record, got_record, f"{part}[{i}]")
        assert difference is None, (golden["queries"][int(i)], difference)
    changed = [i for i, d in expected["digest"].items() if got_digests[i] != d]
    assert not changed, [(golden["queries"][int(i)], got[i] if isinstance(got, dict) else got[int(i)])
                         for i in changed[:3]]


def test_golden_paths_pass_the_validator(golden, recomputed):
    """Every returned path stays checked by the independent validator (a sample of the bulk, all examples)."""
    queries, batch = golden["queries"], recomputed[1]
    n = len(queries)
    checked = 0
    for i in sorted({*range(0, n, VALIDATE_EVERY), *range(n - N_EXAMPLE_QUERIES, n)}):
        if isinstance(batch[i], CCCPlannerError):
            continue
        q = queries[i]
        # headings beyond 1e4 rad in their canonical form, as cases.check_case gives them to the validator
        problems = check_path(batch[i], canonical_pose(q["start"]), canonical_pose(q["goal"]), q["length"], q["r_min"])
        assert not problems, (q, problems)
        checked += 1
    assert checked >= 1000


def main() -> None:
    """Regenerate the golden file from the current code."""
    queries = golden_queries()
    data = {"queries": queries, "outputs": stored(compute(queries)[0])}
    GOLDEN_FILE.parent.mkdir(parents=True, exist_ok=True)
    with gzip.GzipFile(GOLDEN_FILE, "wb", compresslevel=9, mtime=0) as fh:
        fh.write(json.dumps(data, separators=(",", ":")).encode("utf-8"))
    print(f"{GOLDEN_FILE}: {len(queries)} queries, {GOLDEN_FILE.stat().st_size} bytes")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    main()
