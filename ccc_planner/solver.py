"""The planner's public API: a CCC path of exactly the desired length (paper Section 6).

The paper proves (Theorems on CCC elongation, on the set O and on O^c) that every length in the reachable set of
Chen et al. (:mod:`.reachability`) is the length of some member of the four families with terminal radii r1, r3
in {+r_min, -r_min}, switching terminal circle at the jump discontinuities k_a, k_b.  Rather than follow the
case-by-case strategies, the planner searches those families numerically (:mod:`.search`, on floats
:mod:`ccc_planner.fast`) and ranks what it finds by the objective (:mod:`.objectives`):

* ``paper`` (:mod:`.choice`): terminal radii +-r_min; fewest changeovers, then lowest peak curvature, then
  smallest curvature jump;
* ``smoothest`` (:mod:`.smoothest`): the largest smallest radius on the path (lowest peak lateral
  acceleration), tie-break smallest curvature jump.

This module checks the query, the length against the reachable set, and dispatches.
"""

from __future__ import annotations

from collections.abc import Sequence

from .choice import choose_path, paper_candidates
from .dubins import DubinsPath
from .errors import InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import Pose, Trajectory, as_pose, check_supported, nonnegative_finite, positive_finite
from .objectives import paper_key, smooth_key
from .reachability import Reachability, reachable_lengths_and_candidates, snap_length
from .smoothest import smoothest_candidates, smoothest_path

__all__ = ["OBJECTIVES", "REPLAN_OBJECTIVES", "plan", "plan_all", "plan_with_reachability", "validated_query",
           "with_desired_length"]


#: Objectives of :func:`plan`, :func:`plan_all` and :func:`ccc_planner.batch.plan_batch`.
OBJECTIVES = ("paper", "smoothest")
#: Objectives of :func:`plan` for replanning (not of plan_all, plan_batch): ``nearest`` takes a reference path.
REPLAN_OBJECTIVES = ("continuous", "nearest")


def validated_query(start: object, goal: object, length: object, r_min: object, objective: str
                    ) -> tuple[Pose, Pose, float, float]:
    """Validated ``(start, goal, length, r_min)`` (:func:`ccc_planner.geometry.as_pose` and friends, and the
    planner's supported range, :func:`ccc_planner.geometry.check_supported`)."""
    a = as_pose(start, "start")
    b = as_pose(goal, "goal")
    r = positive_finite(r_min, "r_min")
    L = nonnegative_finite(length, "length")
    if not isinstance(objective, str) or objective not in OBJECTIVES:
        only_plan = " (an objective of plan only)" if objective in REPLAN_OBJECTIVES else ""
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}{only_plan}")
    check_supported(a, b, r, L)
    return a, b, L, r


def _checked_reachability(start: Pose, goal: Pose, length: float, r_min: float
                          ) -> tuple[Reachability, float, Sequence[DubinsPath]]:
    """The reachable set, the length to plan (metres: ``length`` itself, or the nearest reachable
    length when ``length`` lies within the acceptance tolerance outside the set), and the Dubins
    candidates the set was computed from (so the solve does not compute them again); raises
    :class:`UnreachableLengthError` outside the set."""
    reach, candidates = reachable_lengths_and_candidates(start, goal, r_min)
    if not reach.contains(length):
        raise UnreachableLengthError(length, reach.intervals)
    return reach, snap_length(reach.intervals, length), candidates


def with_desired_length(path: Trajectory, desired_length: float) -> Trajectory:
    """``path`` with ``desired_length`` (metres) as the asked-for length (the same object if it already is)."""
    return path if path.desired_length == desired_length else path._replace(desired_length=desired_length)


def plan_all(start: object, goal: object, length: float, r_min: float = 1.0,
             objective: str = "paper") -> list[Trajectory]:
    """Every distinct valid path of exactly ``length`` metres the search finds.

    ``paper``: the members of the four families with terminal radii +-r_min
    (plus the matching Dubins paths), ranked by the paper objective.
    ``smoothest``: additionally the path of :func:`ccc_planner.smoothest.largest_radius` and
    members with |r1|, |r3| on a grid above r_min, ranked by the smoothest
    objective (the first is the largest-radius path).  Raises
    :class:`UnreachableLengthError` outside the reachable set,
    :class:`InvalidInputError` on bad input.
    """
    a, b, L, r = validated_query(start, goal, length, r_min, objective)
    target = _checked_reachability(a, b, L, r)[1]
    if objective == "paper":
        paths = sorted(paper_candidates(a, b, target, r), key=paper_key)  # stable: keeps search order on ties
    else:
        paths = sorted(smoothest_candidates(a, b, target, r), key=smooth_key)
    if not paths:
        raise PlanningFailure(f"no CCC path of length {L!r} found from {a} to {b} (r_min {r}) although reachable")
    return [with_desired_length(p, L) for p in paths]


def plan(start: object, goal: object, length: float, r_min: float = 1.0, objective: str = "paper",
         reference: Trajectory | None = None) -> Trajectory:
    """A CCC path from ``start`` to ``goal`` of exactly ``length`` metres.

    ``start``, ``goal``: (x m, y m, heading rad).  ``r_min``: minimum turning
    radius (m).  ``objective``: ``"paper"`` (terminal radii +-r_min; fewest
    changeovers, then lowest peak curvature, then smallest curvature jump),
    ``"smoothest"`` (maximise the smallest radius on the path, tie-break
    smallest curvature jump), or one of :data:`REPLAN_OBJECTIVES`: ``"continuous"``
    (the paper's continuous deformation, :func:`ccc_planner.continuation.plan_continuous`:
    the path is a continuous function of the length) and ``"nearest"`` (keep the family
    of ``reference``, the previous path, else the candidate nearest to its remainder,
    :func:`ccc_planner.replanning.plan_nearest`).  At most three segments, G1 joins,
    every |radius| >= r_min.
    """
    if objective in REPLAN_OBJECTIVES:  # their modules build on this one: imported here
        from . import continuation, replanning

        if objective == "continuous":
            return continuation.plan_continuous(start, goal, length, r_min)
        return replanning.plan_nearest(start, goal, length, r_min, reference=reference)
    return plan_with_reachability(start, goal, length, r_min, objective)[0]


def plan_with_reachability(start: object, goal: object, length: float, r_min: float = 1.0,
                           objective: str = "paper") -> tuple[Trajectory, Reachability]:
    """:func:`plan`, and the reachable-length set the length was checked against (computed once)."""
    a, b, L, r = validated_query(start, goal, length, r_min, objective)
    reach, target, candidates = _checked_reachability(a, b, L, r)
    if objective == "paper":
        best = choose_path(a, b, target, r, candidates)
    else:
        best = smoothest_path(a, b, target, r)
        if best is None:  # coincident poses, or the exact search failed: the candidates' best
            best = min(smoothest_candidates(a, b, target, r), key=smooth_key, default=None)
    if best is None:
        raise PlanningFailure(f"no CCC path of length {L!r} found from {a} to {b} (r_min {r}) although reachable")
    return with_desired_length(best, L), reach
