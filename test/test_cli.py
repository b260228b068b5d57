"""The ``ccc-plan`` command line (ccc_planner.cli): JSON shapes, refusals, batch mode, arrival times."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from validator import assert_valid_path

from ccc_planner.cli import EXIT_INVALID, EXIT_UNREACHABLE, main
from ccc_planner.geometry import Pose, Segment, Trajectory

EX1 = ["--start", "-3", "1", repr(math.pi / 4), "--goal", "0", "0", "0"]
EX1_A, ORIGIN = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0)
L_M = 3.483692123659944  # paper: 3.484
PATH_KEYS = ["ok", "word", "length", "desired_length", "r_min", "r1", "r2", "r3", "k", "segments", "changeover_points"]
SEGMENT_KEYS = ["signed_radius", "center", "start", "end", "angle", "length"]
REACH_KEYS = ["ok", "class", "sets", "shortest", "l_m", "l1", "l2", "reachable"]
ERROR_KEYS = {"ok", "error", "message"}
REPO = Path(__file__).resolve().parent.parent


def run(argv, stdin: str = "") -> tuple[int, str]:
    out = io.StringIO()
    code = main(argv, stdin=io.StringIO(stdin), stdout=out)
    return code, out.getvalue()


def strict_loads(text: str):
    """json.loads refusing NaN / Infinity tokens."""
    def bad(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=bad)


def run_json(argv, expect: int = 0) -> dict:
    code, text = run(argv)
    assert code == expect, text
    lines = text.splitlines()
    assert len(lines) == 1
    return strict_loads(lines[0])


def trajectory_from_json(d: dict, start, goal) -> Trajectory:
    """Rebuild the planner objects from the JSON (to re-check with the validator)."""
    segs = tuple(
        Segment(s["signed_radius"], None if s["center"] is None else tuple(s["center"]), Pose(*s["start"]),
                Pose(*s["end"]), s["angle"], s["length"])
        for s in d["segments"]
    )
    return Trajectory(d["word"], segs, Pose(*start), Pose(*goal), d["length"], d["desired_length"], d["r_min"],
                      d["r1"], math.inf if d["r2"] is None else d["r2"], d["r3"],
                      math.nan if d["k"] is None else d["k"], tuple(tuple(p) for p in d["changeover_points"]))


def check_path_json(d: dict, start, goal, length, r_min=1.0) -> None:
    assert list(d)[: len(PATH_KEYS)] == PATH_KEYS
    assert d["ok"] is True
    assert d["word"] == "".join(s["signed_radius"] is None and "S" or ("L" if s["signed_radius"] > 0 else "R")
                                for s in d["segments"])
    for seg in d["segments"]:
        assert list(seg) == SEGMENT_KEYS
        assert len(seg["start"]) == 3 and len(seg["end"]) == 3
        assert (seg["center"] is None) == (seg["signed_radius"] is None)
    assert all(len(p) == 2 for p in d["changeover_points"])
    assert d["desired_length"] == length and d["r_min"] == r_min
    assert_valid_path(trajectory_from_json(d, start, goal), start, goal, length, r_min)


@pytest.mark.parametrize("length", [3.60, 4.05, 7.00, 11.15, 12.45, 14.90])
def test_path_example1(length):
    d = run_json(["path", *EX1, "--length", str(length)])
    check_path_json(d, EX1_A, ORIGIN, length)
    assert set(d) == set(PATH_KEYS)


def test_path_dubins_has_null_r2_for_the_straight():
    d = run_json(["path", *EX1, "--length", repr(L_M)])
    assert d["word"] == "RSL" and d["r2"] is None
    assert d["segments"][1]["signed_radius"] is None and d["segments"][1]["center"] is None
    check_path_json(d, EX1_A, ORIGIN, L_M)


def test_path_smoothest_and_r_min():
    d = run_json(["path", "--start", "-30", "10", "0.714", "--goal", "0", "0", "0", "--length", "44.5",
                  "--r-min", "2", "--objective", "smoothest"])
    check_path_json(d, (-30, 10, 0.714), ORIGIN, 44.5, r_min=2.0)
    assert min(abs(s["signed_radius"]) for s in d["segments"] if s["signed_radius"]) > 2.0


def test_empty_path_json_is_valid():
    d = run_json(["path", "--start", "1", "2", "3", "--goal", "1", "2", "3", "--length", "0"])
    assert d["word"] == "" and d["segments"] == [] and d["k"] is None and d["r2"] is None


def test_reach_example1():
    d = run_json(["reach", *EX1])
    assert list(d) == REACH_KEYS
    assert d["class"] == "Oc" and d["sets"] == []
    assert d["shortest"] == {"word": "RSL", "length": pytest.approx(L_M, abs=1e-8)}
    assert d["l_m"] == pytest.approx(L_M, abs=1e-8)
    assert d["l1"] == pytest.approx(4.1466, abs=1e-3) and d["l2"] == pytest.approx(6.849, abs=1e-3)
    assert d["reachable"] == [[d["l_m"], d["l1"]], [d["l2"], None]]


def test_reach_example2_has_no_gap():
    d = run_json(["reach", "--start", "-30", "10", "0.714", "--goal", "0", "0", "0"])
    assert d["class"] == "O" and "O3" in d["sets"] and d["l1"] is None and d["l2"] is None
    assert d["shortest"]["word"] == "RSL" and d["l_m"] == pytest.approx(31.809, abs=1e-3)
    assert d["reachable"] == [[d["l_m"], None]]


def test_unreachable_length_in_the_gap():
    d = run_json(["path", *EX1, "--length", "5"], expect=EXIT_UNREACHABLE)
    assert set(d) == ERROR_KEYS | {"reachable"}
    assert d["ok"] is False and d["error"] == "unreachable" and "5 m is not reachable" in d["message"]
    (lo1, hi1), (lo2, hi2) = d["reachable"]
    assert lo1 == pytest.approx(L_M, abs=1e-8) and hi1 < 5 < lo2 and hi2 is None


def test_unreachable_below_shortest():
    d = run_json(["path", *EX1, "--length", "1"], expect=EXIT_UNREACHABLE)
    assert d["reachable"][0][0] == pytest.approx(L_M, abs=1e-8)


@pytest.mark.parametrize("extra", [
    ["--length", "nan"], ["--length", "-1"], ["--length", "inf"], ["--length", "7", "--r-min", "0"],
    ["--length", "7", "--r-min", "nan"], [],  # no length at all
    ["--length", "7", "--speed", "1", "--arrival-time", "7"], ["--speed", "1"], ["--arrival-time", "3"],
    ["--speed", "0", "--arrival-time", "3"], ["--speed", "1", "--arrival-time", "-3"],
    ["--length", "abc"],  # a value that is no number: invalid_input JSON (was an argparse usage error)
])
def test_invalid_input(extra):
    d = run_json(["path", *EX1, *extra], expect=EXIT_INVALID)
    assert set(d) == ERROR_KEYS and d["ok"] is False and d["error"] == "invalid_input" and d["message"]


def test_missing_pose_is_invalid_input():
    d = run_json(["reach", "--start", "0", "0", "0"], expect=EXIT_INVALID)
    assert d["error"] == "invalid_input" and "goal" in d["message"]


@pytest.mark.parametrize("argv", [
    [], ["nope"], ["path", "--start", "1", "2", "--goal", "0", "0", "0", "--length", "3"],
    ["path", *EX1, "--length", "7", "--objective", "fastest"],
])
def test_argparse_errors_exit_non_zero(argv, capsys):
    code, out = run(argv)
    assert code == 2 and out == ""
    assert "error" in capsys.readouterr().err


def test_arrival_time_mode():
    d = run_json(["path", *EX1, "--speed", "2", "--arrival-time", "3.5"])
    check_path_json(d, EX1_A, ORIGIN, 7.0)
    assert d["speed"] == 2.0 and d["arrival_time"] == 3.5


def test_arrival_time_refusal_is_in_seconds():
    d = run_json(["path", *EX1, "--speed", "2", "--arrival-time", "2.5"], expect=EXIT_UNREACHABLE)
    assert "arrival time 2.5 s is not reachable" in d["message"] and "reachable arrival times" in d["message"]
    (lo1, hi1), (lo2, hi2) = d["reachable"]
    assert lo1 == pytest.approx(L_M / 2, abs=1e-8) and hi1 < 2.5 < lo2 and hi2 is None


BATCH_LINES = [
    {"id": 1, "start": [-3, 1, math.pi / 4], "goal": [0, 0, 0], "r_min": 1, "length": 7},
    "this is not json",
    {"id": "gap", "start": [-3, 1, math.pi / 4], "goal": [0, 0, 0], "r_min": 1, "length": 5},
    '{"id": 4, "start": [NaN, 1, 0.5], "goal": [0, 0, 0], "r_min": 1, "length": 7}',
    {"id": 5, "goal": [0, 0, 0], "length": 7},
    {"id": 6, "start": [-30, 10, 0.714], "goal": [0, 0, 0], "r_min": 1, "length": 44.5, "objective": "smoothest"},
    [1, 2, 3],
    {"id": 8, "start": [0, 0, 0], "goal": [5, 0, 0], "r_min": -1, "length": 7},
    {"id": 9, "start": [-3, 1, math.pi / 4], "goal": [0, 0, 0], "length": 7, "objective": "nope"},
]


def _batch_input(lines) -> str:
    return "\n".join(x if isinstance(x, str) else json.dumps(x) for x in lines) + "\n\n"


def test_path_batch():
    code, text = run(["path", "--batch"], _batch_input(BATCH_LINES))
    assert code == 0
    results = [strict_loads(line) for line in text.splitlines()]
    assert [r["id"] for r in results] == [1, None, "gap", 4, 5, 6, None, 8, 9]
    assert [r["ok"] for r in results] == [True, False, False, False, False, True, False, False, False]
    errors = [r["error"] for r in results if not r["ok"]]
    assert errors == ["invalid_input", "unreachable", "invalid_input", "invalid_input", "invalid_input",
                      "invalid_input", "invalid_input"]
    check_path_json({k: v for k, v in results[0].items() if k != "id"}, EX1_A, ORIGIN, 7.0)
    check_path_json({k: v for k, v in results[5].items() if k != "id"}, (-30, 10, 0.714), ORIGIN, 44.5)
    assert results[2]["reachable"][1][1] is None
    for r in results:
        if not r["ok"]:
            assert ERROR_KEYS | {"id"} <= set(r) and r["message"]


def test_reach_batch():
    lines = [{"id": "a", "start": [-3, 1, math.pi / 4], "goal": [0, 0, 0], "r_min": 1}, "{", {"id": "c"},
             {"id": "d", "start": [-30, 10, 0.714], "goal": [0, 0, 0]}]
    code, text = run(["reach", "--batch"], _batch_input(lines))
    assert code == 0
    results = [strict_loads(line) for line in text.splitlines()]
    assert [r["id"] for r in results] == ["a", None, "c", "d"]
    assert results[0]["class"] == "Oc" and results[3]["class"] == "O"
    assert [r["ok"] for r in results] == [True, False, False, True]
    assert list(results[0]) == ["id", *REACH_KEYS]


def test_batch_rejects_plot(tmp_path):
    code, _ = run(["path", "--batch", "--plot", str(tmp_path / "x.png")], "")
    assert code == EXIT_INVALID


def test_subprocess_module_entry_point():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "ccc_planner.cli", "path", *EX1, "--length", "7"],
                          capture_output=True, text=True, env=env, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    check_path_json(strict_loads(proc.stdout), EX1_A, ORIGIN, 7.0)
    proc = subprocess.run([sys.executable, "-m", "ccc_planner.cli", "path", "--batch"], input=_batch_input(BATCH_LINES),
                          capture_output=True, text=True, env=env, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert [strict_loads(line)["id"] for line in proc.stdout.splitlines()] == [1, None, "gap", 4, 5, 6, None, 8, 9]
    proc = subprocess.run([sys.executable, "-m", "ccc_planner.cli", "path", *EX1, "--length", "5"],
                          capture_output=True, text=True, env=env, timeout=60, check=False)
    assert proc.returncode == EXIT_UNREACHABLE and strict_loads(proc.stdout)["error"] == "unreachable"


def test_path_batch_in_worker_processes_prints_the_same_lines():
    """``--workers 2`` on a batch large enough for worker processes (2 tasks of PROCESS_CHUNK lines)."""
    from ccc_planner.batch import PROCESS_CHUNK

    rng = __import__("numpy").random.default_rng(21)
    lines = []
    for i in range(2 * PROCESS_CHUNK + 5):
        a = [*rng.uniform(-10, 10, 2).tolist(), float(rng.uniform(-math.pi, math.pi))]
        b = [*rng.uniform(-10, 10, 2).tolist(), float(rng.uniform(-math.pi, math.pi))]
        lines.append({"id": i, "start": a, "goal": b, "r_min": float(rng.uniform(0.5, 3)),
                      "length": float(rng.uniform(0, 40))})  # some below l_m or in a gap: refused
    lines[7] = "not json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    outputs = []
    for workers in ("1", "2"):
        proc = subprocess.run([sys.executable, "-m", "ccc_planner.cli", "path", "--batch", "--workers", workers],
                              input=_batch_input(lines), capture_output=True, text=True, env=env, timeout=120,
                              check=False)
        assert proc.returncode == 0 and "worker processes failed" not in proc.stderr, proc.stderr
        outputs.append(proc.stdout.splitlines())
    assert len(outputs[0]) == len(lines) and outputs[1] == outputs[0]
    results = [strict_loads(line) for line in outputs[0]]
    assert 0 < sum(r["ok"] for r in results) < len(lines) - 1 and results[7]["error"] == "invalid_input"


@pytest.mark.parametrize("workers", ["0", "two"])
def test_bad_worker_count_is_a_usage_error(workers, capsys):
    code, out = run(["path", "--batch", "--workers", workers], "")
    assert code == 2 and out == "" and "--workers" in capsys.readouterr().err
