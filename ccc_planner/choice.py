"""The paper objective's path of one query or of many (paper Section 6, step 3).

:func:`choose_path` (one query) runs the search of the four families with terminal radii +-r_min on Python
floats (:mod:`ccc_planner.fast`: the same steps without numpy's per-call cost); :func:`choose_paths` (N
queries, :func:`ccc_planner.batch.plan_batch`) runs it vectorised (:mod:`.search`).  Both rank the members
found and the Dubins paths of the length by :func:`ccc_planner.objectives.paper_key` and find the same paths
to round-off; only a knife-edge input, where the vectorised answer itself changes when the input moves by one
ulp, can get a different (equally valid) member.  Where the first search finds nothing, both go on
vectorised: a fine grid, then :func:`fallback_paths`.  A batch's worker process sends back a
:class:`MemberChoice` per query, built into its path by :func:`build_choices`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, cast

import numpy as np

from .candidates import (
    coincident_paths,
    dedupe,
    dubins_paths,
    family_paths,
    nearly_coincident_paths,
    varied_radius_paths,
    wide_loop_paths,
)
from .ccc import FamilyGeometry, evaluate, family_geometry, member_path, member_trajectories
from .dubins import DubinsPath, candidate_segment_lengths
from .families import SIGN_PAIRS
from .fast.ccc import path_row
from .fast.search import best_member
from .geometry import TWO_PI, Pose, Trajectory, identical_poses, identical_poses_np
from .objectives import member_keys, paper_key
from .search import (
    FINE_GRID_POINTS,
    GRID_POINTS,
    SUBDIVISIONS,
    fixed_cut_list,
    interior_fraction_list,
    solve_families,
)
from .tolerances import LENGTH_TOL, PRECISE_FRACTION, problem_scale

__all__ = ["MemberChoice", "build_choices", "choose_path", "choose_paths", "fallback_paths", "paper_candidates"]


class MemberChoice(NamedTuple):
    """A chosen member of a query's four +-r_min families, to be built into a path later (and elsewhere:
    a worker process sends these instead of paths).  ``family`` indexes ``SIGN_PAIRS``; the member is
    at k = ``pole + offset`` (radians) with the loop flags of its interval (:class:`ccc_planner.search.Solutions`)."""

    family: int
    pole: float
    offset: float
    loop1: bool
    loop3: bool


class _LazyPoses:
    """``Pose`` of row i of a list of (x, y, theta) rows, made when first asked for."""

    def __init__(self, rows: list) -> None:
        self._rows, self._poses = rows, {}

    def __getitem__(self, i: int) -> Pose:
        pose = self._poses.get(i)
        if pose is None:
            pose = self._poses[i] = Pose(*self._rows[i])
        return pose


def _terminal_families(starts: np.ndarray, goals: np.ndarray, r_mins: np.ndarray) -> FamilyGeometry:
    """The four families (r1, r3) = (+-r_min, +-r_min) of every query: 4N families, query-major."""
    signs = np.array(SIGN_PAIRS)
    r1 = (r_mins[:, None] * signs[None, :, 0]).ravel()
    r3 = (r_mins[:, None] * signs[None, :, 1]).ravel()
    return family_geometry(np.repeat(starts, 4, axis=0), np.repeat(goals, 4, axis=0), r1, r3)


def _problem_scales(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray) -> np.ndarray:
    """:func:`ccc_planner.tolerances.problem_scale` of N queries (metres)."""
    distance = np.hypot(goals[:, 0] - starts[:, 0], goals[:, 1] - starts[:, 1])
    return np.maximum(np.maximum(np.maximum(1.0, distance), lengths), r_mins)


def _best_family_members(starts, goals, lengths, r_mins, scale, grid: int, build: np.ndarray | None = None
                         ) -> dict[int, Trajectory | MemberChoice]:
    """Best (paper objective) member of the +-r_min families for each query that has one: built into a
    Trajectory where ``build`` (bool per query; default every query), else as a :class:`MemberChoice`.
    ``scale``: the queries' problem scales (metres)."""
    g = _terminal_families(starts, goals, r_mins)
    found, m = solve_families(g, np.repeat(lengths, 4), np.repeat(r_mins, 4), np.repeat(LENGTH_TOL * scale, 4),
                               grid, near_poles=grid >= FINE_GRID_POINTS)
    if found.family.size == 0:
        return {}
    fam = found.family
    sub = g.take(fam)
    changeovers, peak, jump = member_keys(sub, m)
    query = fam // 4
    imprecise = np.abs(m.length - np.repeat(lengths, 4)[fam]) > PRECISE_FRACTION * LENGTH_TOL * scale[fam // 4]
    order = np.lexsort((m.k, fam, jump, peak, changeovers, imprecise, query))
    ranked = query[order]
    first = order[np.concatenate(([True], ranked[1:] != ranked[:-1]))]
    built = first if build is None else first[build[query[first]]]
    paths = member_trajectories(sub, m, built, r_mins[query[built]], lengths[query[built]])
    out: dict[int, Trajectory | MemberChoice] = dict(zip(query[built].tolist(), paths))
    if build is not None:
        later = first[~build[query[first]]]
        columns = ((fam[later] % 4).tolist(), found.pole[later].tolist(), found.offset[later].tolist(),
                   found.loop1[later].tolist(), found.loop3[later].tolist())
        out.update(zip(query[later].tolist(), (MemberChoice(*c) for c in zip(*columns))))
    return out


def build_choices(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                  choices: Sequence[MemberChoice]) -> list[Trajectory]:
    """The paths of family members chosen by :func:`choose_paths` (``build=False``) for N queries.

    The families are computed and the members evaluated again, with the same elementwise operations
    as the search, so the paths are those the search would have built (``lengths``: metres, desired).
    """
    if not choices:
        return []
    n = len(choices)
    family, pole, offset, loop1, loop3 = (np.array(c) for c in zip(*choices))
    signs = np.array(SIGN_PAIRS)[family]
    g = family_geometry(starts, goals, r_mins * signs[:, 0], r_mins * signs[:, 1])  # as _terminal_families
    m = evaluate(g, pole, loop1, loop3, offset)
    return member_trajectories(g, m, np.arange(n), r_mins.tolist(), lengths.tolist())


def _paper_choice(start: Pose, goal: Pose, length: float, r_min: float, family_best: Trajectory | None,
                  candidates: Sequence[DubinsPath] | None = None) -> Trajectory | None:
    """Pick between the best family member and exactly matching Dubins paths (ties: family; paths within
    ``PRECISE_FRACTION`` of the length tolerance of ``length`` first, as
    :func:`ccc_planner.fast.search.best_member`)."""
    pool = [] if family_best is None else [family_best]
    pool += dubins_paths(start, goal, length, r_min, candidates)
    if not pool:
        return None
    precise = PRECISE_FRACTION * LENGTH_TOL * problem_scale(start, goal, length, r_min)
    # min is stable: the family member wins ties
    return min(pool, key=lambda p: (abs(p.length - length) > precise, paper_key(p)))


def _dubins_length_match(starts, goals, lengths, r_mins, scale, pieces: np.ndarray | None = None) -> np.ndarray:
    """Which queries have a Dubins candidate of (nearly) the desired length (vectorised prefilter).

    ``scale``: the queries' problem scales (metres); ``pieces``: ``candidate_segment_lengths(starts, goals,
    r_mins)`` if the caller has it already."""
    if pieces is None:
        pieces = candidate_segment_lengths(starts, goals, r_mins)
    totals = pieces.sum(axis=1)  # (8, N)
    near = (np.abs(totals - lengths) <= 1e3 * LENGTH_TOL * scale).any(axis=0)
    looped = (np.abs(totals + TWO_PI * r_mins - lengths) <= 1e3 * LENGTH_TOL * scale).any(axis=0)
    return near | looped


def choose_path(start: Pose, goal: Pose, length: float, r_min: float, candidates: Sequence[DubinsPath]
                ) -> Trajectory | None:
    """:func:`choose_paths` of one validated, reachable query: the first search on floats
    (:func:`ccc_planner.fast.search.best_member`, the same steps without numpy's per-call cost), the rest
    (finer grids, varied radii) vectorised where that search finds nothing.  ``candidates``: its Dubins candidates."""
    if identical_poses(start, goal, r_min):
        return min(coincident_paths(start, length, r_min), key=paper_key)
    ftol = LENGTH_TOL * problem_scale(start, goal, length, r_min)
    best = best_member(start, goal, length, r_min, ftol, fixed_cut_list(GRID_POINTS),
                       interior_fraction_list(SUBDIVISIONS))
    family_best = None if best is None else member_path(path_row(*best), r_min, length)
    path = _paper_choice(start, goal, length, r_min, family_best, candidates)
    if path is not None:
        return path
    path = choose_paths(np.array([start]), np.array([goal]), np.array([length]), np.array([r_min]), None,
                        [candidates])[0]
    return cast(Trajectory | None, path)  # built (build=True): never a MemberChoice


def choose_paths(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                 pieces: np.ndarray | None = None, candidates: Sequence[Sequence[DubinsPath]] | None = None,
                 build: bool = True) -> list[Trajectory | MemberChoice | None]:
    """Paper-objective paths for N validated, reachable queries (``None`` where none found); with
    ``build=False`` a query whose best path is a plain family member gets its :class:`MemberChoice` instead
    (for :func:`build_choices`), the other queries their paths.

    ``pieces`` (8, 3, N) and ``candidates`` (N lists): the Dubins candidates of the queries
    (``candidate_segment_lengths`` / ``dubins_candidates``) if the caller has computed them already.
    """
    n = len(lengths)
    out: list[Trajectory | MemberChoice | None] = [None] * n
    # the queries as Python floats once (indexing numpy rows one at a time costs more than the checks)
    start_rows, goal_rows = starts.tolist(), goals.tolist()
    length_list, r_list = lengths.tolist(), r_mins.tolist()
    poses_a, poses_b = _LazyPoses(start_rows), _LazyPoses(goal_rows)
    coincident = set()
    for i in identical_poses_np(starts, goals, r_mins).tolist():  # the exact test on the few candidates
        if identical_poses(poses_a[i], poses_b[i], r_list[i]):
            coincident.add(i)
            out[i] = min(coincident_paths(poses_a[i], length_list[i], r_list[i]), key=paper_key)
    todo = np.array([i for i in range(n) if i not in coincident], dtype=int) if coincident else np.arange(n)
    scale = _problem_scales(starts, goals, lengths, r_mins)
    dubins_match = _dubins_length_match(starts, goals, lengths, r_mins, scale, pieces)
    matches = dubins_match.tolist()
    for grid in (GRID_POINTS, FINE_GRID_POINTS):
        if todo.size == 0:
            break
        # a member compared with Dubins paths is built here; the others may be built later
        best = _best_family_members(starts[todo], goals[todo], lengths[todo], r_mins[todo], scale[todo], grid,
                                    None if build else dubins_match[todo])
        for j, i in enumerate(todo.tolist()):
            if matches[i]:
                out[i] = _paper_choice(poses_a[i], poses_b[i], length_list[i], r_list[i], best.get(j),
                                       None if candidates is None else candidates[i])
            else:
                out[i] = best.get(j)
        todo = np.array([i for i in todo.tolist() if out[i] is None], dtype=int)
    for i in todo.tolist():  # last resort: terminal radii above r_min, then poses equal to within tolerance
        a, b, L, r = poses_a[i], poses_b[i], length_list[i], r_list[i]
        paths = fallback_paths(a, b, L, r)
        out[i] = min(paths, key=paper_key) if paths else None
    return out


def paper_candidates(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """Every distinct candidate path of ``length`` metres for the paper objective (:func:`ccc_planner.solver.plan_all`):
    the coincident paths, or the Dubins paths and the members of the four +-r_min families (then finer grids and
    :func:`fallback_paths`)."""
    if identical_poses(start, goal, r_min):
        return coincident_paths(start, length, r_min)
    r1 = [s1 * r_min for s1, _ in SIGN_PAIRS]
    r3 = [s3 * r_min for _, s3 in SIGN_PAIRS]
    paths = dubins_paths(start, goal, length, r_min) + family_paths(start, goal, length, r_min, r1, r3)
    if not paths:
        paths = family_paths(start, goal, length, r_min, r1, r3, grid=FINE_GRID_POINTS)
    if not paths:
        paths = fallback_paths(start, goal, length, r_min)
    return dedupe(paths)


def fallback_paths(start: Pose, goal: Pose, length: float, r_min: float) -> list[Trajectory]:
    """The last resort where the +-r_min families give no member: terminal radii above r_min, a wide loop, poses
    equal to within tolerance, then the path of the largest radius (the first of these that finds any)."""
    from .smoothest import largest_radius_paths  # the smoothest search builds on this module's choose_path

    return (varied_radius_paths(start, goal, length, r_min) or wide_loop_paths(start, goal, length, r_min)
            or nearly_coincident_paths(start, goal, length, r_min) or largest_radius_paths(start, goal, length, r_min))
