"""The arrival controller (ccc_planner/arrival.py, issue 13): deadlines, replans, arrival, closed loop.

Every plan a test gets goes through the independent validator (test/validator.py). The closed-loop tests drive
``tracking.Follower`` (the kinematics of ``ccc_vehicle_sim``) at 50 Hz odometry, publishing each plan as the
node does (poses every 0.05 m, stamped at ``start_ns + s / speed``, the exact arcs), with the plan reaching the
vehicle 0, 1 or 3 odometry periods after the odometry it was planned from.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner import InvalidInputError, reachable_lengths
from ccc_planner.arrival import (
    ArrivalController,
    ArrivalPlan,
    ArrivalSettings,
    Outcome,
    nearest_reachable_length,
)
from ccc_planner.replanning import family_of
from ccc_planner.sampling import sample_trajectory
from ccc_planner.tracking import NS_PER_S, Curve, Follower, arrival_stamps_ns, curve_from_trajectory

T0 = 1000 * NS_PER_S  # ROS time of the missions' start, ns
HZ = 50
ODOM_NS = NS_PER_S // HZ
START, GOAL = (0.0, 0.0, 0.0), (20.0, 5.0, 0.0)  # class O, l_m = 20.62 m
GAP_GOAL = (3.0, 0.0, 0.0)  # straight ahead: class Oc, reachable [3, 3.392] u [9.174, inf)
EX1 = ((-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0))


def ns(seconds: float) -> int:
    return T0 + round(seconds * NS_PER_S)


def controller(goal=GOAL, deadline_s: float = 30.0, objective: str = "paper", r_min: float = 1.0,
               speed: float = 1.0, **kwargs) -> ArrivalController:
    return ArrivalController(goal, ns(deadline_s), ArrivalSettings(r_min, speed, **kwargs), objective)


def nearest_in(intervals, length: float) -> float:
    """The reachable length nearest to ``length`` (ties: the shorter), from the set's intervals (independent)."""
    best = None
    for lo, hi in intervals:
        x = min(max(length, lo), hi)
        if best is None or abs(x - length) < abs(best - length) or (abs(x - length) == abs(best - length)
                                                                    and x < best):
            best = x
    return best


def check_plan(c: ArrivalController, p: ArrivalPlan, pose) -> None:
    """The plan's path is valid, starts at the vehicle's pose (a replan: within replan_distance of it, at its
    foot point), is of the length it should have, and its numbers agree with each other."""
    st_ = c.settings
    start = p.path.start
    if p.is_replan:
        assert math.dist(start[:2], pose[:2]) <= st_.replan_distance
    else:
        assert tuple(start) == tuple(pose)
    reach = reachable_lengths(start, c.goal, st_.r_min)
    want = nearest_in(reach.intervals, p.desired_length)
    assert_valid_path(p.path, start, c.goal, want, st_.r_min)
    assert p.desired_length == pytest.approx(p.effective_speed * (c.deadline_ns - p.start_ns) / NS_PER_S,
                                             rel=1e-12, abs=1e-12)
    assert p.predicted_arrival_ns == p.start_ns + round(p.path.length / p.effective_speed * NS_PER_S)
    if p.reachable:
        assert p.lateness == 0.0
    else:
        assert p.lateness == pytest.approx((p.predicted_arrival_ns - c.deadline_ns) / NS_PER_S, abs=2e-9)
        assert p.lateness != 0.0


def pose_on(path, s: float):
    """The pose ``s`` metres along ``path`` (walks the segments; beyond the end: straight on)."""
    for seg in path.segments:
        if s <= seg.length:
            return tuple(seg.pose_at(s))
        s -= seg.length
    x, y, th = path.end_pose
    return (x + s * math.cos(th), y + s * math.sin(th), th)


# --------------------------------------------------------------------------- the plans of start()


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.floats(21.0, 60.0), st.sampled_from([0.5, 1.0, 2.0]), st.sampled_from(["paper", "smoothest",
                                                                               "continuous"]))
