"""In-process tests of the node's ``~/plan_fleet`` service (issue 12, ccc_planner_msgs/srv/PlanFleet).

The node under test is spun by its own :class:`~ccc_planner.ros.runtime.GuardedExecutor` (services on worker
threads, as ``ccc_planner_node`` runs it); the probe client lives in the module's RosEnv (see ros_helpers).
Expected arrival times come from test/fleet_cases.py's oracle (reachable_lengths intervals intersected
pairwise), not from ccc_planner.fleet; every Path and trajectory is checked independently.
"""

from __future__ import annotations

import math
import os
import threading

import numpy as np
import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from ccc_planner_msgs.msg import FleetVehicle  # noqa: E402
from ccc_planner_msgs.srv import ComputePath, PlanFleet  # noqa: E402
from fleet_cases import EX1_GOAL, EX1_START, oracle_feasible, vehicle_times  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from ros_helpers import (  # noqa: E402
    NodeProcess,
    RosEnv,
    TrajectoryView,
    check_sampled_path,
    pose_msg,
    stamp_ns,
    unique_namespace,
    wait_for,
)
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402
from ccc_planner.ros import fleet_service  # noqa: E402
from ccc_planner.ros.fleet_service import MAX_FLEET_VEHICLES  # noqa: E402
from ccc_planner.ros.node import CCCPlannerNode  # noqa: E402
from ccc_planner.ros.runtime import SERVICE_QOS, GuardedExecutor, UnexpectedErrors  # noqa: E402

pytestmark = pytest.mark.ros

R = PlanFleet.Response
#: The node's parameters: vehicle "c" below leaves r_min and speed 0, so it gets these.
NODE_R_MIN, NODE_SPEED, STEP = 1.2, 1.25, 0.05
T0_NS = 1_000_500_000_000  # departure stamp of the stamped requests: 1000.5 s
#: The fleet: "a" is the paper's Example 1 (class Oc: a gap in its reachable lengths), "b" is faster and
#: arrives 1 s after T, "c" uses the node's r_min and speed and arrives 0.5 s before T.
FLEET = [
    {"id": "a", "start": EX1_START, "goal": EX1_GOAL, "r_min": 1.0, "speed": 1.0, "offset": 0.0},
    {"id": "b", "start": (0.0, -4.0, 0.0), "goal": (6.0, -3.0, 0.5), "r_min": 1.5, "speed": 2.0, "offset": 1.0},
    {"id": "c", "start": (-2.0, 4.0, -1.0), "goal": (3.0, 5.0, 1.0), "r_min": 0.0, "speed": 0.0, "offset": -0.5},
]


def effective(vehicle: dict) -> dict:
    """The vehicle as the node must read it (r_min and speed 0 = the node's parameters)."""
    return dict(vehicle, r_min=vehicle["r_min"] or NODE_R_MIN, speed=vehicle["speed"] or NODE_SPEED)


def vehicle_msg(vehicle: dict, frame: str = "map", stamp: int = T0_NS) -> FleetVehicle:
    return FleetVehicle(id=vehicle["id"], start=pose_msg(*vehicle["start"], frame=frame, stamp_ns=stamp),
                        goal=pose_msg(*vehicle["goal"], frame=frame), r_min=float(vehicle["r_min"]),
                        speed=float(vehicle["speed"]), offset=float(vehicle["offset"]))


def fleet_request(fleet: list[dict] = FLEET, stamp: int = T0_NS, **fields: object) -> PlanFleet.Request:
    return PlanFleet.Request(vehicles=[vehicle_msg(v, stamp=stamp) for v in fleet], **fields)


class ServedNode:
    """A planner node in a unique namespace, spun by its own GuardedExecutor in a thread."""

    def __init__(self, ros: RosEnv, **params: object) -> None:
        self.ns = unique_namespace("fleet")
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = CCCPlannerNode(context=ros.context, namespace=self.ns, parameter_overrides=overrides,
                                   cli_args=["--ros-args", "-r", f"/clock:={self.ns}/clock"])
        self.executor = GuardedExecutor(UnexpectedErrors(self.node.get_logger()), context=ros.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, name="fleet-node", daemon=True)
        self.thread.start()
        self.fqn = self.node.get_fully_qualified_name()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=5.0)
        self.thread.join(timeout=5.0)
        self.node.destroy_node()


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


