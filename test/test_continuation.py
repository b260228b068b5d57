"""The objective ``continuous`` (ccc_planner/continuation.py): the paper's continuous elongation.

Every path goes through test/validator.py.  "No jump": the Hausdorff distance to the path at L + 1e-5 r_min is
at least 5 times smaller than to the path at L + 1e-3 r_min (a continuous family shrinks with the step, a jump
does not).  The 1 000-pair sweeps are in bench/replan_bench.py; here Example 1, Example 2 and 30 seeded pairs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import random_pose_arrays
from hypothesis import given, settings
from hypothesis import strategies as st
from validator import check_path

from ccc_planner import plan, reachable_lengths
from ccc_planner.continuation import continuous_chain, path_on_chain, plan_continuous
from ccc_planner.errors import InvalidInputError, UnreachableLengthError
from ccc_planner.geometry import as_pose
from ccc_planner.replanning import hausdorff_distance

EX1 = ((-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0))
EX2 = ((-30.0, 10.0, 0.714), (0.0, 0.0, 0.0))


def assert_valid(path, start, goal, length, r_min):
    problems = check_path(path, start, goal, length, r_min)
    assert not problems, problems
    assert len(path.changeover_points) <= 2


def no_jump(start, goal, length, r_min) -> tuple[float, float]:
    """(distance to the path at L + 1e-5 r_min, to the path at L + 1e-3 r_min), metres."""
    here = plan_continuous(start, goal, length, r_min)
    near = plan_continuous(start, goal, length + 1e-5 * r_min, r_min)
    far = plan_continuous(start, goal, length + 1e-3 * r_min, r_min)
    return hausdorff_distance(here, near), hausdorff_distance(here, far)


def sweep_lengths(start, goal, r_min, points: int) -> list[float]:
    """``points`` lengths across every reachable interval (an unbounded one up to 1 r_min past its last
    piece's start), minus 1e-3 r_min at the top so that the no-jump probe stays inside."""
    out = []
    for lo, hi in reachable_lengths(start, goal, r_min).intervals:
        chain = continuous_chain(as_pose(start, "start"), as_pose(goal, "goal"), r_min, lo, hi)
        top = hi if math.isfinite(hi) else max(lo, chain.pieces[-1].len_from) + r_min
        out += np.linspace(lo, top - 1.1e-3 * r_min, points).tolist()
    return out


@pytest.mark.parametrize("pair", [EX1, EX2], ids=["example1", "example2"])
def test_examples_sweep_valid_and_without_jumps(pair):
    start, goal = pair
    lengths = sweep_lengths(start, goal, 1.0, 40)
    for i, length in enumerate(lengths):
        assert_valid(plan_continuous(start, goal, length), start, goal, length, 1.0)
        if i % 8 == 3:
            near, far = no_jump(start, goal, length, 1.0)
            assert 5.0 * near <= far, (length, near, far)


def test_example1_between_9_2_and_10_8_keeps_one_family():
    """The issue's case: ``paper`` goes LRL -> LLR -> RRR -> LRR on Example 1 between 9.2 and 10.8 m (jumps of
    metres); ``continuous`` stays LRL (r1 = r3 = +r_min) and moves a little per step."""
    lengths = np.linspace(9.2, 10.8, 33).tolist()
    words = {plan(*EX1, length).word for length in lengths}
    assert len(words) >= 3  # the per-length search jumps between families
    paths = [plan_continuous(*EX1, length) for length in lengths]
    assert {(p.word, p.r1, p.r3) for p in paths} == {("LRL", 1.0, 1.0)}
    steps = [hausdorff_distance(a, b) for a, b in zip(paths, paths[1:])]
    paper_steps = [hausdorff_distance(plan(*EX1, a), plan(*EX1, b)) for a, b in zip(lengths, lengths[1:])]
    assert max(steps) < 0.05 < 1.0 < max(paper_steps)


def test_example1_first_interval_is_the_papers_switching_deformation():
    """Oc (Theorem for O^c): from the Dubins RSL the deformation switches one terminal circle at a time
    (here r3 kept, r1 switched at k_a: RSL -> RRL -> LRL) and ends at l1 with |r2| = r_min."""
    start, goal = as_pose(EX1[0], "start"), as_pose(EX1[1], "goal")
    reach = reachable_lengths(start, goal, 1.0)
    chain = continuous_chain(start, goal, 1.0, *reach.intervals[0])
    signs = [(p.f.sign_r1, p.f.sign_r3) for p in chain.pieces]
    assert signs[0] == (-1.0, 1.0) and signs[-1] == (1.0, 1.0)
    for (a1, a3), (b1, b3) in zip(signs, signs[1:]):
        assert (a1 != b1) + (a3 != b3) <= 1  # one terminal circle switched at a time
    assert [p.len_from for p in chain.pieces] == sorted(p.len_from for p in chain.pieces)
    top = plan_continuous(*EX1, reach.l1)
    assert abs(abs(top.r2) - 1.0) < 1e-6 and top.word == "LRL"


def _random_pairs(n: int) -> list[tuple]:
    """``n`` seeded pairs, a third each of the classes O, Oc and CCC."""
    starts, goals, radii = random_pose_arrays(3000, seed=11)
    want, pairs = {"O": n // 3, "Oc": n // 3, "CCC": n - 2 * (n // 3)}, []
    for s, g, r in zip(starts, goals, radii):
        s, g, r = tuple(map(float, s)), tuple(map(float, g)), float(r)
        cls = reachable_lengths(s, g, r).reachability_class
        if want.get(cls, 0) > 0:
            want[cls] -= 1
            pairs.append((s, g, r))
    assert len(pairs) == n
    return pairs


RANDOM_PAIRS = _random_pairs(30)


@pytest.mark.parametrize("pair", RANDOM_PAIRS, ids=[f"pair{i}" for i in range(len(RANDOM_PAIRS))])
def test_random_pairs_sweep_valid_and_without_jumps(pair):
    start, goal, r_min = pair
    lengths = sweep_lengths(start, goal, r_min, 9)
    for i, length in enumerate(lengths):
        assert_valid(plan_continuous(start, goal, length, r_min), start, goal, length, r_min)
        if i % 4 == 1:
            near, far = no_jump(start, goal, length, r_min)
            assert 5.0 * near <= far, (length, near, far)


def test_one_sided_loop_flags_at_a_jump():
    """Regression: an O2 pair (LSR, last arc >= pi) whose first arc angle crosses pi inside the piece next to
    k_a: its loop flag read at the middle of the piece took the 2 pi at k_a for 0, and no chain was found
    (PlanningFailure for every length above l_m; 7 of 200 random pairs)."""
    start, goal, r_min = ((6.100058474907605, 6.158815794729875, -2.3576803269837376),
                          (4.486160236208844, -0.8485147595984284, 2.307505436708433), 2.138949504310655)
    for length in (12.1, 15.566010122784443, 30.0):
        assert_valid(plan_continuous(start, goal, length, r_min), start, goal, length, r_min)
    near, far = no_jump(start, goal, 15.566010122784443, r_min)
    assert 5.0 * near <= far


def test_full_loops_on_different_circles_are_not_the_same_path():
    """Regression: on this Oc pair's second interval a chain joined a member with a full first loop on the
    right circle of the start to one with a full loop on the left circle (same length, same c1 = a, c2): the
    path jumped by 9.4 m at L = 21.1509 m."""
    start, goal, r_min = ((-4.902608246917508, -1.0984738823470686, -0.0388566168490585),
                          (0.11225941415597163, 2.24424413095214, 0.05120361265850626), 2.3488552526690056)
    lengths = np.linspace(21.10, 21.20, 41).tolist()
    paths = [plan_continuous(start, goal, length, r_min) for length in lengths]
    for path, length in zip(paths, lengths):
        assert_valid(path, start, goal, length, r_min)
    assert max(hausdorff_distance(a, b) for a, b in zip(paths, paths[1:])) < 0.05


def test_chain_lengths_increase_and_pieces_join():
    """Along each chain the length increases, and each piece starts where the previous one ended (same
    length; the join is the same path, as the sweeps check)."""
    for (start, goal), r_min in ((EX1, 1.0), (EX2, 1.0), *(((s, g), r) for s, g, r in RANDOM_PAIRS[:6])):
        a, b = as_pose(start, "start"), as_pose(goal, "goal")
        for lo, hi in reachable_lengths(a, b, r_min).intervals:
            chain = continuous_chain(a, b, r_min, lo, hi)
            assert abs(chain.pieces[0].len_from - lo) <= 1e-9 * max(1.0, lo)
            for p, q in zip(chain.pieces, chain.pieces[1:]):
                assert p.len_from < p.len_to and abs(p.len_to - q.len_from) <= 1e-8 * max(1.0, q.len_from)
            assert chain.pieces[-1].len_to >= hi - 1e-8 * max(1.0, lo)


def test_path_on_chain_is_plan_continuous():
    a, b = as_pose(EX1[0], "start"), as_pose(EX1[1], "goal")
    reach = reachable_lengths(a, b, 1.0)
    chain = continuous_chain(a, b, 1.0, *reach.intervals[1])
    assert path_on_chain(chain, 12.0) == plan_continuous(*EX1, 12.0)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.floats(0.0, 1.0), st.sampled_from([EX1, EX2]))
def test_any_reachable_length_gives_a_valid_path(u, pair):
    start, goal = pair
    reach = reachable_lengths(start, goal, 1.0)
    lo, hi = reach.intervals[int(u * len(reach.intervals)) % len(reach.intervals)]
    length = lo + u * ((hi if math.isfinite(hi) else lo + 30.0) - lo)
    assert_valid(plan_continuous(start, goal, length), start, goal, length, 1.0)


def test_errors_name_the_value_and_the_reachable_lengths():
    with pytest.raises(UnreachableLengthError) as gap:
        plan_continuous(*EX1, 5.0)
    assert "5 m" in str(gap.value) and gap.value.reachable == reachable_lengths(*EX1, 1.0).intervals
    with pytest.raises(InvalidInputError, match="length"):
        plan_continuous(*EX1, math.nan)
    with pytest.raises(InvalidInputError, match="r_min"):
        plan_continuous(*EX1, 5.0, r_min=-1.0)
    with pytest.raises(InvalidInputError, match="start"):
        plan_continuous("a", EX1[1], 5.0)


def test_coincident_poses_get_a_loop_growing_with_the_length():
    pose = (1.0, 2.0, 0.3)
    for length in (2 * math.pi, 7.0, 9.0):
        assert_valid(plan_continuous(pose, pose, length), pose, pose, length, 1.0)
    assert hausdorff_distance(plan_continuous(pose, pose, 7.0), plan_continuous(pose, pose, 7.0 + 1e-5)) < 1e-4


def test_plot_sweep_writes_a_png(tmp_path):
    from ccc_planner.plotting import plot_sweep

    paths = [plan_continuous(*EX1, length) for length in (7.0, 8.0, 9.0)]
    out = plot_sweep([("continuous", paths), ("paper", [plan(*EX1, 7.0)])], tmp_path / "sweep.png", "Example 1")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="at least one"):
        plot_sweep([("empty", [])], tmp_path / "none.png")