def test_reachable_deadline_gives_speed_times_time(seconds, speed, objective):
    deadline_s = seconds / speed * 1.0  # L = speed x (deadline - now) = seconds m >= 21 > l_m = 20.62
    c = controller(deadline_s=deadline_s, speed=speed, objective=objective)
    p = c.start(START, T0)
    want = speed * (ns(deadline_s) - T0) / NS_PER_S
    assert p.reachable and p.lateness == 0.0 and not p.is_replan and p.objective == objective
    assert p.desired_length == want
    assert abs(p.path.length - want) <= 1e-9 * want
    assert abs(p.predicted_arrival_ns - c.deadline_ns) <= 1  # ns
    check_plan(c, p, START)
    stamps = p.stamps_ns([0.0, p.path.length])
    assert stamps[0] == T0 and stamps[1] == p.predicted_arrival_ns
    assert c.plan is p and c.replans == 0


def test_stamps_beyond_int64_are_refused_not_wrapped():
    """A pose due more than 292 years after ROS time 0 has no int64 stamp: refused, naming it (before: numpy's
    cast gave -2**63, a stamp in the past)."""
    c = controller(deadline_s=30.0)
    p = c.start(START, T0)
    check_plan(c, p, START)
    assert p.stamps_ns([p.path.length]).tolist() == [T0 + round(p.path.length / p.speed * NS_PER_S)]
    with pytest.raises(InvalidInputError, match="int64") as info:
        p.stamps_ns([0.0, 1e12])  # 1e12 m at 1 m/s: 1e21 ns
    assert info.value.name == "stamps"
    with pytest.raises(InvalidInputError, match="int64"):  # no poses: the start itself must fit (was OverflowError)
        arrival_stamps_ns([], 1.0, 2**63)


@pytest.mark.parametrize("goal, deadline_s, which", [
    (GOAL, 15.0, "shortest"),  # L = 15 < l_m
    (GAP_GOAL, 4.0, "below"),  # in the Oc gap, nearer its lower end 3.392
    (GAP_GOAL, 8.0, "above"),  # nearer the upper end 9.174
    (GOAL, -3.0, "shortest"),  # the deadline passed 3 s ago: L = -3 m
])
def test_unreachable_deadline_gives_the_nearest_reachable_length(goal, deadline_s, which):
    c = controller(goal=goal, deadline_s=deadline_s)
    p = c.start(START, T0)
    reach = reachable_lengths(START, goal, 1.0)
    desired = deadline_s * 1.0
    want = {"shortest": reach.l_m, "below": reach.intervals[0][1], "above": reach.intervals[-1][0]}[which]
    assert not p.reachable and p.desired_length == desired
    assert abs(p.path.length - want) <= 1e-9 * max(1.0, want)
    assert p.lateness == pytest.approx(want - desired, abs=1e-9)  # s at 1 m/s: + late, - early
    assert (p.lateness > 0) == (want > desired)
    check_plan(c, p, START)


def test_a_tie_goes_to_the_shorter_length():
    reach = dataclasses.replace(reachable_lengths(START, GAP_GOAL, 1.0), intervals=((0.0, 1.0), (3.0, math.inf)))
    assert nearest_reachable_length(reach, 2.0) == 1.0
    assert nearest_reachable_length(reach, 2.0 + 1e-12) == 3.0
    assert nearest_reachable_length(reach, -5.0) == 0.0


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.floats(-5.0, 20.0), st.sampled_from([GOAL, GAP_GOAL, (1.0, 0.0, 0.0), EX1[1], START]))
def test_nearest_reachable_length_is_nearest(length, goal):
    reach = reachable_lengths(START, goal, 1.0)
    got = nearest_reachable_length(reach, length)
    assert reach.contains(got)
    assert got == length if reach.contains(length) else got == nearest_in(reach.intervals, length)


# --------------------------------------------------------------------------- update(): replans