@pytest.fixture(scope="module")
def planner(ros):
    served = ServedNode(ros, minimum_turning_radius=NODE_R_MIN, speed=NODE_SPEED, path_resolution=STEP)
    yield served
    served.close()


def flat_times(intervals: list) -> list[float]:
    """TimeInterval messages or (lower, upper) pairs as one flat list, for pytest.approx."""
    return [float(x) for t in intervals for x in ((t.lower, t.upper) if hasattr(t, "lower") else t)]


def call(ros: RosEnv, planner: ServedNode, request: PlanFleet.Request) -> PlanFleet.Response:
    return ros.call(PlanFleet, f"{planner.fqn}/plan_fleet", request)


def check_plan(resp: PlanFleet.Response, fleet: list[dict], arrival: float, t0_ns: int, frame: str = "map") -> None:
    """Every per-vehicle output of a successful response, checked independently of the planner."""
    assert resp.error_code == R.NONE, resp.error_msg
    assert resp.error_msg == ""
    assert stamp_ns(resp.departure) == t0_ns
    assert resp.arrival_time == pytest.approx(arrival, abs=1e-9)
    assert list(resp.ids) == [v["id"] for v in fleet]
    assert len(resp.paths) == len(resp.trajectories) == len(resp.lengths) == len(resp.arrival_times) == len(fleet)
    for vehicle, path, traj, length, arrives in zip(map(effective, fleet), resp.paths, resp.trajectories,
                                                    resp.lengths, resp.arrival_times):
        travel = arrival + vehicle["offset"]
        assert arrives == pytest.approx(travel, abs=1e-9)
        assert length == pytest.approx(vehicle["speed"] * travel, rel=1e-9)
        check_sampled_path(path, vehicle["start"], vehicle["goal"], length, vehicle["r_min"], resp.path_step, frame)
        stamps = [stamp_ns(p.header.stamp) for p in path.poses]
        assert stamps[0] == t0_ns
        assert all(b > a for a, b in zip(stamps, stamps[1:])), "pose stamps must increase along the path"
        assert abs(stamps[-1] - t0_ns - round(travel * 1e9)) <= 10, "the last pose is stamped t0 + T + offset"
        assert traj.header.frame_id == frame and traj.r_min == vehicle["r_min"]
        assert_valid_path(TrajectoryView(traj), vehicle["start"], vehicle["goal"], length, vehicle["r_min"])
    if len(fleet) > 1:
        check_separation(resp)


def test_three_vehicles_with_an_oc_gap_arrive_at_the_independent_earliest_time(ros, planner):
    fleet = [effective(v) for v in FLEET]
    feasible = oracle_feasible(fleet, 0.0)
    firsts = [vehicle_times(v)[0][0] for v in fleet]
    assert feasible[0][0] > max(firsts) + 0.1, "the test needs the gap of 'a' to decide the arrival time"
    resp = call(ros, planner, fleet_request())
    check_plan(resp, FLEET, feasible[0][0], T0_NS)
    assert flat_times(resp.feasible_times) == pytest.approx(flat_times(feasible), abs=1e-9)
    assert resp.desired_time_met and resp.note == ""
    assert resp.path_step == STEP


