"""ccc_planner: curvature-bounded paths of any desired length (CCC elongation).

Core library (numpy + scipy, no ROS).  Implements Rao & Tripathy,
"Trajectory elongation strategies with minimum curvature discontinuities for
a Dubins vehicle": one module per idea --

* :mod:`ccc_planner.geometry`     poses, signed radii, arcs (Section 2)
* :mod:`ccc_planner.dubins`       Dubins shortest paths (all six words)
* :mod:`ccc_planner.reachability` reachable-length set of Chen et al. (sets O1-O5, O^c)
* :mod:`ccc_planner.ccc`          the C^{r1}C^{r2}C^{r3} family (hyperbola, r2 table, changeovers)
* :mod:`ccc_planner.solver`       the elongation solver: desired length -> path
* :mod:`ccc_planner.sampling`     poses along a path every ``step`` metres
* :mod:`ccc_planner.batch`        many queries at once
"""

from .dubins import DubinsPath, shortest_path
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import Pose, Segment, Trajectory
from .reachability import Reachability, reachable_lengths
from .solver import OBJECTIVES, plan, plan_all, plan_with_reachability

__all__ = [
    "OBJECTIVES",
    "CCCPlannerError",
    "DubinsPath",
    "InvalidInputError",
    "PlanningFailure",
    "Pose",
    "Reachability",
    "Segment",
    "Trajectory",
    "UnreachableLengthError",
    "plan",
    "plan_all",
    "plan_with_reachability",
    "reachable_lengths",
    "shortest_path",
]