def test_replan_keeps_the_family_and_aims_at_the_deadline():
    """The vehicle 0.3 s behind (on the path, where it should have been 0.3 s ago): a replan of length
    speed x (deadline - now) from its pose, objective nearest, the family kept."""
    c = ArrivalController(EX1[1], ns(12.0), ArrivalSettings(1.0, 1.0))
    first = c.start(EX1[0], T0)
    check_plan(c, first, EX1[0])
    for t in np.arange(0.02, 1.0, 0.02):
        pose = pose_on(first.path, max(0.0, t - 0.3))
        s = c.update(pose, ns(t))
        if s.plan is not None:
            break
    assert s.plan is not None and s.plan.is_replan and s.plan.objective == "nearest" and s.replans == 1
    assert s.time_slip > c.settings.replan_time_tolerance
    check_plan(c, s.plan, pose)
    want = (c.deadline_ns - s.plan.start_ns) / NS_PER_S
    assert s.plan.reachable and abs(s.plan.path.length - want) <= 1e-9 * want
    assert family_of(s.plan.path) == family_of(first.path)
    assert c.plan is s.plan and s.remaining_length == s.plan.path.length


@pytest.mark.parametrize("start, goal, deadline_s", [(START, GOAL, 30.0), (*EX1, 11.152), (START, START, 10.0),
                                                     (START, GAP_GOAL, 12.0)])
def test_no_replan_when_the_vehicle_keeps_to_its_schedule(start, goal, deadline_s):
    """Exactly on schedule over the whole drive (odometry at 50 Hz, the last one past the deadline): no replan;
    arrived at the deadline (interpolated), at the goal; a loop (start = goal) does not arrive at its start."""
    c = controller(goal=goal, deadline_s=deadline_s)
    p = c.start(start, T0)
    check_plan(c, p, start)
    t_ns, status = T0, None
    while status is None or status.outcome is None:
        t_ns += ODOM_NS
        s = min((t_ns - T0) / NS_PER_S, p.path.length)
        status = c.update(pose_on(p.path, s), t_ns)
        assert status.plan is None and status.replans == 0
        if status.outcome is None:
            assert abs(status.time_slip) < 1e-9 and status.position_deviation < 1e-9
            assert abs(status.predicted_arrival_ns - max(c.deadline_ns, t_ns)) <= 2
            assert status.remaining_length == pytest.approx(p.path.length - s, abs=1e-9)
    assert status.outcome is Outcome.ARRIVED and c.outcome is Outcome.ARRIVED
    assert abs(status.arrival_ns - c.deadline_ns) <= 1000  # ns
    assert status.position_error < 1e-9 and status.heading_error < 1e-9
    assert c.update(pose_on(p.path, p.path.length), t_ns + ODOM_NS) is status  # the final status again


def test_replan_checks_are_rate_limited():
    """A vehicle that stands still: one replan per replan_period (0.2 s), none in between; with period 0 at
    every odometry."""
    for period, want in ((0.2, 10), (0.0, 100)):
        c = controller(replan_period=period)
        check_plan(c, c.start(START, T0), START)
        starts = []
        for i in range(1, 101):  # 2 s of odometry
            s = c.update(START, T0 + i * ODOM_NS)
            if s.plan is not None:
                check_plan(c, s.plan, START)
                starts.append(s.plan.start_ns)
        assert c.replans == len(starts) == want
        assert np.all(np.diff(starts) >= round(period * NS_PER_S))


def test_no_replan_within_the_goal_tolerance():
    c = controller(goal=GAP_GOAL, deadline_s=3.0)
    p = c.start(START, T0)
    check_plan(c, p, START)
    for i, s in enumerate((2.0, 2.5, 2.96, 2.97, 2.98)):  # far behind schedule, then within 0.05 m of the goal
        status = c.update(pose_on(p.path, s), ns(2.8 + 0.2 * i))
        assert (status.plan is not None) == (s < 2.95)
        if status.plan is not None:
            check_plan(c, status.plan, pose_on(p.path, s))