def check_separation(resp: PlanFleet.Response) -> None:
    """min_separation against a scan of the returned Paths: positions interpolated by pose stamp (chords: off
    from the arcs by at most step^2 / (8 r_min)) at every sample time k dt while both vehicles travel."""
    dt = resp.separation_time_step
    t0 = stamp_ns(resp.departure)
    tracks = []
    for path in resp.paths:
        seconds = np.array([(stamp_ns(p.header.stamp) - t0) / 1e9 for p in path.poses])
        tracks.append((seconds, np.array([p.pose.position.x for p in path.poses]),
                       np.array([p.pose.position.y for p in path.poses])))
    times = np.arange(0.0, max(resp.arrival_times) + dt, dt)
    at = [np.interp(times, s, x) + 1j * np.interp(times, s, y) for s, x, y in tracks]
    best = math.inf
    for i in range(len(at)):
        for j in range(i + 1, len(at)):
            live = (times <= resp.arrival_times[i] + 1e-12) & (times <= resp.arrival_times[j] + 1e-12)
            best = min(best, float(np.min(np.abs(at[i] - at[j])[live])))
    tol = 2 * resp.path_step**2 / 8 + 1e-9
    assert resp.min_separation == pytest.approx(best, abs=tol)
    i, j = (list(resp.ids).index(ident) for ident in resp.separation_ids)
    k = int(round(resp.separation_time / dt))
    assert abs(abs(at[i][k] - at[j][k]) - resp.min_separation) <= tol, "the named pair is that far apart then"


def test_zero_stamps_depart_at_the_node_clock_now(ros, planner):
    before = planner.node.get_clock().now().nanoseconds
    resp = call(ros, planner, fleet_request(stamp=0))
    after = planner.node.get_clock().now().nanoseconds
    assert before <= stamp_ns(resp.departure) <= after
    check_plan(resp, FLEET, oracle_feasible([effective(v) for v in FLEET], 0.0)[0][0], stamp_ns(resp.departure))
    assert stamp_ns(resp.paths[0].header.stamp) == stamp_ns(resp.departure)


def test_desired_time_in_the_gap_moves_to_the_nearest_feasible_time(ros, planner):
    fleet = [effective(v) for v in FLEET]
    (a_low, a_high), (a_restart, _) = vehicle_times(fleet[0])
    gap_time = 0.5 * (a_high + a_restart)
    assert not any(lo <= gap_time <= hi for lo, hi in oracle_feasible(fleet, 0.0))
    resp = call(ros, planner, fleet_request(has_desired_time=True, desired_time=gap_time))
    nearest = oracle_feasible(fleet, 0.0)[0][0]
    check_plan(resp, FLEET, nearest, T0_NS)
    assert not resp.desired_time_met and "not feasible" in resp.note
    wanted = nearest + 2.5
    resp = call(ros, planner, fleet_request(has_desired_time=True, desired_time=wanted))
    check_plan(resp, FLEET, wanted, T0_NS)
    assert resp.desired_time_met and resp.note == ""


def test_a_window_with_no_common_time_is_infeasible_time_with_the_feasible_times(ros, planner):
    fleet = [effective(v) for v in FLEET]
    everywhere = oracle_feasible(fleet)
    resp = call(ros, planner, fleet_request(earliest=1.0, has_latest=True, latest=everywhere[0][0] - 0.5))
    assert resp.error_code == R.INFEASIBLE_TIME, resp.error_msg
    assert "no common arrival time in the window" in resp.error_msg
    assert flat_times(resp.feasible_times) == pytest.approx(flat_times(everywhere), abs=1e-9)
    assert math.isnan(resp.arrival_time) and math.isnan(resp.min_separation)
    assert not resp.paths and not resp.trajectories and not resp.ids


def test_a_latest_bound_in_the_window_is_kept(ros, planner):
    fleet = [effective(v) for v in FLEET]
    first = oracle_feasible(fleet, 0.0)[0][0]
    resp = call(ros, planner, fleet_request(earliest=first + 1.0, has_latest=True, latest=first + 3.0))
    check_plan(resp, FLEET, first + 1.0, T0_NS)
    assert flat_times(resp.feasible_times) == pytest.approx([first + 1.0, first + 3.0], abs=1e-9)


def _vehicle_change(index: int, **changes: object):
    def change(request: PlanFleet.Request) -> None:
        vehicle = request.vehicles[index]
        for field, value in changes.items():
            target = vehicle
            for part in field.split(".")[:-1]:
                target = getattr(target, part)
            setattr(target, field.split(".")[-1], value)

    return change