def test_pieces_are_measured_from_their_near_pole():
    """Regression: this Oc pair's piece from k = -pi/2 to pi/2 was measured from -pi/2, so near pi/2 (where the
    straight runs backwards and l -> inf) cos k lost its precision, l(k) seemed to fall from 164.9 m to 3.6 m and
    the chain restarted at 164.9 m (the path jumped there).  Cut at the branch middles, it covers [l2, inf)."""
    start, goal, r_min = ((3.170541784589293, -6.742904891862098, -0.8495621971686433),
                          (5.09305456948924, -8.129281774646305, -0.07291873168252261), 1.1328171771924451)
    a, b = as_pose(start, "start"), as_pose(goal, "goal")
    lo, hi = reachable_lengths(a, b, r_min).intervals[1]
    chain = continuous_chain(a, b, r_min, lo, hi)
    assert chain.jumps == () and math.isinf(chain.pieces[-1].len_to)
    for length in (lo, 20.0, 164.9, 200.0):
        assert_valid(plan_continuous(start, goal, length, r_min), start, goal, length, r_min)
        near, far = no_jump(start, goal, length, r_min)
        assert 5.0 * near <= far


def test_a_chain_that_cannot_reach_the_top_restarts_and_says_where(monkeypatch):
    """The fallback (no random pair of the bench needs it): allowed one piece per walk, Example 1's [l_m, l1]
    (several pieces) restarts at the end of a piece; every path stays valid."""
    import ccc_planner.continuation as continuation

    monkeypatch.setattr(continuation, "MAX_PIECES", 1)
    continuation.continuous_chain.cache_clear()
    try:
        a, b = as_pose(EX1[0], "start"), as_pose(EX1[1], "goal")
        lo, hi = reachable_lengths(a, b, 1.0).intervals[0]
        chain = continuation.continuous_chain(a, b, 1.0, lo, hi)
        assert chain.jumps and set(chain.jumps) <= {p.len_to for p in chain.pieces[:-1]}
        for length in np.linspace(lo, hi, 30).tolist():
            assert_valid(continuation.path_on_chain(chain, length), *EX1, length, 1.0)
    finally:
        continuation.continuous_chain.cache_clear()


def test_length_at_the_straight_end_of_a_piece():
    """Regression: at L = l_m of this Oc pair (4e-16 above the piece's end length) the root lay 3e-11 rad from
    the straight limit, where the middle arc snaps to a straight and misses its join by 4e-11 m: PlanningFailure.
    The end member itself, within the length tolerance, is the path."""
    start, goal, r_min = ((1.8155119042093215, -0.9916915115479625, -2.4036107303435488),
                          (-0.5700341161333675, -2.01598846688608, -2.5748848533317688), 1.1635530968513057)
    for length in (2.6055988685729745, reachable_lengths(start, goal, r_min).l_m):
        assert_valid(plan_continuous(start, goal, length, r_min), start, goal, length, r_min)