def test_a_replan_falls_back_to_another_objective_and_never_drops_the_plan(monkeypatch):
    """``nearest`` finding no path (a PlanningFailure, a planner bug) falls back to the first plan's objective,
    then to ``paper``; when none finds one, update() raises and the current plan stays."""
    import ccc_planner.arrival as arrival
    from ccc_planner.errors import PlanningFailure

    real_plan, refused = arrival.plan, set()

    def failing(start, goal, length, r_min, objective="paper", reference=None):
        if objective in refused:
            raise PlanningFailure(f"no path ({objective})")
        return real_plan(start, goal, length, r_min, objective=objective, reference=reference)

    monkeypatch.setattr(arrival, "plan", failing)
    c = controller(objective="smoothest")
    first = c.start(START, T0)
    check_plan(c, first, START)
    refused.add("nearest")
    s = c.update(START, T0 + round(0.2 * NS_PER_S))  # stood still for 0.2 s: a replan
    assert s.plan is not None and s.plan.objective == "smoothest"
    check_plan(c, s.plan, START)
    refused.add("smoothest")
    s = c.update(START, T0 + round(0.4 * NS_PER_S))
    assert s.plan is not None and s.plan.objective == "paper"
    check_plan(c, s.plan, START)
    refused.add("paper")
    kept = c.plan
    with pytest.raises(PlanningFailure):
        c.update(START, T0 + round(0.6 * NS_PER_S))
    assert c.plan is kept and c.replans == 2 and first.objective == "smoothest"


# --------------------------------------------------------------------------- arrival and time-out


@pytest.mark.parametrize("phase", [0.0, 0.3, 0.7])
@pytest.mark.parametrize("beyond", [False, True])
def test_arrival_time_is_interpolated(phase, beyond):
    """Odometry every 0.02 s, the first one at or after the goal ``phase`` of a period after the vehicle got
    there: a vehicle that stops at the goal arrived when it got there (interpolated, to round-off), never later
    than the odometry that showed it; one that drives on past the goal arrived at its closest odometry."""
    c = controller(goal=GAP_GOAL, deadline_s=3.0)
    p = c.start(START, T0)
    check_plan(c, p, START)
    offset = round(phase * ODOM_NS)
    status, t_ns = None, T0 + offset
    while status is None or status.outcome is None:
        t_ns += ODOM_NS
        s = (t_ns - T0) / NS_PER_S
        pose = pose_on(p.path, s if beyond else min(s, p.path.length))
        status = c.update(pose, t_ns)
    assert status.outcome is Outcome.ARRIVED
    first_after = c.deadline_ns + offset  # the first odometry at or after the goal
    if beyond:  # the closest odometry: the one before or this one
        closest = first_after if offset <= ODOM_NS // 2 else first_after - ODOM_NS
        assert status.arrival_ns == closest
        assert status.position_error == pytest.approx(abs(closest - c.deadline_ns) / NS_PER_S, abs=1e-9)
    else:
        assert abs(status.arrival_ns - c.deadline_ns) <= 1000 and status.arrival_ns <= first_after
        assert status.position_error < 1e-9
    assert status.arrival_lateness == (status.arrival_ns - c.deadline_ns) / NS_PER_S
    assert status.heading_error < 1e-9


@pytest.mark.parametrize("creep", [1e-12, 1e-4])
def test_round_off_and_noise_are_no_progress(creep):
    """A vehicle standing at the goal whose odometry still creeps closer, by round-off (1e-12 m per message) or
    noise (0.1 mm per message, 2 mm away at first), has stopped there: it arrived when it got there (to the
    noise: 2 ms at 1 m/s), not when the creeping ends (0.4 s later)."""
    c = controller(goal=GAP_GOAL, deadline_s=3.0)
    p = c.start(START, T0)
    check_plan(c, p, START)
    for i in range(1, 150):
        assert c.update(pose_on(p.path, i * ODOM_NS / NS_PER_S), T0 + i * ODOM_NS).outcome is None
    for i in range(150, 170):  # at the goal from t = 3 s on
        status = c.update((3.0 - creep * (170 - i), 0.0, 0.0), T0 + i * ODOM_NS)
        if status.outcome is not None:
            break
    assert status.outcome is Outcome.ARRIVED and i == 151
    assert abs(status.arrival_ns - c.deadline_ns) <= 1000 + 20 * creep * NS_PER_S