def _request_change(**changes: object):
    def change(request: PlanFleet.Request) -> None:
        for field, value in changes.items():
            setattr(request, field, value)

    return change


def _too_many(request: PlanFleet.Request) -> None:
    request.vehicles = [vehicle_msg(dict(FLEET[0], id=f"v{i}")) for i in range(MAX_FLEET_VEHICLES + 1)]


def _empty_id_after_id_1(request: PlanFleet.Request) -> None:
    """Vehicle 1 without an id gets the id "1", which vehicle 0 already has."""
    request.vehicles[0].id, request.vehicles[1].id = "1", ""


def _empty(request: PlanFleet.Request) -> None:
    request.vehicles = []


BAD_REQUESTS = {
    "nan_position": (_vehicle_change(1, **{"start.pose.position.x": math.nan}), R.INVALID_INPUT,
                     "vehicles[1] (id 'b').start.pose.position.x"),
    "inf_goal": (_vehicle_change(2, **{"goal.pose.position.y": math.inf}), R.INVALID_INPUT,
                 "vehicles[2] (id 'c').goal.pose.position.y"),
    "bad_quaternion": (_vehicle_change(0, **{"goal.pose.orientation.w": 0.0}), R.INVALID_INPUT,
                       "vehicles[0] (id 'a').goal.pose.orientation"),
    "mixed_frames": (_vehicle_change(2, **{"start.header.frame_id": "odom", "goal.header.frame_id": "odom"}),
                     R.FRAME_MISMATCH, "vehicles[2] (id 'c').start.header.frame_id"),
    "start_goal_frames": (_vehicle_change(1, **{"goal.header.frame_id": "odom"}), R.FRAME_MISMATCH,
                          "vehicles[1] (id 'b').goal.header.frame_id"),
    "empty_frame": (_vehicle_change(0, **{"start.header.frame_id": ""}), R.INVALID_INPUT,
                    "vehicles[0] (id 'a').start.header.frame_id"),
    "empty_list": (_empty, R.INVALID_INPUT, "invalid vehicles"),
    "over_cap": (_too_many, R.INVALID_INPUT, f"at most {MAX_FLEET_VEHICLES} vehicles"),
    "bad_objective": (_request_change(objective="fastest"), R.INVALID_INPUT, "invalid objective = 'fastest'"),
    "negative_speed": (_vehicle_change(2, speed=-1.0), R.INVALID_INPUT, "vehicles[2] (id 'c').speed"),
    "nan_speed": (_vehicle_change(0, speed=math.nan), R.INVALID_INPUT, "vehicles[0] (id 'a').speed"),
    "negative_r_min": (_vehicle_change(1, r_min=-2.0), R.INVALID_INPUT, "vehicles[1] (id 'b').r_min"),
    "nan_offset": (_vehicle_change(1, offset=math.nan), R.INVALID_INPUT, "vehicles[1] (id 'b').offset"),
    "duplicate_id": (_vehicle_change(2, id="a"), R.INVALID_INPUT, "repeats the id of vehicles[0]"),
    "empty_id_is_the_index": (_empty_id_after_id_1, R.INVALID_INPUT, "repeats the id of vehicles[0]"),
    "unequal_departures": (_vehicle_change(1, **{"start.header.stamp.sec": 7}), R.INVALID_INPUT,
                           "vehicles[1] (id 'b').start.header.stamp"),
    "nan_earliest": (_request_change(earliest=math.nan), R.INVALID_INPUT, "invalid earliest"),
    "latest_without_flag": (_request_change(latest=5.0), R.INVALID_INPUT, "has_latest"),
    "inf_latest": (_request_change(has_latest=True, latest=math.inf), R.INVALID_INPUT, "invalid latest"),
    "latest_before_earliest": (_request_change(earliest=3.0, has_latest=True, latest=2.0), R.INVALID_INPUT,
                               "must be >= earliest"),
    "desired_without_flag": (_request_change(desired_time=5.0), R.INVALID_INPUT, "has_desired_time"),
    "desired_outside_window": (_request_change(has_latest=True, latest=10.0, has_desired_time=True,
                                               desired_time=11.0), R.INVALID_INPUT, "invalid desired_time"),
}


