"""Replay every sample bag through ccc_planner_node and check every recorded output.

Per bag: the node runs as a child process (its installed executable) in a unique namespace on a unique
ROS_DOMAIN_ID, ``ccc-bag record`` (child process) records its outputs into a temporary bag, and
``ccc-bag play`` runs in this process (remapping the bag's input topics into the namespace). The recorded
bag is then read with rosbags: one path / trajectory / marker array per planning request, valid paths
for reachable lengths (start, goal, length within the chord bound; the CCCTrajectory re-checked by
test/validator.py), refusals (WARN diagnostic, empty Path, lone DELETEALL, no segments) for the rest,
and the node alive at the end and exiting 0 on SIGINT. The mcap bag runs under sim time with /clock.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import zlib
from pathlib import Path

import pytest
from ros_helpers import TrajectoryView, check_sampled_path, stamp_ns
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML
from validator import assert_valid_path

from ccc_planner import Pose, reachable_lengths

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import demo  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]

R_MIN = 1.0
CLOCK_HZ = 50.0
STEP = 0.05  # the node's default path_resolution [m]
DELETEALL = 3
WARN = 1
#: bag -> (sim time with /clock?, recorder storage)
CASES = {"elongation_mcap": (True, "sqlite3"), "arrival_sqlite3": (False, "mcap")}


def expectation(req: demo.Request) -> str:
    """What the node must do: "plan", or the refusal kind "frame" / "nan" / "unreachable"."""
    if req.start[3] != req.goal[3]:
        return "frame"
    if not all(math.isfinite(v) for v in (*req.start[:3], *req.goal[:3])):
        return "nan"
    intervals = reachable_lengths(Pose(*req.start[:3]), Pose(*req.goal[:3]), R_MIN).intervals
    return "plan" if any(lo <= req.length <= hi for lo, hi in intervals) else "unreachable"


#: words a refusal's diagnostic message must contain
REFUSAL_WORDS = {"frame": "frame_id", "nan": "nan", "unreachable": "not reachable"}


def check_plan(o: demo.Outcome, sim_time: bool) -> None:
    req = o.request
    check_sampled_path(o.path, req.start[:3], req.goal[:3], req.length, R_MIN, STEP, "map")
    view = TrajectoryView(o.trajectory)
    assert_valid_path(view, req.start[:3], req.goal[:3], req.length, R_MIN)
    t = o.trajectory
    assert (t.header.frame_id, t.r_min) == ("map", R_MIN)
    assert t.desired_length == pytest.approx(req.length, rel=1e-12)
    assert len(t.segments) <= 3 and len(t.changeover_points) <= 2
    assert o.markers.markers and not (len(o.markers.markers) == 1 and o.markers.markers[0].action == DELETEALL)
    planned = f"planned {t.word} of length {t.length:.6g} m"
    statuses = [s for s in o.diagnostics if s.level == 0 and s.message.startswith(planned)]
    assert statuses, f"no OK diagnostic for request {req}: {[s.message for s in o.diagnostics]}"
    if req.kind == "time":  # poses stamped with the arrival time at SPEED
        duration = stamp_ns(o.path.poses[-1].header.stamp) - stamp_ns(o.path.poses[0].header.stamp)
        assert duration == pytest.approx(req.length / demo.SPEED * 1e9, abs=1e3)
    if sim_time:  # the node's clock followed /clock from the bag (one /clock tick = 1 / CLOCK_HZ s of bag time)
        lag = stamp_ns(o.path.header.stamp) - req.bag_ns
        assert -3e9 / CLOCK_HZ <= lag < 0.5e9, f"output stamp {lag / 1e9:+.3f} s from the request's bag time"
    else:
        assert abs(stamp_ns(o.path.header.stamp) - time.time_ns()) < 120e9, "not stamped with the wall clock"


def check_refusal(o: demo.Outcome, kind: str) -> None:
    assert o.path.poses == [], "clear_on_failure: the Path must be empty"
    assert [m.action for m in o.markers.markers] == [DELETEALL]
    assert o.trajectory.segments == [] and o.trajectory.word == ""
    text = o.refusal()
    assert text, f"no WARN diagnostic for {o.request}: {[(s.level, s.message) for s in o.diagnostics]}"
    assert REFUSAL_WORDS[kind] in text, text


def _domain_id(name: str) -> str:
    return str(150 + (os.getpid() * 3 + zlib.crc32(name.encode())) % 60)


@pytest.mark.parametrize("name", sorted(CASES))
def test_replay_sample_bag_through_the_node(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ros_env: None
) -> None:
    sim_time, storage = CASES[name]
    monkeypatch.setenv("ROS_DOMAIN_ID", _domain_id(name))
    monkeypatch.setenv("ROS_PYTHON_CHECK_FIELDS", "1")
    bag_path = REPO / "examples" / "bags" / name
    result = demo.replay(
        bag_path, tmp_path / "recorded", namespace=f"/bagtest{os.getpid()}_{name}", sim_time=sim_time,
        clock_hz=CLOCK_HZ, storage=storage,
    )
    logs = f"--- node ---\n{result.node_log}\n--- recorder ---\n{result.recorder_log}"
    assert result.play_status == 0, logs
    assert result.node_alive_at_end, logs
    assert (result.recorder_status, result.node_status) == (0, 0), logs

    found = demo.outcomes(result)
    assert len(found) == len(result.requests) >= 6, logs
    kinds = [expectation(o.request) for o in found]
    assert {"plan", "unreachable", "nan"} <= set(kinds)
    meta = YAML(typ="safe").load((bag_path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = json.loads(meta["custom_data"]["ccc_planner.expected"])
    assert expected == ["plan" if k == "plan" else "refuse" for k in kinds]
    with Reader(result.recorded) as reader:
        durability = {c.topic.rsplit("/", 1)[-1]: c.ext.offered_qos_profiles[0].durability for c in reader.connections}
        counts = {c.topic.rsplit("/", 1)[-1]: c.msgcount for c in reader.connections}
    # every recorded output is one of the outcomes checked below: exactly one of each per request
    n = len(result.requests)
    assert {k: counts[k] for k in ("path", "changeover_markers", "trajectory")} == {
        "path": n, "changeover_markers": n, "trajectory": n,
    }, counts
    assert durability == {
        "path": QosDurability.TRANSIENT_LOCAL, "changeover_markers": QosDurability.TRANSIENT_LOCAL,
        "trajectory": QosDurability.TRANSIENT_LOCAL, "diagnostics": QosDurability.VOLATILE,
    }
    for o, kind in zip(found, kinds):
        assert o.planned == (kind == "plan"), f"request {o.request}: expected {kind}"
        if kind == "plan":
            check_plan(o, sim_time)
        else:
            check_refusal(o, kind)