def test_timed_out_after_deadline_and_grace():
    c = controller(goal=GAP_GOAL, deadline_s=3.0, grace_time=1.0)
    check_plan(c, c.start(START, T0), START)
    for i in range(1, 500):
        s = c.update(START, T0 + i * ODOM_NS)  # it never moves
        if s.plan is not None:
            check_plan(c, s.plan, START)
        if s.outcome is not None:
            break
    assert s.outcome is Outcome.TIMED_OUT and s.arrival_ns is None and s.plan is None
    # given up 1 s (the grace time) after the arrival the plan in force at the deadline predicted
    assert c.give_up_ns > c.deadline_ns + NS_PER_S
    assert T0 + i * ODOM_NS > c.give_up_ns >= T0 + (i - 1) * ODOM_NS
    assert s.position_error == pytest.approx(3.0)
    assert c.update((2.0, 0.0, 0.0), T0 + (i + 1) * ODOM_NS) is s


def test_a_vehicle_late_on_an_unreachable_deadline_still_arrives_after_deadline_plus_grace():
    """A deadline 2 s away for a goal the shortest path reaches in about 9 s: the plan is late by about 7 s, more
    than the grace time (1 s); the vehicle is followed to the goal and its lateness reported, not given up at
    deadline + grace."""
    c = controller(goal=(6.0, 4.0, math.pi), deadline_s=2.0, grace_time=1.0)
    vehicle = Follower(initial_pose=START, speed=1.0)
    first = c.start(START, T0)
    check_plan(c, first, START)
    assert first.lateness > 5.0 and c.give_up_ns == first.predicted_arrival_ns + NS_PER_S
    publish(vehicle, first, T0)
    t_ns = T0
    while t_ns < ns(30.0):
        t_ns += ODOM_NS
        status = c.update(vehicle.state_at(t_ns).pose, t_ns)
        if status.plan is not None:
            check_plan(c, status.plan, vehicle.state_at(t_ns).pose)
            publish(vehicle, status.plan, t_ns)
        if status.outcome is not None:
            break
    assert status.outcome is Outcome.ARRIVED and t_ns > c.deadline_ns + NS_PER_S
    assert status.arrival_lateness == pytest.approx(first.lateness, abs=1e-3)


def test_at_the_goal_with_a_short_deadline_the_empty_path_arrives_at_once():
    """Start = goal, 1 s to go: the reachable lengths are 0 and [2 pi, inf); 0 is nearer (1 s early, a loop
    would be 5.3 s late): the empty path, and the vehicle has arrived when it set out."""
    c = controller(goal=START, deadline_s=1.0)
    p = c.start(START, T0)
    assert p.path.length == 0.0 and not p.path.segments and p.lateness == pytest.approx(-1.0)
    check_plan(c, p, START)
    s = c.update(START, T0 + ODOM_NS)
    assert s.outcome is Outcome.ARRIVED and s.arrival_ns == T0 and s.position_error == 0.0
    assert s.arrival_lateness == pytest.approx(-1.0)


def test_update_before_start_starts():
    c = controller()
    s = c.update(START, T0)
    assert s.plan is not None and not s.plan.is_replan and c.plan is s.plan and s.outcome is None
    check_plan(c, s.plan, START)