@pytest.mark.parametrize("name", list(BAD_REQUESTS))
def test_bad_input_is_refused_naming_the_vehicle_and_field(ros, planner, name):
    change, code, text = BAD_REQUESTS[name]
    request = fleet_request()
    change(request)
    resp = call(ros, planner, request)
    assert resp.error_code == code, resp.error_msg
    assert text in resp.error_msg, resp.error_msg
    assert not resp.paths and math.isnan(resp.arrival_time)


def test_inputs_outside_global_frame_are_refused(ros):
    served = ServedNode(ros, global_frame="odom")
    try:
        resp = ros.call(PlanFleet, f"{served.fqn}/plan_fleet", fleet_request())
    finally:
        served.close()
    assert resp.error_code == R.FRAME_MISMATCH and "vehicles[0] (id 'a')" in resp.error_msg, resp.error_msg
    assert "global_frame 'odom'" in resp.error_msg


def test_no_time_source_under_sim_time_is_unknown(ros):
    served = ServedNode(ros, minimum_turning_radius=NODE_R_MIN, speed=NODE_SPEED, use_sim_time=True)
    try:
        resp = ros.call(PlanFleet, f"{served.fqn}/plan_fleet", fleet_request(stamp=0))
        stamped = ros.call(PlanFleet, f"{served.fqn}/plan_fleet", fleet_request())
    finally:
        served.close()
    assert resp.error_code == R.UNKNOWN and "no time source" in resp.error_msg
    check_plan(stamped, FLEET, oracle_feasible([effective(v) for v in FLEET], 0.0)[0][0], T0_NS)


def test_long_paths_are_sampled_within_the_pose_cap(ros, planner, monkeypatch):
    """Paths holding more poses together than the cap (lowered here, to keep the test fast) are coarsened."""
    cap = 3000
    monkeypatch.setattr(fleet_service, "MAX_FLEET_PATH_POSES", cap)
    desired = 40.0
    lengths = [v["speed"] * (desired + v["offset"]) for v in map(effective, FLEET)]
    assert sum(lengths) / STEP > cap, "the test needs Paths beyond the cap at path_resolution"
    resp = call(ros, planner, fleet_request(has_desired_time=True, desired_time=desired))
    check_plan(resp, FLEET, desired, T0_NS)
    assert resp.path_step > STEP
    assert sum(len(p.poses) for p in resp.paths) <= cap


def test_a_burst_of_50_calls_is_answered_and_compute_path_still_serves(ros):
    """50 calls in flight at once (the node's worker threads, SERVICE_QOS queues): 50 valid answers, then the
    node still serves compute_path. A coarse path_resolution keeps the 50 responses small."""
    step = 0.2
    served = ServedNode(ros, minimum_turning_radius=NODE_R_MIN, speed=NODE_SPEED, path_resolution=step)
    client = ros.probe.create_client(PlanFleet, f"{served.fqn}/plan_fleet", qos_profile=SERVICE_QOS)
    try:
        assert client.wait_for_service(timeout_sec=10.0)
        desired = [oracle_feasible([effective(v) for v in FLEET], 0.0)[0][0] + 0.1 * i for i in range(50)]
        futures = [client.call_async(fleet_request(has_desired_time=True, desired_time=t)) for t in desired]
        assert wait_for(lambda: all(f.done() for f in futures), 60.0), \
            f"{sum(f.done() for f in futures)}/50 answered"
        for future, t in zip(futures, desired):
            check_plan(future.result(), FLEET, t, T0_NS)
            assert future.result().path_step == step
        start, goal = (0.0, 0.0, 0.0), (3.0, 2.0, math.pi / 2)
        length = reachable_lengths(start, goal, NODE_R_MIN).intervals[-1][0] + 3.0
        resp = ros.call(ComputePath, f"{served.fqn}/compute_path",
                        ComputePath.Request(start=pose_msg(*start), goal=pose_msg(*goal), desired_length=length))
    finally:
        ros.run_in_executor(lambda: ros.probe.destroy_client(client))
        served.close()
    assert resp.error_code == ComputePath.Response.NONE, resp.error_msg
    check_sampled_path(resp.path, start, goal, length, NODE_R_MIN, step, "map")
    assert_valid_path(TrajectoryView(resp.trajectory), start, goal, length, NODE_R_MIN)


