"""ccc_planner.sampling: poses every `step` metres along a path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner import InvalidInputError, UnreachableLengthError, plan
from ccc_planner.sampling import MAX_SAMPLES, Samples, sample_trajectory

EX1_A = (-3.0, 1.0, math.pi / 4)
ORIGIN = (0.0, 0.0, 0.0)


def planned(start, goal, length, r_min=1.0, objective="paper"):
    traj = plan(start, goal, length, r_min, objective)
    assert_valid_path(traj, start, goal, length, r_min)
    return traj


def check_samples(traj, smp: Samples, step: float) -> None:
    """Every property of the sampling contract."""
    n = len(smp)
    if not traj.segments:  # the empty path: one sample at the start
        assert n == 1 and (smp.s[0], smp.x[0], smp.y[0], smp.theta[0]) == (0.0, *traj.start)
        return
    assert all(a.shape == (n,) for a in (smp.s, smp.x, smp.y, smp.theta, smp.curvature))
    assert smp.s[0] == 0.0 and smp.s[-1] == traj.length
    gaps = np.diff(smp.s)
    assert np.all(gaps > 0), "s strictly increasing"
    assert np.all(gaps <= step * (1 + 1e-8)), f"max gap {gaps.max()} > step {step}"
    # start and the exact end pose (heading up to the continuity multiple of 2 pi)
    assert (smp.x[0], smp.y[0]) == (traj.start.x, traj.start.y) and smp.theta[0] == traj.start.theta
    assert (smp.x[-1], smp.y[-1]) == (traj.goal.x, traj.goal.y)
    turns = (smp.theta[-1] - traj.goal.theta) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-12
    assert smp.curvature[-1] == traj.segments[-1].curvature
    # every segment boundary exactly once, at its join pose, with the next segment's curvature
    bounds = np.cumsum([0.0] + [s.length for s in traj.segments])[:-1]
    for b, seg in zip(bounds, traj.segments):
        i = np.flatnonzero(np.abs(smp.s - b) <= 1e-9 * max(1.0, traj.length))
        assert i.size == 1
        assert (smp.x[i[0]], smp.y[i[0]]) == (seg.start.x, seg.start.y)
        assert smp.curvature[i[0]] == seg.curvature
    for c in traj.changeover_points:
        assert np.min(np.hypot(smp.x - c[0], smp.y - c[1])) == 0.0
    # finite differences: position moves ~ds along the heading, heading turns by curvature * ds
    ds = gaps
    chord = np.hypot(np.diff(smp.x), np.diff(smp.y))
    assert np.all(chord <= ds * (1 + 1e-9) + 1e-9)
    dtheta = np.diff(smp.theta)
    assert np.allclose(dtheta, smp.curvature[:-1] * ds, atol=1e-8 * max(1.0, traj.length))
    mid = smp.theta[:-1] + 0.5 * dtheta
    direction = np.arctan2(np.diff(smp.y), np.diff(smp.x))
    moving = chord > 1e-9
    assert np.allclose(np.angle(np.exp(1j * (direction - mid)))[moving], 0.0, atol=1e-6)
    # consistent with the planner's own poses in the interior
    offset = 0.0
    for seg in traj.segments:
        inside = (smp.s > offset) & (smp.s < offset + seg.length)
        for j in np.flatnonzero(inside)[:: max(1, inside.sum() // 5)]:
            p = seg.pose_at(float(smp.s[j] - offset))
            assert math.dist((p.x, p.y), (smp.x[j], smp.y[j])) < 1e-9 * max(1.0, traj.length)
            assert abs(math.remainder(p.theta - smp.theta[j], 2 * math.pi)) < 1e-9
        offset += seg.length


@pytest.mark.parametrize("length", [3.60, 4.05, 7.00, 11.15, 12.45, 14.90])
@pytest.mark.parametrize("step", [0.05, 0.5, 3.0, 100.0])
def test_example1_paths(length, step):
    traj = planned(EX1_A, ORIGIN, length)
    check_samples(traj, sample_trajectory(traj, step), step)


def test_grid_is_multiples_of_step_plus_joins():
    traj = planned(EX1_A, ORIGIN, 7.0)
    smp = sample_trajectory(traj, 0.5)
    bounds = {0.0, *np.cumsum([s.length for s in traj.segments])}
    grid = [s for s in smp.s if not any(abs(s - b) < 1e-12 for b in bounds)]
    assert np.allclose(np.array(grid) / 0.5, np.round(np.array(grid) / 0.5), atol=1e-12)
    assert len(smp) == 14 + 2 + 1  # 0.0 .. 6.5, two joins, the end


def test_step_longer_than_path_gives_joins_and_end_only():
    traj = planned(EX1_A, ORIGIN, 7.0)
    smp = sample_trajectory(traj, 1e3)
    assert len(smp) == len(traj.segments) + 1


def test_straight_middle_and_large_radius_are_exact():
    start, goal = (0.0, 0.0, 0.0), (100.0, 1.0, 0.0)
    traj = planned(start, goal, 100.2, r_min=0.5)
    smp = sample_trajectory(traj, 0.25)
    check_samples(traj, smp, 0.25)


def test_full_loop_heading_is_unwrapped():
    start = (1.0, 2.0, 0.3)
    traj = planned(start, start, 2 * math.pi * 1.5, r_min=1.0)
    smp = sample_trajectory(traj, 0.1)
    check_samples(traj, smp, 0.1)
    assert abs(abs(smp.theta[-1] - smp.theta[0]) - 2 * math.pi) < 1e-12
    assert np.all(np.abs(smp.theta_wrapped) <= math.pi)
    assert np.allclose(np.cos(smp.theta_wrapped), np.cos(smp.theta))


def test_empty_path_is_one_sample():
    start = (1.0, 2.0, 0.3)
    traj = planned(start, start, 0.0)
    smp = sample_trajectory(traj, 0.1)
    assert len(smp) == 1
    assert (smp.s[0], smp.x[0], smp.y[0], smp.theta[0], smp.curvature[0]) == (0.0, 1.0, 2.0, 0.3, 0.0)


@pytest.mark.parametrize("step", [0.0, -1.0, math.nan, math.inf, "x", None])
def test_bad_step_names_value(step):
    traj = planned(EX1_A, ORIGIN, 7.0)
    with pytest.raises(InvalidInputError) as info:
        sample_trajectory(traj, step)
    assert info.value.name == "step"


def test_too_many_samples_suggests_a_larger_step():
    traj = planned(EX1_A, ORIGIN, 7.0)
    with pytest.raises(InvalidInputError, match="step of at least") as info:
        sample_trajectory(traj, 7.0 / (2 * MAX_SAMPLES))
    assert info.value.name == "step"
    assert len(sample_trajectory(traj, 7.0 / (MAX_SAMPLES - 10))) <= MAX_SAMPLES


coord = st.floats(-20, 20, allow_nan=False)
heading = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.filter_too_much])
@given(ax=coord, ay=coord, at=heading, bt=heading, extra=st.floats(0.0, 30.0), r_min=st.floats(0.3, 3.0),
       step_frac=st.floats(0.003, 0.7))
def test_random_plans(ax, ay, at, bt, extra, r_min, step_frac):
    start, goal = (ax, ay, at), ORIGIN[:2] + (bt,)
    from ccc_planner import reachable_lengths

    reach = reachable_lengths(start, goal, r_min)
    length = reach.l_m + extra
    if not reach.contains(length):
        length = reach.intervals[-1][0] + extra
    try:
        traj = planned(start, goal, length, r_min)
    except UnreachableLengthError:  # pragma: no cover - only on a reachability boundary
        return
    step = max(step_frac * traj.length, 1e-3)
    check_samples(traj, sample_trajectory(traj, step), step)