@pytest.mark.parametrize("make, name", [
    (lambda: ArrivalSettings(1.0, 0.0), "speed"),
    (lambda: ArrivalSettings(1.0, -1.0), "speed"),
    (lambda: ArrivalSettings(math.nan, 1.0), "r_min"),
    (lambda: ArrivalSettings(1.0, 1.0, replan_period=-0.1), "replan_period"),
    (lambda: ArrivalSettings(1.0, 1.0, replan_distance=0.0), "replan_distance"),
    (lambda: ArrivalSettings(1.0, 1.0, replan_time_tolerance=math.inf), "replan_time_tolerance"),
    (lambda: ArrivalSettings(1.0, 1.0, goal_tolerance="0.05"), "goal_tolerance"),
    (lambda: ArrivalSettings(1.0, 1.0, grace_time=math.nan), "grace_time"),
    (lambda: ArrivalSettings(1.0, 1.0, adapt_speed=1), "adapt_speed"),
    (lambda: ArrivalController((math.nan, 0.0, 0.0), T0, ArrivalSettings(1.0, 1.0)), "goal"),
    (lambda: ArrivalController(GOAL, 30.5, ArrivalSettings(1.0, 1.0)), "deadline_ns"),
    (lambda: ArrivalController(GOAL, True, ArrivalSettings(1.0, 1.0)), "deadline_ns"),
    (lambda: ArrivalController(GOAL, T0, {"r_min": 1.0}), "settings"),
    (lambda: ArrivalController(GOAL, T0, ArrivalSettings(1.0, 1.0), "nearest"), "objective"),
    (lambda: ArrivalController(GOAL, T0, ArrivalSettings(1.0, 1.0), "fastest"), "objective"),
    (lambda: controller().start((0.0, math.inf, 0.0), T0), "pose"),
    (lambda: controller().start(START, float(T0)), "now_ns"),
    (lambda: controller().update((0.0, 0.0), T0), "pose"),
    (lambda: controller(r_min=1e-200).start(START, T0), "r_min"),
])
def test_bad_input_is_refused_by_name(make, name):
    with pytest.raises(InvalidInputError) as info:
        make()
    assert info.value.name == name


def test_time_going_back_is_refused_and_changes_nothing():
    c = controller()
    check_plan(c, c.start(START, T0), START)
    assert c.update(START, T0 + ODOM_NS).plan is None
    with pytest.raises(InvalidInputError, match="now_ns") as info:
        c.update(START, T0)
    assert info.value.name == "now_ns" and c.replans == 0
    assert c.update(START, T0 + 2 * ODOM_NS).outcome is None


# --------------------------------------------------------------------------- closed loop


def publish(vehicle: Follower, p: ArrivalPlan, now_ns: int) -> None:
    """What the node and the simulator do with a plan: poses every 0.05 m stamped by the plan, driven on the
    exact arcs (the simulator's CCCTrajectory match), joined at the vehicle's nearest point; the empty path (the
    vehicle at its goal) stops it where it is."""
    if not p.path.segments:
        vehicle.hold(now_ns)
        return
    samples = sample_trajectory(p.path, 0.05)
    sampled = Curve.from_poses(samples.x, samples.y, samples.theta)
    vehicle.follow(curve_from_trajectory(p.path), sampled.offsets, p.stamps_ns(sampled.offsets), now_ns)


def drive(start, goal, deadline_s: float, latency: int = 1, max_s: float = 60.0, noise: float = 0.0,
          **disturbance):
    """The mission in closed loop: (final status, controller, vehicle state at the end, every plan). ``noise``:
    the odometry's standard deviation (m, and rad for the heading), seeded."""
    rng = np.random.default_rng(13)
    c = controller(goal=goal, deadline_s=deadline_s)
    vehicle = Follower(initial_pose=start, speed=1.0, **disturbance)
    first = c.start(start, T0)
    check_plan(c, first, start)
    plans, pending = [first], []  # pending: (ROS time the plan reaches the vehicle, plan)

    def planned(p: ArrivalPlan, t_ns: int) -> None:  # a plan of the odometry at t_ns reaches it ``latency`` late
        if latency == 0:
            publish(vehicle, p, t_ns)
        else:
            pending.append((t_ns + latency * ODOM_NS, p))

    planned(first, T0)
    t_ns = T0
    while t_ns < ns(max_s):
        t_ns += ODOM_NS
        while pending and pending[0][0] <= t_ns:
            publish(vehicle, pending.pop(0)[1], t_ns)
        state = vehicle.state_at(t_ns)
        odometry = state.pose if noise == 0.0 else tuple(np.asarray(state.pose) + rng.normal(0.0, noise, 3))
        status = c.update(odometry, t_ns)
        if status.plan is not None:
            check_plan(c, status.plan, odometry)
            plans.append(status.plan)
            planned(status.plan, t_ns)
        if status.outcome is not None:
            return status, c, vehicle.state_at(t_ns + NS_PER_S), plans
    raise AssertionError("the mission did not end")