def test_a_single_vehicle_has_no_separation(ros, planner):
    resp = call(ros, planner, fleet_request(FLEET[:1]))
    check_plan(resp, FLEET[:1], vehicle_times(effective(FLEET[0]))[0][0], T0_NS)
    assert math.isnan(resp.min_separation) and list(resp.separation_ids) == []


def test_an_arrival_stamp_beyond_builtin_time_is_refused_naming_the_vehicle(ros, planner):
    """t0 near the int32 end of builtin_interfaces/Time: the last pose of vehicle 'b' (arrives 1 s after T)
    cannot be stamped."""
    t0 = (2**31 - 10) * 1_000_000_000
    resp = call(ros, planner, fleet_request(stamp=t0, has_desired_time=True, desired_time=9.5))
    assert resp.error_code == R.INVALID_INPUT, resp.error_msg
    assert "vehicles[1] (id 'b') arrival stamp" in resp.error_msg and "builtin_interfaces/Time" in resp.error_msg
    assert not resp.paths


def test_the_vehicle_cap_itself_is_accepted():
    """Exactly MAX_FLEET_VEHICLES pass the request checks (planning them is not needed to show it)."""
    from ccc_planner.ros.parameters import Config

    cfg = Config(r_min=NODE_R_MIN, path_resolution=STEP, global_frame="", objective="paper",
                 clear_on_failure=True, speed=NODE_SPEED)
    vehicles = [dict(FLEET[i % 3], id=f"v{i}") for i in range(MAX_FLEET_VEHICLES)]
    fleet = fleet_service.fleet_request(fleet_request(vehicles), cfg)
    assert len(fleet.vehicles) == MAX_FLEET_VEHICLES and fleet.departure_ns == T0_NS and fleet.frame == "map"
    assert fleet.vehicles[2].speed == NODE_SPEED and fleet.vehicles[2].r_min == NODE_R_MIN


def test_error_codes_of_fleet_refusals():
    from ccc_planner.errors import UnreachableLengthError
    from ccc_planner.fleet import InfeasibleArrivalError
    from ccc_planner.ros import convert

    assert convert.error_code(InfeasibleArrivalError([(1.0, 2.0)], (3.0, 4.0))) == R.INFEASIBLE_TIME
    assert convert.error_code(UnreachableLengthError(1.0, [(2.0, 3.0)])) == R.INFEASIBLE_LENGTH
    assert [(t.lower, t.upper) for t in convert.time_intervals_to_msg([(1.0, math.inf)])] == [(1.0, math.inf)]


def test_the_installed_node_serves_plan_fleet(ros, tmp_path):
    """ccc_planner_node (main(): GuardedExecutor, worker threads) answers ~/plan_fleet and exits cleanly."""
    with NodeProcess(ros.domain_id, tmp_path / "node.log", "-p", f"speed:={NODE_SPEED}",
                     "-p", f"minimum_turning_radius:={NODE_R_MIN}") as node:
        resp = ros.call(PlanFleet, f"{node.ns}/ccc_planner/plan_fleet", fleet_request(), timeout=30.0)
        check_plan(resp, FLEET, oracle_feasible([effective(v) for v in FLEET], 0.0)[0][0], T0_NS)
    assert node.proc.returncode == 0, node.text()
    assert "Traceback" not in node.text(), node.text()
