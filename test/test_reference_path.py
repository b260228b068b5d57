"""A path read back as the reference of ``nearest``: ``geometry.trajectory_from_dict`` and ``ccc-plan path
--objective continuous|nearest [--reference]`` (single and batch)."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_cli import run, run_json, trajectory_from_json
from validator import assert_valid_path

from ccc_planner import InvalidInputError, plan, reachable_lengths, trajectory_from_dict
from ccc_planner.replanning import family_of

EXAMPLE1 = ((0.0, 0.0, 0.0), (3.0, 1.0, 1.0))


def _json_round_trip(traj) -> dict:
    return json.loads(json.dumps({"ok": True, **traj.to_dict()}, allow_nan=False, default=str).replace("Infinity",
                                                                                                   "null"))


coordinate = st.floats(-20.0, 20.0, allow_nan=False)
heading = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(coordinate, coordinate, heading, heading, st.floats(0.5, 3.0), st.floats(1.0, 2.5))
def test_a_printed_path_reads_back_as_the_same_path(x, y, th0, th1, r_min, stretch):
    start, goal = (0.0, 0.0, th0), (x, y, th1)
    reach = reachable_lengths(start, goal, r_min)
    length = max(reach.intervals[-1][0], reach.l_m) * stretch
    traj = plan(start, goal, length, r_min)
    back = trajectory_from_dict(_json_round_trip(traj))
    assert_valid_path(back, start, goal, length, r_min)
    assert back.word == traj.word and family_of(back) == family_of(traj)
    assert (back.r1, back.r3) == (traj.r1, traj.r3) and (math.isnan(traj.k) or back.k == traj.k)
    assert back.to_dict() == traj.to_dict()  # bit for bit: the given ends and centres are kept


def _example_dict() -> dict:
    return _json_round_trip(plan(*EXAMPLE1, 9.5, 1.0))


@pytest.mark.parametrize(("edit", "field"), [
    (lambda d: d.pop("segments"), "reference.segments"),
    (lambda d: d.update(segments=[]), "reference.segments"),
    (lambda d: d.update(segments=d["segments"] * 2), "reference.segments"),
    (lambda d: d.update(r_min=-1.0), "reference.r_min"),
    (lambda d: d.update(r_min="1"), "reference.r_min"),
    (lambda d: d["segments"][1].update(start=[9.0, 9.0, 0.0]), "reference.segments[1].start"),
    (lambda d: d["segments"][0].update(angle=d["segments"][0]["angle"] + 0.1), "reference.segments[0].angle"),
    (lambda d: d["segments"][0].update(signed_radius=0.0), "reference.segments[0].signed_radius"),
    (lambda d: d["segments"][0].update(length=float("nan")), "reference.segments[0].length"),
    (lambda d: d["segments"][2].update(start="here"), "reference.segments[2].start"),
    (lambda d: d.update(segments=[7]), "reference.segments[0]"),
    (lambda d: d["segments"][0].update(end=[0.0, 0.0, 0.0]), "reference.segments[0].end"),
    (lambda d: d["segments"][1].update(center=[1.0, 2.0]), "reference.segments[1].center"),
    (lambda d: d["segments"][1].update(center=[1.0]), "reference.segments[1].center"),
    (lambda d: d["segments"][1].update(center=[None, 2.0]), "reference.segments[1].center[0]"),
])
def test_an_edited_path_is_refused_naming_the_field(edit, field):
    d = _example_dict()
    edit(d)
    with pytest.raises(InvalidInputError) as info:
        trajectory_from_dict(d)
    assert info.value.name == field


def test_not_a_path_is_refused():
    for value in (None, [], "path", 3.0):
        with pytest.raises(InvalidInputError, match="reference"):
            trajectory_from_dict(value)


def test_cli_nearest_keeps_the_reference_family(tmp_path):
    start, goal = EXAMPLE1
    first = run_json(["path", "--start", *map(str, start), "--goal", *map(str, goal), "--length", "9.5"])
    (tmp_path / "ref.json").write_text(json.dumps(first))
    reference = trajectory_from_json(first, start, goal)
    # a replan from a point on the reference (its first changeover), 1 % longer than the remainder
    rest_start = (*first["segments"][1]["start"][:2], first["segments"][1]["start"][2])
    rest_length = 9.5 - first["segments"][0]["length"]
    out = run_json(["path", "--start", *map(repr, rest_start), "--goal", *map(str, goal), "--length",
                    repr(rest_length * 1.01), "--objective", "nearest", "--reference", str(tmp_path / "ref.json")])
    replan = trajectory_from_json(out, rest_start, goal)
    assert_valid_path(replan, rest_start, goal, rest_length * 1.01, 1.0)
    assert family_of(replan) == family_of(reference)


def test_cli_continuous_path_is_valid():
    start, goal = EXAMPLE1
    out = run_json(["path", "--start", *map(str, start), "--goal", *map(str, goal), "--length", "9.2",
                    "--objective", "continuous"])
    assert_valid_path(trajectory_from_json(out, start, goal), start, goal, 9.2, 1.0)


@pytest.mark.parametrize(("argv", "message"), [
    (["--objective", "nearest"], "needs --reference"),
    (["--reference", "x.json"], "only with --objective nearest"),
    (["--objective", "nearest", "--reference", "/no/such/file.json"], "cannot be read"),
])
def test_cli_reference_misuse_is_invalid_input(argv, message):
    start, goal = EXAMPLE1
    code, text = run(["path", "--start", *map(str, start), "--goal", *map(str, goal), "--length", "9.5", *argv])
    out = json.loads(text)
    assert code == 2 and out["error"] == "invalid_input" and message in out["message"]


@pytest.mark.parametrize("content", [b"", b"[1, 2]", b"{\"segments\": [", b"\xff\xfe", b"[" * 100 + b"]" * 100,
                                     b"{\"ok\": false, \"error\": \"unreachable\", \"message\": \"no\"}"])
def test_cli_bad_reference_file_is_invalid_input(tmp_path, content):
    (tmp_path / "ref.json").write_bytes(content)
    start, goal = EXAMPLE1
    code, text = run(["path", "--start", *map(str, start), "--goal", *map(str, goal), "--length", "9.5",
                      "--objective", "nearest", "--reference", str(tmp_path / "ref.json")])
    out = json.loads(text)
    assert code == 2 and out["error"] == "invalid_input" and "reference" in out["message"]


def test_batch_lines_with_replanning_objectives():
    start, goal = EXAMPLE1
    first = run_json(["path", "--start", *map(str, start), "--goal", *map(str, goal), "--length", "9.5"])
    lines = [
        {"id": 1, "start": start, "goal": goal, "length": 9.45, "objective": "nearest", "reference": first},
        {"id": 2, "start": start, "goal": goal, "length": 9.45, "objective": "nearest"},
        {"id": 3, "start": start, "goal": goal, "length": 9.45, "objective": "continuous"},
        {"id": 4, "start": start, "goal": goal, "length": 9.45, "reference": first},
        {"id": 5, "start": start, "goal": goal, "length": 9.45, "objective": "nearest", "reference": {"r_min": 1}},
        {"id": 6, "start": start, "goal": goal, "length": 9.45},
    ]
    code, text = run(["path", "--batch"], "\n".join(json.dumps(line) for line in lines) + "\n")
    results = {r["id"]: r for r in map(json.loads, text.splitlines())}
    assert code == 0 and sorted(results) == [1, 2, 3, 4, 5, 6]
    for i in (1, 3, 6):
        assert results[i]["ok"], results[i]
        assert_valid_path(trajectory_from_json(results[i], start, goal), start, goal, 9.45, 1.0)
    assert family_of(trajectory_from_json(results[1], start, goal)) == family_of(
        trajectory_from_json(first, start, goal))
    for i in (2, 4, 5):
        assert results[i]["error"] == "invalid_input" and "reference" in results[i]["message"]