def assert_at_goal(status, end_state, goal):
    assert status.position_error <= 1e-3 and status.heading_error <= 1e-3
    assert math.dist(end_state.pose[:2], goal[:2]) <= 1e-3
    assert abs(math.remainder(end_state.pose.theta - goal[2], 2 * math.pi)) <= 1e-3


@pytest.mark.parametrize("latency", [1, 3])
def test_closed_loop_latency_alone_is_caught_up(latency):
    """No disturbance, but the first plan reaches the vehicle 1 or 3 odometry periods (0.02, 0.06 s) after the
    odometry it was planned from, so the vehicle starts that late: one replan at the first check makes up for
    it (a replan_time_tolerance of 0.05 s, the first version's, left it 0.02 or 0.06 s late)."""
    status, c, end, plans = drive(START, GOAL, 30.0, latency)
    assert status.outcome is Outcome.ARRIVED and c.replans == 1
    assert abs(status.arrival_lateness) <= 1e-5
    assert_at_goal(status, end, GOAL)


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_closed_loop_stall_arrives_on_time(latency):
    """The issue's mission: ~30 s at 1 m/s, r_min 1 m, a 2 s stall at t = 5 s: within 0.05 s of the deadline
    (it arrives within 1e-6 s), within 1e-3 m and rad of the goal."""
    status, c, end, plans = drive(START, GOAL, 30.0, latency, stall_at=5.0, stall_duration=2.0)
    assert status.outcome is Outcome.ARRIVED
    assert abs(status.arrival_lateness) <= 1e-5  # the acceptance: 0.05 s
    assert_at_goal(status, end, GOAL)
    assert 1 <= c.replans <= 15 and all(p.reachable for p in plans)


@pytest.mark.parametrize("latency", [1, 3])
@pytest.mark.parametrize("speed_scale", [0.97, 1.03])
def test_closed_loop_slow_or_fast_vehicle_arrives_on_time(latency, speed_scale):
    """speed_scale 0.97 (the acceptance: within 0.1 s) and 1.03: the controller learns the ratio and plans for
    it; a handful of replans; within 1e-3 s of the deadline when slow, 3e-3 s when fast (a vehicle ahead of
    its stamps waits for the stamp of the point where it joins a new path: 3 % of the latency per replan, below
    the replan_time_tolerance)."""
    status, c, end, _ = drive(START, GOAL, 30.0, latency, speed_scale=speed_scale)
    assert status.outcome is Outcome.ARRIVED
    assert abs(status.arrival_lateness) <= (1e-3 if speed_scale < 1.0 else 3e-3)
    assert c.speed_ratio == pytest.approx(speed_scale, abs=1e-6)
    assert c.replans <= 5
    assert_at_goal(status, end, GOAL)


@pytest.mark.parametrize("disturbance", [{"stall_at": 5.0, "stall_duration": 2.0}, {"speed_scale": 0.97}])
def test_closed_loop_with_odometry_noise(disturbance):
    """Odometry 2 mm (and 2 mrad) off at random: still on time within the acceptance, at the goal pose. (When
    replans started at the noisy pose, one a few millimetres beside the last decimetres of the path found only
    a loop to the goal, and the vehicle drove loops until it timed out.)"""
    status, c, end, _ = drive(START, GOAL, 30.0, 1, noise=0.002, **disturbance)
    assert status.outcome is Outcome.ARRIVED
    assert abs(status.arrival_lateness) <= 0.05
    assert status.position_error <= 0.01 and status.heading_error <= 0.01  # the odometry's, not the vehicle's
    assert math.dist(end.pose[:2], GOAL[:2]) <= 1e-3
    assert abs(math.remainder(end.pose.theta - GOAL[2], 2 * math.pi)) <= 1e-3


def test_without_speed_adaptation_a_slow_vehicle_is_late_on_the_shortest_tail():
    """Why ``adapt_speed`` (the regression of the first version, which planned at the nominal speed only): the
    last pieces of the path are the shortest path to the goal and absorb no delay, so a 3 % slow vehicle is
    late by 3 % of the time it spends on them (here more than the acceptance's 0.1 s)."""
    c = ArrivalController(GOAL, ns(30.0), ArrivalSettings(1.0, 1.0, adapt_speed=False))
    vehicle = Follower(initial_pose=START, speed=1.0, speed_scale=0.97)
    publish(vehicle, c.start(START, T0), T0)
    t_ns, status = T0, None
    while status is None or status.outcome is None:
        t_ns += ODOM_NS
        status = c.update(vehicle.state_at(t_ns).pose, t_ns)
        if status.plan is not None:
            check_plan(c, status.plan, vehicle.state_at(t_ns).pose)
            publish(vehicle, status.plan, t_ns)
    assert c.speed_ratio == 1.0 and status.outcome is Outcome.ARRIVED
    assert status.arrival_lateness > 0.1


def test_closed_loop_unreachable_deadline_reports_lateness():
    """21.5 s for a 20.62 m shortest path and a 3 s stall: the deadline becomes unreachable; the plans are the
    shortest paths, late by what they predict; the vehicle still ends at the goal pose."""
    status, c, end, plans = drive(START, GOAL, 21.5, 1, stall_at=5.0, stall_duration=3.0)
    late = [p for p in plans if not p.reachable]
    assert late and all(p.lateness > 0 for p in late)
    assert status.outcome is Outcome.ARRIVED
    assert 1.0 < status.arrival_lateness < 3.0
    assert status.arrival_lateness == pytest.approx(plans[-1].lateness, abs=0.02)  # predicted vs actual
    assert_at_goal(status, end, GOAL)


@pytest.mark.parametrize("start, goal, deadline_s", [(*EX1, 30.0), (START, START, 30.0),
                                                     ((0.0, 0.0, 0.0), (-10.0, 3.0, 3.0), 30.0)])
def test_closed_loop_other_missions(start, goal, deadline_s):
    """Example 1, a loop back to the start, a goal behind: a stall and a 3 % slow vehicle at once."""
    status, _, end, _ = drive(start, goal, deadline_s, 1, stall_at=5.0, stall_duration=2.0, speed_scale=0.97)
    assert status.outcome is Outcome.ARRIVED
    assert abs(status.arrival_lateness) <= 1e-3
    assert_at_goal(status, end, goal)


@settings(max_examples=4, deadline=None, derandomize=True, database=None)
@given(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(-math.pi, math.pi), st.floats(1.0, 6.0),
       st.floats(0.0, 1.0), st.sampled_from([0.0, 0.5, 2.0]), st.sampled_from([0.97, 1.0, 1.03]),
       st.integers(0, 3))
def test_closed_loop_random_missions(x, y, heading, slack, stall_fraction, stall, speed_scale, latency):
    """Any goal, L = l_m + 1..6 m, a stall anywhere, a slow or fast vehicle, any latency: it arrives at the goal
    pose; on time when every plan reached the deadline, else late by what the last plan predicted."""
    goal = (x, y, heading)
    length = reachable_lengths(START, goal, 1.0).l_m + slack
    status, c, end, plans = drive(START, goal, length, latency, max_s=length + 20.0,
                                  stall_at=stall_fraction * length, stall_duration=stall, speed_scale=speed_scale)
    assert status.outcome is Outcome.ARRIVED
    assert_at_goal(status, end, goal)
    if all(p.reachable for p in plans):
        assert abs(status.arrival_lateness) <= 5e-3
    else:
        assert status.arrival_lateness == pytest.approx(c.plan.lateness, abs=5e-3)
